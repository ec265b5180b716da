"""Seconds per BO candidate (GP fit + acquisition) against the number of observations.

Prints one JSON object per (path, dimension, n) to stdout, and appends them to ``--json FILE``
when given. Data are synthetic: ``n`` uniform points in ``[0, 1]^d`` with
``J = sum((x - 0.3)^2) + 0.1 sum(sin(6 x)) + N(0, 1e-3^2)``, one pending point, q = 1.

* ``full``: what the paper's loop did; every candidate refits all hyperparameters from their
  default start on all ``n`` points and optimizes qLogNEI over the full baseline with 10
  restarts / 512 raw samples. ``seconds_per_candidate`` is that call.
* ``fast`` (:class:`~optim.bo.loop.BOSettings` defaults): the refit schedule of
  ``optim.bo.loop``. The
  record has ``refit_s`` (a warm-started, capped refit call at n, the occasional expensive
  call), ``condition_s`` (mean of ``--repeats`` calls that only condition on new data) and
  ``refit_interval`` k (observations between refits at n); ``seconds_per_candidate`` is the
  amortized ``(refit_s + (k - 1) condition_s) / k`` and ``max_seconds`` the refit call.

Example: ``python benchmarks/bench_bo.py --n 3000 --dims 8 --json bo.jsonl``. The
target: at most 5 s per candidate at n = 3000 in 8-D on a 2-core CPU. ``cpu_*`` fields are
CPU seconds of this process (all threads): on a shared, oversubscribed machine they bound what
the wall time would be on dedicated cores (wall >= cpu / threads), unlike the wall times.
Each record sits between two runs of the reference workload (Taichi on the CPU,
``reporting.py``): ``reference_s`` and a ``<field>_ref`` ratio beside each timing.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
from reporting import Reference, Unit, emit

#: the timing fields of a record and their units (each also reported as a reference ratio)
TIMINGS: dict[str, Unit] = dict.fromkeys(
    (
        "fit_s",
        "acq_s",
        "cold_fit_s",
        "refit_s",
        "refit_fit_s",
        "refit_acq_s",
        "condition_s",
        "condition_max_s",
        "seconds_per_candidate",
        "max_seconds",
        "refit_cpu_s",
        "condition_cpu_s",
        "cpu_seconds_per_candidate",
    ),
    "s",
)


def synthetic(n: int, d: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n x d`` designs and their ``(n,)`` objectives."""
    X = rng.random((n, d))
    J = np.sum((X - 0.3) ** 2, 1) + 0.1 * np.sum(np.sin(6 * X), 1)
    return X, J + 1e-3 * rng.normal(size=n)


def measure(path: str, n: int, d: int, repeats: int, seed: int) -> dict[str, object]:
    """Time candidate generation at ``n`` observations in ``d`` dimensions."""
    from optim.bo.loop import BOSettings, CandidateGenerator

    rng = np.random.default_rng([seed, n, d])
    X, J = synthetic(n + repeats + 1, d, rng)
    pending = rng.random((1, d))
    record: dict[str, object] = {"bench": "bo_overhead", "path": path, "dim": d, "n": n}
    if path == "full":
        generator = CandidateGenerator(d, BOSettings.full_refit(), seed)
        cpu = time.process_time()
        result = generator.suggest(X[:n], J[:n], pending)
        total = result.fit_s + result.acq_s
        record.update(fit_s=result.fit_s, acq_s=result.acq_s, seconds_per_candidate=total)
        record.update(max_seconds=total, cpu_seconds_per_candidate=time.process_time() - cpu)
        return record
    generator = CandidateGenerator(d, BOSettings(), seed)
    # find the refit interval k at n: the last refit happened at m with m + k(m) = n
    previous = next(m for m in range(n - 1, 0, -1) if _interval(generator, m) <= n - m)
    interval = n - previous
    started = time.perf_counter()
    generator.suggest(X[:previous], J[:previous], pending)  # cold fit, not counted
    record["cold_fit_s"] = time.perf_counter() - started
    cpu = time.process_time()
    refit = generator.suggest(X[:n], J[:n], pending)
    refit_cpu = time.process_time() - cpu
    assert refit.refit, "the schedule should refit at n"
    conditioned, conditioned_cpu = [], []
    for extra in range(1, repeats + 1):
        cpu = time.process_time()
        result = generator.suggest(X[: n + extra], J[: n + extra], pending)
        conditioned_cpu.append(time.process_time() - cpu)
        assert not result.refit
        conditioned.append(result.fit_s + result.acq_s)
    refit_s = refit.fit_s + refit.acq_s
    condition_s = float(np.mean(conditioned))
    record.update(
        refit_s=refit_s,
        refit_fit_s=refit.fit_s,
        refit_acq_s=refit.acq_s,
        condition_s=condition_s,
        condition_max_s=float(np.max(conditioned)),
        refit_interval=interval,
        seconds_per_candidate=(refit_s + (interval - 1) * condition_s) / interval,
        max_seconds=max(refit_s, float(np.max(conditioned))),
        refit_cpu_s=refit_cpu,
        condition_cpu_s=float(np.mean(conditioned_cpu)),
        cpu_seconds_per_candidate=(refit_cpu + (interval - 1) * np.mean(conditioned_cpu))
        / interval,
    )
    return record


def _interval(generator, m: int) -> int:
    s = generator.settings
    return min(s.refit_every, max(1, math.ceil(s.refit_growth * m)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", default="100,500,1000,2000,3000", help="observation counts")
    parser.add_argument("--dims", default="5,8", help="design dimensions")
    parser.add_argument("--paths", default="fast,full", help="fast and/or full")
    parser.add_argument("--repeats", type=int, default=3, help="conditioning-only calls (fast)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", default=None, help="append the records to this file")
    args = parser.parse_args(argv)
    import torch

    reference = Reference()
    for d in (int(v) for v in args.dims.split(",")):
        for n in (int(v) for v in args.n.split(",")):
            for path in args.paths.split(","):
                record = reference.measure(TIMINGS, measure, path, n, d, args.repeats, args.seed)
                emit({**record, "torch_threads": torch.get_num_threads()}, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
