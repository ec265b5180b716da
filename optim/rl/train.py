"""Reinforcement-learning steering baseline on ``RoverCRM-v0`` (stable-baselines3, CleanRL-style).

One :class:`optim.rl.config.Args` holds every knob of a run (each field has a default and a
docstring line, which the ``rover-crm rl-train`` parser shows as help). :func:`train` builds the
vector env (one process per sub-env, ``SubprocVecEnv`` with the ``spawn`` start method;
in-process ``DummyVecEnv`` when ``n_envs == 1``), the SB3 model with every hyperparameter passed
explicitly (:func:`optim.rl.config.hyperparameters`), and learns with tqdm progress and periodic
checkpoints. A run resumes from its last checkpoint: model, VecNormalize statistics, SAC replay
buffer and the number of timesteps done. :class:`TrainedPolicy` loads a saved policy and acts
deterministically.

Paths are randomized so the policy is not fitted to one: every reset of a racetrack sub-env
draws a new track from the env RNG (``path_seed=None``), ``scenarios="sine,racetrack"`` mixes
both across sub-envs, and ``sine_amplitude=(lo, hi)`` draws a new sine amplitude at every reset;
soil friction, cohesion and density ranges are drawn at each reset too.

The reward is the environment's own (``-dJ`` per step, J the paper's composite objective), so an
RL return and the BO objective rank controllers alike; nothing here reshapes it.

Run directory ``<output_dir>/<run_name>/`` with
``run_name = RoverCRM-v0__<algo>__<seed>__<unix time>``::

    args.json            the Args of the run, the package version and the spacing [m]
    hyperparameters.md   the table of every SB3 hyperparameter
    checkpoints/         rl_model_<N>_steps.zip (+ _vecnormalize_ / _replay_buffer_ .pkl)
    logs/from_<N>/       SB3 CSV log (progress.csv) of the session that started at step N
    policy.zip           the final policy (SB3 zip format)
    vecnormalize.pkl     the final observation statistics (when normalize_obs)
"""

from __future__ import annotations

import json
import pickle
import random
import re
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from optim.rl.config import (
    ARGS_FILE,
    CHECKPOINT_PREFIX,
    ENV_ID,
    HELD_OUT_SEED_OFFSET,
    POLICY_FILE,
    TRAIN_SEED_LIMIT,
    VECNORMALIZE_FILE,
    Args,
    hyperparameter_table,
    hyperparameters,
    load_args,
    run_name,
)
from rover_terrain_env._version import __version__
from rover_terrain_env.validation import ParameterError, check_int_range

# ---------------------------------------------------------------------- checkpoints
_CHECKPOINT_MODEL = re.compile(rf"^{CHECKPOINT_PREFIX}_(\d+)_steps\.zip$")


@dataclass(frozen=True)
class Checkpoint:
    """One saved training state (paths of SB3's ``CheckpointCallback`` naming)."""

    timesteps: int
    model: Path
    vecnormalize: Path | None
    replay_buffer: Path | None


def checkpoints(directory: str | Path) -> list[Checkpoint]:
    """The checkpoints saved in ``directory``, fewest timesteps first."""
    directory = Path(directory)
    found = []
    if directory.is_dir():
        for path in directory.iterdir():
            match = _CHECKPOINT_MODEL.match(path.name)
            if match:
                found.append((int(match.group(1)), path))

    def companion(steps: int, kind: str) -> Path | None:
        path = directory / f"{CHECKPOINT_PREFIX}_{kind}_{steps}_steps.pkl"
        return path if path.exists() else None

    return [
        Checkpoint(
            steps, model, companion(steps, "vecnormalize"), companion(steps, "replay_buffer")
        )
        for steps, model in sorted(found)
    ]


def latest_checkpoint(directory: str | Path) -> Checkpoint | None:
    """The checkpoint with the most timesteps in ``directory``, or None when there is none."""
    saved = checkpoints(directory)
    return saved[-1] if saved else None


def checkpoint_within(directory: str | Path, env_steps: int) -> Checkpoint | None:
    """The checkpoint with the most timesteps not above ``env_steps`` (None: none is)."""
    within = [c for c in checkpoints(directory) if c.timesteps <= env_steps]
    return within[-1] if within else None


def save_checkpoint(model: Any, directory: str | Path) -> Checkpoint:
    """Save model, VecNormalize statistics and SAC replay buffer under the checkpoint naming."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    steps = int(model.num_timesteps)
    model.save(directory / f"{CHECKPOINT_PREFIX}_{steps}_steps.zip")
    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        normalizer.save(str(directory / f"{CHECKPOINT_PREFIX}_vecnormalize_{steps}_steps.pkl"))
    if getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(directory / f"{CHECKPOINT_PREFIX}_replay_buffer_{steps}_steps.pkl")
    return latest_checkpoint(directory)


# ---------------------------------------------------------------------- training
@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` produced."""

    run_dir: Path
    policy_path: Path
    num_timesteps: int
    resumed_from: int
    wall_s: float


def _make_env_fn(args: Args, scenario: str):
    """A picklable constructor of one sub-env (runs in the worker process under ``spawn``)."""
    kwargs = args.env_kwargs(scenario)
    design = args.design_options()

    def make():
        import gymnasium as gym

        import rover_terrain_env  # noqa: F401  (registers RoverCRM-v0)

        env = gym.make(ENV_ID, **kwargs)
        env.unwrapped.design_options = design  # used by every reset, auto-resets included
        return env

    return make


def build_vec_env(args: Args, seed: int):
    """The training VecEnv (VecMonitor, plus VecNormalize of observations when asked)."""
    from stable_baselines3.common.vec_env import (
        DummyVecEnv,
        SubprocVecEnv,
        VecMonitor,
        VecNormalize,
    )

    env_fns = [_make_env_fn(args, scenario) for scenario in args.sub_env_scenarios()]
    if args.n_envs == 1:
        venv = DummyVecEnv(env_fns)
    else:
        venv = SubprocVecEnv(env_fns, start_method="spawn")
    venv.seed(seed)
    venv = VecMonitor(venv)
    if args.normalize_obs:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=False, clip_obs=10.0, gamma=args.gamma)
    return venv


def _algo_class(algo: str):
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


def train(args: Args, callbacks: Sequence[Any] = ()) -> TrainResult:
    """Train (or resume) a steering policy; returns where the run and the policy are.

    Args:
        args: the run (``args.resume`` set: continue that run from its last checkpoint).
        callbacks: extra SB3 callbacks (one returning False ends training early).
    """
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecNormalize

    from rover_terrain_env.control import PIDGains
    from rover_terrain_env.inputs import as_study_wheel
    from rover_terrain_env.scenarios import get_scenario

    if args.resume is not None:
        run_dir = Path(args.resume)
        saved = load_args(run_dir)
        args = replace(saved, total_timesteps=args.total_timesteps, progress=args.progress)
        checkpoint = latest_checkpoint(run_dir / "checkpoints")
        if checkpoint is None:
            raise ParameterError(f"resume={str(run_dir)!r} holds no checkpoint to resume from")
    else:
        run_dir = Path(args.output_dir) / run_name(args.algo, args.seed, time.time())
        checkpoint = None
    design = args.design_options()  # validated here, not in a worker process
    if args.sine_amplitude is not None:
        get_scenario("sine", {"amplitude": max(args.sine_amplitude)})
    if args.sine_periods is not None:
        for periods in args.sine_periods:
            get_scenario("sine", {"periods": periods})
    if "wheel" in design:
        as_study_wheel(design["wheel"])
    PIDGains.from_dict(design.get("pid", {}))
    args.sub_env_scenarios()  # every scenario has a sub-env
    run_dir.mkdir(parents=True, exist_ok=checkpoint is not None)
    saved_args = replace(args, resume=None).to_json_dict()
    (run_dir / ARGS_FILE).write_text(
        json.dumps({**saved_args, "version": __version__}, indent=2) + "\n"
    )
    (run_dir / "hyperparameters.md").write_text(hyperparameter_table(args))

    # seeding: python, numpy and torch here; the algorithm and the env from the same seed
    import torch

    done = checkpoint.timesteps if checkpoint else 0
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.torch_threads)
    env_seed = (args.seed + done) % TRAIN_SEED_LIMIT  # a resumed run does not replay episodes

    start = time.perf_counter()
    venv = build_vec_env(args, env_seed)
    algo = _algo_class(args.algo)
    if checkpoint is None:
        model = algo("MlpPolicy", venv, seed=args.seed, verbose=0, **hyperparameters(args))
    else:
        if checkpoint.vecnormalize is not None and isinstance(venv, VecNormalize):
            venv = VecNormalize.load(str(checkpoint.vecnormalize), venv.venv)
        model = algo.load(checkpoint.model, env=venv, device=args.device)
        if checkpoint.replay_buffer is not None and args.algo == "sac":
            model.load_replay_buffer(checkpoint.replay_buffer)
    model.set_logger(configure(str(run_dir / "logs" / f"from_{done}"), ["csv"]))
    saver = CheckpointCallback(
        save_freq=max(args.checkpoint_every // args.n_envs, 1),
        save_path=str(run_dir / "checkpoints"),
        name_prefix=CHECKPOINT_PREFIX,
        save_replay_buffer=args.algo == "sac",
        save_vecnormalize=args.normalize_obs,
    )
    bar = progress_callback(args.total_timesteps, enabled=args.progress and sys.stderr.isatty())
    try:
        remaining = args.total_timesteps - model.num_timesteps
        if remaining > 0:
            try:
                model.learn(
                    total_timesteps=remaining,
                    callback=CallbackList([saver, bar, *callbacks]),
                    reset_num_timesteps=False,
                )
            except KeyboardInterrupt:
                save_checkpoint(model, run_dir / "checkpoints")
                raise
        save_checkpoint(model, run_dir / "checkpoints")
        model.save(run_dir / POLICY_FILE)
        if isinstance(venv, VecNormalize):
            venv.save(str(run_dir / VECNORMALIZE_FILE))
    finally:
        venv.close()
    return TrainResult(
        run_dir=run_dir,
        policy_path=run_dir / POLICY_FILE,
        num_timesteps=int(model.num_timesteps),
        resumed_from=done,
        wall_s=time.perf_counter() - start,
    )


def progress_callback(total: int, enabled: bool):
    """An SB3 callback with a tqdm bar over env steps and the mean return of recent episodes.

    Args:
        total: the run's total timesteps (the bar starts at the model's current count).
        enabled: False disables the bar (non-terminal stderr, or ``progress=False``).
    """
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm.auto import tqdm

    class TqdmCallback(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = tqdm(
                total=total,
                initial=self.model.num_timesteps,
                unit="step",
                desc="rl-train",
                disable=not enabled,
            )

        def _on_step(self) -> bool:
            self.bar.update(self.model.num_timesteps - self.bar.n)
            episodes = self.model.ep_info_buffer
            if episodes and self.n_calls % 20 == 0:
                self.bar.set_postfix(
                    ret=f"{np.mean([e['r'] for e in episodes]):.3g}",
                    len=f"{np.mean([e['l'] for e in episodes]):.0f}",
                )
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return TqdmCallback()


# ---------------------------------------------------------------------- trained policies
class TrainedPolicy:
    """A saved policy with its observation statistics, acting deterministically.

    Args:
        path: ``policy.zip`` of a run, a checkpoint zip, or a run directory.
    """

    def __init__(self, path: str | Path) -> None:
        path = Path(path)
        zip_path = path / POLICY_FILE if path.is_dir() else path
        if not zip_path.is_file():
            raise ParameterError(f"policy={str(path)!r} is not a policy zip or a run directory")
        run_dir = run_directory(path)
        self.args = load_args(run_dir)
        self.model = _algo_class(self.args.algo).load(zip_path, device="cpu")
        self.normalizer = self._load_normalizer(zip_path, run_dir)

    def _load_normalizer(self, zip_path: Path, run_dir: Path):
        if not self.args.normalize_obs:
            return None
        match = _CHECKPOINT_MODEL.match(zip_path.name)
        if match:
            stats = zip_path.parent / f"{CHECKPOINT_PREFIX}_vecnormalize_{match.group(1)}_steps.pkl"
        else:
            stats = run_dir / VECNORMALIZE_FILE
        if not stats.is_file():
            raise ParameterError(f"policy {str(zip_path)!r} needs its statistics {str(stats)!r}")
        with stats.open("rb") as handle:  # a file this package wrote (VecNormalize pickles itself)
            normalizer = pickle.load(handle)
        normalizer.training = False
        return normalizer

    @property
    def control(self) -> str:
        """The env control mode the policy acts in (``steer`` or ``pid``)."""
        return self.args.control

    @property
    def timesteps(self) -> int:
        """Env steps the policy was trained for (a checkpoint's, not its run's total)."""
        return int(self.model.num_timesteps)

    def act(self, observation: np.ndarray) -> np.ndarray:
        """Deterministic action ``(1,)`` float32 in [-1, 1] for one observation ``(17,)``."""
        return deterministic_action(self.model, self.normalizer, observation)


def deterministic_action(model: Any, normalizer: Any, observation: np.ndarray) -> np.ndarray:
    """The mean action of ``model`` for one raw observation, normalized as in training.

    Args:
        model: an SB3 algorithm.
        normalizer: its ``VecNormalize`` (statistics are read, not updated), or None.
        observation: ``(17,)`` raw env observation.
    """
    obs = np.asarray(observation, dtype=np.float32)
    if normalizer is not None:
        obs = normalizer.normalize_obs(obs)
    action, _ = model.predict(obs, deterministic=True)
    return np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)


def run_directory(policy: str | Path) -> Path:
    """The run directory of a policy path: the directory itself, a policy's or a checkpoint's."""
    policy = Path(policy)
    directory = policy if policy.is_dir() else policy.parent
    return directory if (directory / ARGS_FILE).is_file() else directory.parent


def held_out_seeds(episodes: int, start: int = 0) -> list[int]:
    """Reset seeds of ``episodes`` evaluation episodes, disjoint from training env seeds."""
    check_int_range("episodes", episodes, 1, 10_000)
    check_int_range("seed_start", start, 0, 2**31)
    return [HELD_OUT_SEED_OFFSET + start + k for k in range(episodes)]
