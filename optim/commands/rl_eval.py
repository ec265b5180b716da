"""``rover-crm rl-eval``: a trained policy against the PID on the same held-out seeds.

Writes ``summary.md`` and ``summary.csv`` (per controller: mean and std of time, RMS cross-track
error, power and objective over the ok episodes), ``episodes.csv`` (one row per episode) and
``trajectories.png`` (path and both tracks) into ``--out``, and prints the Markdown table.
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
        "policy", help="policy.zip of an rl-train run, a checkpoint zip, or a run directory"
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
    gains = parser.add_mutually_exclusive_group()
    gains.add_argument(
        "--pid", default=None, help="baseline gains kp=..,ki=..,kd=.. (default: 5.5/0/1)"
    )
    gains.add_argument(
        "--store", default=None, help="campaign store (SQLite) to take the best gains from"
    )
    parser.add_argument(
        "--study", default=None, help="study in --store whose best trial gives the gains"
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


def _baseline_gains(args: argparse.Namespace) -> dict[str, float]:
    from optim.rl.compare import best_pid_from_store
    from rover_terrain_env.control import PIDGains

    if (args.store is None) != (args.study is None):
        raise ParameterError("--store and --study go together; give both or neither")
    if args.store is not None:
        return best_pid_from_store(args.store, args.study)
    return PIDGains.from_dict(parse_key_values("--pid", args.pid or "")).to_dict()


def run(args: argparse.Namespace) -> int:
    """Evaluate both controllers, write the table, CSVs and figure, print the table."""
    from optim.rl.compare import (
        compare,
        episodes_frame,
        plot_trajectories,
        summary_frame,
        summary_markdown,
    )
    from optim.rl.train import TrainedPolicy, held_out_seeds, run_directory
    from rover_terrain_env.fidelity import resolve_spacing
    from rover_terrain_env.inputs import as_study_wheel

    scenario = check_choice("--scenario", args.scenario, RL_SCENARIOS)
    out = check_writable(
        "--out", args.out or run_directory(args.policy) / f"eval_{scenario}", folder=True
    )
    seeds = held_out_seeds(args.episodes, start=args.seed_start)
    wheel = None
    if args.wheel is not None:
        wheel = parse_key_values("--wheel", args.wheel)
        as_study_wheel(wheel)
    if args.path_seed is not None:
        check_int_range("--path-seed", args.path_seed, 0, 2**31 - 1)
    gains = _baseline_gains(args)
    spacing = None if args.spacing is None else resolve_spacing(args.spacing, "--spacing")
    if args.arch is not None:
        check_choice("--arch", args.arch, ("cpu", "cuda", "auto"))
    policy = TrainedPolicy(args.policy)
    records = compare(
        policy,
        scenario,
        seeds,
        wheel=wheel,
        pid=gains,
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
    summary = summary.assign(
        scenario=scenario,
        spacing=first["spacing"],
        seeds=" ".join(str(seed) for seed in seeds),
        pid=",".join(f"{key}={value:g}" for key, value in gains.items()),
        policy=str(args.policy),
        version=first["version"],
    )
    table = summary_markdown(summary)
    episodes.to_csv(out / "episodes.csv", index=False)
    summary.to_csv(out / "summary.csv", index=False)
    (out / "summary.md").write_text(table)
    plot_trajectories(records, out / "trajectories.png")
    print(table, end="")
    print(f"written: {out}", file=sys.stderr)
    return 0
