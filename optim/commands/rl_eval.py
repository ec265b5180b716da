"""``rover-crm rl-eval``: trained policies against PID baselines on the same held-out seeds.

Give one policy per training seed (``rl-eval RUN_A RUN_B RUN_C``). The baselines are the PID
with the default (or ``--pid``) gains and, with ``--store``/``--study``, the BO-tuned gains with
the wheel they were tuned with; ``--equal-budget`` adds each policy's checkpoint at the
simulated time the BO spent tuning them. Writes into ``--out``: ``summary.md``/``.csv`` (per
controller: mean and std of time, RMS cross-track error, power and J over the ok episodes),
``paired.md``/``.csv`` (policy minus baseline over the same seeds, with bootstrap 95 %
intervals), ``budget.md`` (simulated seconds of RL training and of the BO), ``episodes.csv``
and ``trajectories.png``; prints the three tables (docs/results.md §3).
"""

from __future__ import annotations

import argparse
import sys

from optim.rl.config import RL_SCENARIOS
from rover_terrain_env.validation import (
    ParameterError,
    check_choice,
    check_int_range,
    check_writable,
    parse_key_values,
)

HELP = (
    "Compare a trained RL steering policy with the PID (given or BO-tuned gains) on the same seeds."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rl-eval``."""
    parser.add_argument(
        "policy",
        nargs="+",
        help="policy.zip of an rl-train run, a checkpoint zip, or a run directory; several "
        "(one per training seed) pool in the paired table",
    )
    parser.add_argument(
        "--scenario", default="sine", help=f"{' or '.join(RL_SCENARIOS)} (default: sine)"
    )
    parser.add_argument(
        "--wheel",
        default=None,
        help="wheel r_o=..,w_r=..,g_r=..,n_g=..,alpha_g=.. (missing keys: the policy's)",
    )
    parser.add_argument(
        "--episodes", type=int, default=5, help="episodes per controller (default: 5)"
    )
    parser.add_argument(
        "--seed-start",
        type=int,
        default=0,
        help="first held-out seed index; seeds are 2**31 + seed_start + k (default: 0)",
    )
    parser.add_argument(
        "--pid", default=None, help="baseline gains kp=..,ki=..,kd=.. (default: 5.5/0/1)"
    )
    parser.add_argument(
        "--store", default=None, help="campaign store (SQLite) with BO-tuned gains (a baseline)"
    )
    parser.add_argument(
        "--study", default=None, help="study in --store whose last gains stage gives them"
    )
    parser.add_argument(
        "--equal-budget",
        action="store_true",
        help="also evaluate each policy's checkpoint at the BO's simulated time (needs --store)",
    )
    parser.add_argument(
        "--spacing", default=None, help="particle spacing [m] or preset (default: the policy's)"
    )
    parser.add_argument(
        "--max-episode-time",
        type=float,
        default=None,
        help="time limit [s] (default: the policy's)",
    )
    parser.add_argument(
        "--arch", default=None, help="Taichi backend cpu, cuda or auto (default: the policy's)"
    )
    parser.add_argument(
        "--randomize",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="draw the policy's training soil randomization (default: the scenario's soil)",
    )
    parser.add_argument(
        "--path-seed",
        type=int,
        default=None,
        help="fixed racetrack seed (default: a track drawn from each held-out seed)",
    )
    parser.add_argument(
        "--amplitude", type=float, default=None, help="sine amplitude [m] (default: 0.2)"
    )
    parser.add_argument(
        "--out", default=None, help="output directory (default: <run dir>/eval_<scenario>)"
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def _baselines(args: argparse.Namespace) -> list:
    from optim.rl.compare import PIDBaseline, tuned_baseline
    from rover_terrain_env.control import PIDGains

    if (args.store is None) != (args.study is None):
        raise ParameterError("--store and --study go together; give both or neither")
    if args.equal_budget and args.store is None:
        raise ParameterError("--equal-budget needs --store and --study (the BO's budget)")
    gains = PIDGains.from_dict(parse_key_values("--pid", args.pid or "")).to_dict()
    source = "--pid" if args.pid else "default gains"
    baselines = [PIDBaseline("pid", gains, source=source)]
    if args.store is not None:
        baselines.append(tuned_baseline(args.store, args.study))
    return baselines


def _policies(args: argparse.Namespace, baselines: list) -> list:
    """``(label, TrainedPolicy)`` per policy path, and at equal budget its checkpoint."""
    from pathlib import Path

    from optim.rl.train import TrainedPolicy, checkpoint_within, run_directory

    paths = list(args.policy)
    names = [run_directory(path).name for path in paths]
    policies = []
    for index, (path, name) in enumerate(zip(paths, names, strict=True)):
        label = "rl" if len(paths) == 1 else f"rl {name}"
        if names.count(name) > 1:  # runs of the same name in other folders
            label = f"rl {index + 1} {name}"
        policies.append((label, TrainedPolicy(path)))
    if args.equal_budget:
        budget_s = max(b.simulated_s for b in baselines)
        for (label, policy), path in zip(list(policies), paths, strict=True):
            steps = int(budget_s / policy.args.control_period)
            found = checkpoint_within(Path(run_directory(path)) / "checkpoints", steps)
            if found is None:
                raise ParameterError(
                    f"--equal-budget: {path!r} has no checkpoint within {steps} env steps "
                    f"({budget_s:.4g} simulated s)"
                )
            policies.append((f"{label} @ {found.timesteps} steps", TrainedPolicy(found.model)))
    return policies


def run(args: argparse.Namespace) -> int:
    """Evaluate every controller, write the tables, CSVs and figure, print the tables."""
    import pandas as pd

    from optim.rl.compare import (
        budget_markdown,
        compare,
        episodes_frame,
        paired_differences,
        paired_markdown,
        plot_trajectories,
        summary_frame,
        summary_markdown,
    )
    from optim.rl.train import held_out_seeds, run_directory
    from rover_terrain_env.fidelity import resolve_spacing
    from rover_terrain_env.inputs import as_study_wheel

    scenario = check_choice("--scenario", args.scenario, RL_SCENARIOS)
    out = check_writable(
        "--out", args.out or run_directory(args.policy[0]) / f"eval_{scenario}", folder=True
    )
    seeds = held_out_seeds(args.episodes, start=args.seed_start)
    wheel = None
    if args.wheel is not None:
        wheel = parse_key_values("--wheel", args.wheel)
        as_study_wheel(wheel)
    if args.path_seed is not None:
        check_int_range("--path-seed", args.path_seed, 0, 2**31 - 1)
    spacing = None if args.spacing is None else resolve_spacing(args.spacing, "--spacing")
    if args.arch is not None:
        check_choice("--arch", args.arch, ("cpu", "cuda", "auto"))
    baselines = _baselines(args)
    policies = _policies(args, baselines)
    records = compare(
        policies,
        scenario,
        seeds,
        baselines=baselines,
        wheel=wheel,
        spacing=spacing,
        max_episode_time=args.max_episode_time,
        arch=args.arch,
        randomize=args.randomize,
        path_seed=args.path_seed,
        amplitude=args.amplitude,
        progress=not args.no_progress and sys.stderr.isatty(),
    )
    out.mkdir(parents=True, exist_ok=True)
    episodes = episodes_frame(records)
    summary = summary_frame(episodes)
    first = episodes.iloc[0]
    gains = {b.label: ",".join(f"{k}={v:g}" for k, v in b.gains.items()) for b in baselines}
    summary = summary.assign(
        scenario=scenario,
        spacing=first["spacing"],
        seeds=" ".join(str(seed) for seed in seeds),
        pid=[gains.get(c, "") for c in summary["controller"]],
        policy=" ".join(str(p) for p in args.policy),
        version=first["version"],
    )
    paired = pd.concat(
        [
            paired_differences(episodes, [label for label, _ in policies], b.label)
            for b in baselines
        ],
        ignore_index=True,
    )
    tables = [
        summary_markdown(summary),
        paired_markdown(paired),
        budget_markdown(policies, baselines),
    ]
    episodes.to_csv(out / "episodes.csv", index=False)
    summary.to_csv(out / "summary.csv", index=False)
    paired.to_csv(out / "paired.csv", index=False)
    for name, table in zip(("summary.md", "paired.md", "budget.md"), tables, strict=True):
        (out / name).write_text(table)
    plot_trajectories(records, out / "trajectories.png")
    print("\n".join(tables), end="")
    print(f"written: {out}", file=sys.stderr)
    return 0
