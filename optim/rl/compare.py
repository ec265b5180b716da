"""Compare a trained steering policy with the PID path follower on the same episodes.

Both controllers run through ``RoverCRM-v0`` with the same reset seeds, so they see the same
path (a racetrack is drawn from the seed), soil and wheel: the PID is the env in ``pid`` mode
with a zero residual (pure PID), the policy acts in the mode it was trained in. Metrics are the
env's end-of-episode :class:`~rover_terrain_env.episode.EpisodeResult`, so the objective J here is
the BO objective.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from optim.rl.config import ENV_ID, RL_SCENARIOS
from optim.rl.train import TrainedPolicy
from optim.runs.store import nan_if_none
from rover_terrain_env._version import __version__
from rover_terrain_env.scenarios import scenario_names
from rover_terrain_env.validation import ParameterError, check_choice

#: metrics compared, with their table headings
METRICS: dict[str, str] = {
    "time_s": "time [s]",
    "rms_error_m": "RMS cross-track error [m]",
    "mean_power_w": "mean power [W]",
    "objective": "objective J",
}
CONTROLLERS = ("rl", "pid")


@dataclass(frozen=True)
class EpisodeRecord:
    """One evaluated episode of one controller.

    Attributes:
        controller: ``"rl"`` or ``"pid"``.
        seed: the env reset seed.
        metrics: the env's ``info["metrics"]`` (EpisodeResult as a dict) at the episode end.
        episode_return: undiscounted sum of the env rewards (``-J`` for a finished episode).
        xy: ``(T, 2)`` chassis positions at each control period [m], world frame.
        path_xy: ``(P, 2)`` reference waypoints of the episode's path [m], world frame.
    """

    controller: str
    seed: int
    metrics: dict[str, Any]
    episode_return: float
    xy: np.ndarray = field(repr=False)
    path_xy: np.ndarray = field(repr=False)


def run_episode(
    env: Any,
    act: Callable[[np.ndarray], np.ndarray],
    seed: int,
    options: Mapping[str, Any],
    controller: str,
) -> EpisodeRecord:
    """Run one episode of ``env`` to its end with ``act(observation) -> action``."""
    obs, _ = env.reset(seed=seed, options=dict(options))
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(act(obs))
        total += float(reward)
        if terminated or truncated:
            break
    episode = env.unwrapped.episode
    trajectory = episode.result(record_trajectory=True).trajectory
    return EpisodeRecord(
        controller=controller,
        seed=seed,
        metrics=dict(info["metrics"]),
        episode_return=total,
        xy=np.column_stack([trajectory["x"], trajectory["y"]]),
        path_xy=np.asarray(episode.scenario.reference, dtype=float)[:, :2],
    )


def compare(
    policy: TrainedPolicy,
    scenario: str,
    seeds: Sequence[int],
    *,
    wheel: Mapping[str, float] | None = None,
    pid: Mapping[str, float] | None = None,
    spacing: float | None = None,
    max_episode_time: float | None = None,
    arch: str | None = None,
    randomize: bool = False,
    path_seed: int | None = None,
    amplitude: float | None = None,
    progress: bool = False,
) -> list[EpisodeRecord]:
    """Evaluate ``policy`` and the PID on the same ``seeds``; RL then PID for each seed.

    Args:
        policy: the trained policy (its run's Args give control mode, control period, gains).
        scenario: one of ``RL_SCENARIOS`` (the registry's steering tasks).
        seeds: env reset seeds (use :func:`optim.rl.train.held_out_seeds` for held-out ones).
        wheel: wheel design keys, over the policy's training wheel.
        pid: PID gains of the baseline (default: 5.5 / 0 / 1); the policy keeps its own.
        spacing: particle spacing [m] (default: the training fidelity).
        max_episode_time: time limit [s] (default: the policy's, else the scenario's).
        arch: Taichi backend (default: the policy's).
        randomize: draw the training soil randomization (default: the scenario's soil).
        path_seed: fixed path seed (a racetrack); None draws it from each reset seed.
        amplitude: sine amplitude [m] (default: the paper's 0.2 m).
        progress: show a tqdm bar over episodes.
    """
    import gymnasium as gym
    from tqdm.auto import tqdm

    import rover_terrain_env  # noqa: F401  (registers RoverCRM-v0)
    from rover_terrain_env.control import PIDGains

    check_choice("scenario", scenario, RL_SCENARIOS)
    train = policy.args
    kwargs = train.env_kwargs(scenario)
    if spacing is not None:
        kwargs["spacing"] = spacing
    if max_episode_time is not None:
        kwargs["max_episode_time"] = max_episode_time
    if arch is not None:
        kwargs["arch"] = arch
    if not randomize:
        kwargs["randomize"] = None
    kwargs["path_seed"] = path_seed
    if amplitude is not None:
        takes_amplitude = scenario_names(path_key="amplitude")
        if scenario not in takes_amplitude:
            raise ParameterError(
                f"amplitude={amplitude!r} applies to scenario {', '.join(takes_amplitude)} only"
            )
        kwargs["scenario_overrides"] = {"amplitude": amplitude}
    rl_options = train.design_options()
    if wheel is not None:
        rl_options["wheel"] = {**rl_options.get("wheel", {}), **wheel}
    pid_options = {**rl_options, "pid": PIDGains.from_dict(pid or {}).to_dict()}
    rl_env = gym.make(ENV_ID, **kwargs)
    pid_env = rl_env if train.control == "pid" else gym.make(ENV_ID, **{**kwargs, "control": "pid"})

    def zero(_obs: np.ndarray) -> np.ndarray:
        return np.zeros(pid_env.action_space.shape, dtype=np.float32)

    records = []
    try:
        for seed in tqdm(list(seeds), desc="rl-eval", unit="seed", disable=not progress):
            records.append(run_episode(rl_env, policy.act, seed, rl_options, "rl"))
            records.append(run_episode(pid_env, zero, seed, pid_options, "pid"))
    finally:
        rl_env.close()
        pid_env.close()
    return records


def episodes_frame(records: Sequence[EpisodeRecord]) -> pd.DataFrame:
    """One row per episode: controller, seed, status, the metrics, return and provenance."""
    rows = []
    for record in records:
        metrics = record.metrics
        rows.append(
            {
                "controller": record.controller,
                "seed": record.seed,
                "status": metrics.get("status"),
                **{name: nan_if_none(metrics.get(name)) for name in METRICS},
                "episode_return": record.episode_return,
                "scenario": metrics.get("scenario"),
                "spacing": metrics.get("spacing"),
                "episode_seed": metrics.get("seed"),
                "version": metrics.get("version", __version__),
            }
        )
    return pd.DataFrame(rows)


def summary_frame(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per controller: episodes, ok episodes, and mean and std of each metric over ok episodes.

    Failed episodes (status != "ok") count in ``episodes`` but not in the statistics, since
    their objective is NaN by contract.
    """
    if episodes.empty:
        raise ParameterError("no episodes to summarize; episodes must be >= 1")
    rows = []
    for controller in [c for c in CONTROLLERS if c in set(episodes["controller"])]:
        group = episodes[episodes["controller"] == controller]
        ok = group[group["status"] == "ok"]
        row: dict[str, Any] = {"controller": controller, "episodes": len(group), "ok": len(ok)}
        for name in METRICS:
            values = ok[name].to_numpy(dtype=float)
            row[f"{name}_mean"] = float(np.mean(values)) if values.size else math.nan
            row[f"{name}_std"] = float(np.std(values, ddof=1)) if values.size > 1 else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def summary_markdown(summary: pd.DataFrame) -> str:
    """The summary as a Markdown table, each metric as ``mean ± std`` (std over ok episodes)."""
    from optim.runs.tables import markdown_table

    display = pd.DataFrame(
        {
            "controller": summary["controller"],
            "ok / episodes": [
                f"{ok} / {n}" for ok, n in zip(summary["ok"], summary["episodes"], strict=True)
            ],
            **{
                label: [
                    _mean_spread(mean, std)
                    for mean, std in zip(
                        summary[f"{name}_mean"], summary[f"{name}_std"], strict=True
                    )
                ]
                for name, label in METRICS.items()
            },
        }
    )
    return markdown_table(display) + "\n"


def _mean_spread(mean: float, std: float) -> str:
    if math.isnan(mean):
        return "n/a"
    return f"{mean:.4g}" if math.isnan(std) else f"{mean:.4g} ± {std:.2g}"


def plot_trajectories(
    records: Sequence[EpisodeRecord], path: str | Path, max_panels: int = 4
) -> Path:
    """PNG of the reference path and both controllers' chassis tracks, one panel per seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    seeds = list(dict.fromkeys(record.seed for record in records))[:max_panels]
    if not seeds:
        raise ParameterError("no episodes to plot; episodes must be >= 1")
    figure, axes = plt.subplots(len(seeds), 1, figsize=(8, 2.6 * len(seeds)), squeeze=False)
    styles = {"rl": ("tab:red", "RL policy"), "pid": ("tab:blue", "PID")}
    for axis, seed in zip(axes[:, 0], seeds, strict=True):
        episode = [record for record in records if record.seed == seed]
        axis.plot(*episode[0].path_xy.T, color="0.5", linestyle="--", label="path")
        for record in episode:
            color, label = styles[record.controller]
            status = record.metrics.get("status")
            axis.plot(*record.xy.T, color=color, label=f"{label} ({status})")
        axis.set_title(f"seed {seed}", fontsize=9)
        axis.set_xlabel("x [m]")
        axis.set_ylabel("y [m]")
        axis.set_aspect("equal", adjustable="datalim")
        axis.legend(fontsize=8, loc="best")
    figure.tight_layout()
    path = Path(path)
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path


def best_pid_gains(trials: pd.DataFrame) -> dict[str, float]:
    """Gains ``{"kp", "ki", "kd"}`` of the best (lowest objective) ok trial of a store frame."""
    missing = {"status", "objective", "kp", "ki", "kd"} - set(trials.columns)
    if missing:
        raise ParameterError(f"the trial table lacks column(s) {', '.join(sorted(missing))}")
    ok = trials[(trials["status"] == "ok") & trials["objective"].notna()]
    if ok.empty:
        raise ParameterError("the study has no finished (status ok) trial to take gains from")
    best = ok.loc[ok["objective"].idxmin()]
    return {name: float(best[name]) for name in ("kp", "ki", "kd")}


def best_pid_from_store(store_path: str | Path, study: str) -> dict[str, float]:
    """The best gains of ``study`` in the campaign store at ``store_path`` (must exist)."""
    if not Path(store_path).is_file():
        raise ParameterError(f"store={str(store_path)!r} does not exist")
    from optim.runs.store import TrialStore

    trials = TrialStore(store_path).frame(study=study)
    if trials.empty:
        raise ParameterError(f"study={study!r} has no trials in store {str(store_path)!r}")
    return best_pid_gains(trials)
