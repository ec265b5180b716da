"""Where the fast path's fit cap binds (n > 1000): does it lose model or optimization quality?

The fast path (``optim.bo.loop.BOSettings``) fits the GP's hyperparameters on at most
``fit_cap`` (1000) observations, the best half of the cap by objective plus a seeded uniform
sample of the rest, then conditions the GP on all ``n``. This compares it, at ``n`` = 1000 to
3000 Sobol observations of Hartmann-6 and 8-D Ackley (scaled to the unit cube, minimized), with
a full fit on all ``n``:

* held-out quality: mean log predictive density (with the fitted noise) and RMSE of the two
  GPs on 500 uniform points that neither saw;
* hyperparameters: ARD lengthscales, output scale and noise of each fit;
* the acquisition: the point each path chooses (qLogNEI, its own settings), scored by the
  qLogNEI of the *full* GP and by the true function;
* with ``--regret-iterations K``: K further BO steps from ``--regret-start`` observations with
  each path, where the cap binds at every step, and the best value reached (simple regret).

One JSON object per (function, n, seed) and per regret run. Quality figures do not depend on
the machine; the fit seconds do (reported with the reference ratio, ``reporting.py``).

Example: ``python benchmarks/bench_bo_cap.py --sizes 1000 2000 3000 --json cap.jsonl``
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from bench_bo_quality import make_function
from reporting import Reference, Unit, emit

TIMINGS: dict[str, Unit] = {"full_fit_s": "s", "fast_fit_s": "s", "wall_s": "s"}
TEST_POINTS = 500


def _unit_function(name: str):
    """``(g, f_star)`` with ``g`` taking points of the unit cube."""
    f, lower, upper, f_star = make_function(name)
    return (lambda U: f(lower + U * (upper - lower))), f_star


def _sobol(n: int, d: int, seed: int) -> np.ndarray:
    from torch.quasirandom import SobolEngine

    return SobolEngine(d, scramble=True, seed=seed).draw(n).double().numpy()


def _hyper_summary(model) -> dict[str, object]:
    return {
        "lengthscales": model.covar_module.base_kernel.lengthscale.detach().reshape(-1).tolist(),
        "outputscale": float(model.covar_module.outputscale.detach()),
        "noise": float(model.likelihood.noise.detach().reshape(-1)[0]),
    }


def _held_out(model, X_test: np.ndarray, y_test: np.ndarray) -> dict[str, float]:
    """Mean log predictive density and RMSE of J on held-out points (the GP models -J)."""
    import torch

    with torch.no_grad():
        posterior = model.posterior(torch.as_tensor(X_test), observation_noise=True)
        mean = -posterior.mean.detach().numpy().reshape(-1)
        var = posterior.variance.detach().numpy().reshape(-1)
    lpd = -0.5 * (np.log(2 * math.pi * var) + (y_test - mean) ** 2 / var)
    return {
        "mean_log_density": float(lpd.mean()),
        "rmse": float(np.sqrt(np.mean((y_test - mean) ** 2))),
    }


def compare_fits(name: str, n: int, seed: int) -> dict[str, object]:
    """Full fit vs capped fit at ``n`` observations: held-out quality, hyperparameters and the
    chosen points."""
    import torch

    from optim.bo.loop import BOSettings, CandidateGenerator, build_model, exact_cached_settings

    g, f_star = _unit_function(name)
    d = 6 if name == "hartmann6" else 8
    X = _sobol(n, d, seed)
    y = g(X)
    rng = np.random.default_rng(seed)
    X_test = rng.random((TEST_POINTS, d))
    y_test = g(X_test)
    train_X = torch.as_tensor(X)
    train_Y = -torch.as_tensor(y).reshape(-1, 1)
    record: dict[str, object] = {"bench": "bo_cap", "function": name, "n": n, "seed": seed}
    models = {}
    for path, settings in (("full", BOSettings.full_refit()), ("fast", BOSettings())):
        generator = CandidateGenerator(d, settings, seed)
        with exact_cached_settings(n):
            started = time.perf_counter()
            hyper = generator.fit_hyperparameters(
                train_X, train_Y, np.random.default_rng([seed, n])
            )
            record[f"{path}_fit_s"] = time.perf_counter() - started
            model = build_model(train_X, train_Y)
            model.load_state_dict(hyper, strict=False)
            model.eval()
            models[path] = model
            record[f"{path}_held_out"] = _held_out(model, X_test, y_test)
            record[f"{path}_hyper"] = _hyper_summary(model)
            point = generator.suggest(X, y).points[:1]
        record[f"{path}_point_value"] = float(g(point)[0])
        record[f"{path}_point"] = point.reshape(-1).tolist()
    record["full_fit_n"] = n
    record["fast_fit_n"] = min(n, BOSettings().fit_cap)
    record["acquisition_under_full_gp"] = _acquisition_values(
        models["full"], train_X, train_Y, [record["full_point"], record["fast_point"]]
    )
    record["f_star"] = f_star
    return record


def _acquisition_values(model, train_X, train_Y, points) -> dict[str, float]:
    """qLogNEI of the full GP (its 16 best observations as the baseline) at each chosen point."""
    import torch
    from botorch.acquisition.logei import qLogNoisyExpectedImprovement
    from botorch.sampling import SobolQMCNormalSampler

    best = train_Y.reshape(-1).argsort(descending=True)[:16]
    acquisition = qLogNoisyExpectedImprovement(
        model,
        X_baseline=train_X[best],
        sampler=SobolQMCNormalSampler(torch.Size([256]), seed=0),
        prune_baseline=True,
    )
    with torch.no_grad():
        values = [float(acquisition(torch.as_tensor([p], dtype=torch.float64))) for p in points]
    return {"full_point": values[0], "fast_point": values[1]}


def regret_run(name: str, path: str, seed: int, start: int, iterations: int) -> dict[str, object]:
    """BO steps from ``start`` Sobol observations (the cap binds for start > fit_cap)."""
    from optim.bo.loop import BOSettings, CandidateGenerator

    g, f_star = _unit_function(name)
    d = 6 if name == "hartmann6" else 8
    X = _sobol(start, d, seed)
    y = g(X)
    settings = BOSettings.full_refit() if path == "full" else BOSettings()
    generator = CandidateGenerator(d, settings, seed)
    spent = 0.0
    for _ in range(iterations):
        suggestion = generator.suggest(X, y)
        spent += suggestion.fit_s + suggestion.acq_s
        X = np.vstack([X, suggestion.points[:1]])
        y = np.append(y, g(suggestion.points[:1]))
    return {
        "bench": "bo_cap_regret",
        "function": name,
        "path": path,
        "seed": seed,
        "start": start,
        "iterations": iterations,
        "best_of_start": float(y[:start].min()),
        "best": float(y.min()),
        "regret": float(y.min() - f_star),
        "wall_s": spent,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the comparisons; one JSON line per record."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--functions", default="hartmann6,ackley8")
    parser.add_argument(
        "--sizes", type=int, nargs="*", default=[1000, 2000, 3000], help="none: regret runs only"
    )
    parser.add_argument("--seeds", type=int, default=1, help="how many seeds")
    parser.add_argument("--first-seed", type=int, default=0, help="seeds run from this one")
    parser.add_argument("--regret-iterations", type=int, default=0)
    parser.add_argument("--regret-start", type=int, default=1500)
    parser.add_argument("--json", default=None, help="append the records to this file")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds {args.seeds}; allowed: >= 1")
    if not args.sizes and args.regret_iterations < 1:
        parser.error("nothing to run: give --sizes, or --regret-iterations >= 1")
    reference = Reference()
    for name in args.functions.split(","):
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            for n in args.sizes:
                emit(reference.measure(TIMINGS, compare_fits, name, n, seed), args.json)
            if args.regret_iterations:
                for path in ("fast", "full"):
                    record = reference.measure(
                        TIMINGS,
                        regret_run,
                        name,
                        path,
                        seed,
                        args.regret_start,
                        args.regret_iterations,
                    )
                    emit(record, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
