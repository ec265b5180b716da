"""Configuration of an RL steering run: :class:`Args`, run naming and the SB3 hyperparameters.

Light to import (numpy only: no torch, no SB3, no Taichi), so ``rover-crm rl-train --help``
builds its options from :class:`Args` without loading the learner.
Training is :mod:`optim.rl.train`.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from rover_terrain_env._version import __version__
from rover_terrain_env.fidelity import resolve_spacing
from rover_terrain_env.scenarios import scenario_entry, scenario_names
from rover_terrain_env.validation import (
    ParameterError,
    check_choice,
    check_int_range,
    check_known_keys,
    check_range,
    parse_key_values,
)

ENV_ID = "RoverCRM-v0"
ALGOS = ("ppo", "sac")
#: control modes a policy can be trained in (see the env docstring); "full" also drives throttle
RL_CONTROL_MODES = ("steer", "pid")
#: scenarios with a path to steer along (the registry's steering tasks); racetracks are drawn
#: from the reset seed
RL_SCENARIOS = scenario_names("rover", steering_task=True)
WHEEL_KEYS = ("r_o", "w_r", "g_r", "n_g", "alpha_g")
PID_KEYS = ("kp", "ki", "kd")
CHECKPOINT_PREFIX = "rl_model"
POLICY_FILE = "policy.zip"
VECNORMALIZE_FILE = "vecnormalize.pkl"
ARGS_FILE = "args.json"
#: training env seeds (seed + rank) lie in [0, TRAIN_SEED_LIMIT + MAX_ENVS)
MAX_ENVS = 256
TRAIN_SEED_LIMIT = 2**31 - MAX_ENVS
#: seeds of evaluation episodes start here, above every training env seed
HELD_OUT_SEED_OFFSET = 2**31


@dataclass(kw_only=True)
class Args:
    """Everything that defines one training run (SI units)."""

    algo: str = "ppo"
    """algorithm: ppo (on-policy, many processes) or sac (off-policy, replay buffer)"""
    control: str = "steer"
    """env control mode: steer (action = steering command) or pid (residual on the PID steering)"""
    scenarios: str = "sine"
    """training scenarios, comma-separated, one per sub-env in turn (n_envs at least their
    number): sine, racetrack"""
    wheel: str = ""
    """wheel design as r_o=..,w_r=..,g_r=..,n_g=..,alpha_g=.. (empty: the scenario's wheel)"""
    pid: str = ""
    """steering gains kp=..,ki=..,kd=.. of the env's path follower (empty: 5.5/0/1)"""
    spacing: float = 0.02
    """SPH particle spacing d0 of the training fidelity [m]"""
    control_period: float = 0.01
    """simulated time per env step [s]"""
    max_episode_time: float | None = None
    """simulated time limit of an episode [s] (None: the scenario's)"""
    sine_amplitude: tuple[float, float] | None = None
    """range of the sine path amplitude [m]; every sine episode draws one (None: the paper's)"""
    sine_periods: tuple[float, float] | None = None
    """range of the number of sine periods over the path; every sine episode draws one"""
    randomize_friction: tuple[float, float] | None = None
    """range of the soil friction mu_s = mu_2 drawn at each reset (None: fixed)"""
    randomize_cohesion: tuple[float, float] | None = None
    """range of the soil cohesion drawn at each reset [Pa] (None: fixed)"""
    randomize_density: tuple[float, float] | None = None
    """range of the soil density drawn at each reset [kg/m^3] (None: fixed)"""
    arch: str = "cpu"
    """Taichi backend of the terrain: cpu, cuda or auto"""
    seed: int = 0
    """seed of python, numpy, torch and the algorithm; sub-env i starts from seed + i"""
    total_timesteps: int = 20_000
    """env steps to train for, summed over sub-envs (on resume: the new total)"""
    n_envs: int = 1
    """parallel sub-envs (one process each when > 1)"""
    learning_rate: float = 3e-4
    """Adam learning rate"""
    gamma: float = 0.99
    """discount factor per env step"""
    batch_size: int = 64
    """minibatch size of a gradient step"""
    net_arch: tuple[int, ...] = (64, 64)
    """hidden layer widths of the policy and value networks"""
    log_std_init: float = -1.0
    """initial log standard deviation of the Gaussian action noise"""
    n_steps: int = 256
    """PPO: env steps per sub-env between updates"""
    n_epochs: int = 10
    """PPO: passes over each rollout"""
    gae_lambda: float = 0.95
    """PPO: GAE lambda"""
    clip_range: float = 0.2
    """PPO: policy ratio clip"""
    ent_coef: float = 0.0
    """PPO: entropy bonus coefficient"""
    vf_coef: float = 0.5
    """PPO: value loss coefficient"""
    max_grad_norm: float = 0.5
    """PPO: gradient norm clip"""
    buffer_size: int = 100_000
    """SAC: replay buffer capacity [transitions]"""
    learning_starts: int = 500
    """SAC: env steps collected before the first update"""
    tau: float = 0.005
    """SAC: target network soft-update rate"""
    train_freq: int = 1
    """SAC: env steps (per sub-env) between updates"""
    gradient_steps: int = 1
    """SAC: gradient steps per update"""
    normalize_obs: bool = True
    """normalize observations with running statistics (VecNormalize; rewards stay as they are)"""
    checkpoint_every: int = 5_000
    """env steps between checkpoints"""
    output_dir: str = "runs"
    """directory that holds the run directories"""
    resume: str | None = None
    """run directory to resume from its last checkpoint (its saved args, this total_timesteps)"""
    torch_threads: int = 1
    """torch CPU threads of the learner"""
    device: str = "cpu"
    """torch device of the networks: cpu, cuda or auto"""
    progress: bool = True
    """show a tqdm progress bar (only when stderr is a terminal)"""

    def __post_init__(self) -> None:
        check_choice("algo", self.algo, ALGOS)
        check_choice("control", self.control, RL_CONTROL_MODES)
        for name in self.scenario_list():
            check_choice("scenarios", name, RL_SCENARIOS)
        self.spacing = resolve_spacing(self.spacing)
        check_known_keys("wheel", parse_key_values("wheel", self.wheel), WHEEL_KEYS)
        check_known_keys("pid", parse_key_values("pid", self.pid), PID_KEYS)
        check_range("control_period", self.control_period, 0.0, 1.0, lo_open=True, unit="s")
        if self.max_episode_time is not None:
            check_range("max_episode_time", self.max_episode_time, 0.0, lo_open=True, unit="s")
        for name in (
            "sine_amplitude",
            "sine_periods",
            "randomize_friction",
            "randomize_cohesion",
            "randomize_density",
        ):
            _check_interval(name, getattr(self, name))
        check_choice("arch", self.arch, ("cpu", "cuda", "auto"))
        check_int_range("seed", self.seed, 0, TRAIN_SEED_LIMIT - 1)
        check_int_range("total_timesteps", self.total_timesteps, 1)
        check_int_range("n_envs", self.n_envs, 1, MAX_ENVS)
        check_range("learning_rate", self.learning_rate, 0.0, 1.0, lo_open=True)
        check_range("gamma", self.gamma, 0.0, 1.0)
        check_int_range("batch_size", self.batch_size, 1)
        if not self.net_arch:
            raise ParameterError("net_arch=() must name at least one hidden layer width")
        for width in self.net_arch:
            check_int_range("net_arch", width, 1, 4096)
        check_range("log_std_init", self.log_std_init, -10.0, 2.0)
        check_int_range("n_steps", self.n_steps, 2)
        check_int_range("n_epochs", self.n_epochs, 1)
        check_range("gae_lambda", self.gae_lambda, 0.0, 1.0)
        check_range("clip_range", self.clip_range, 0.0, 1.0, lo_open=True)
        check_range("ent_coef", self.ent_coef, 0.0)
        check_range("vf_coef", self.vf_coef, 0.0)
        check_range("max_grad_norm", self.max_grad_norm, 0.0, lo_open=True)
        check_int_range("buffer_size", self.buffer_size, 1)
        check_int_range("learning_starts", self.learning_starts, 0)
        check_range("tau", self.tau, 0.0, 1.0, lo_open=True)
        check_int_range("train_freq", self.train_freq, 1)
        check_int_range("gradient_steps", self.gradient_steps, 1)
        check_int_range("checkpoint_every", self.checkpoint_every, 1)
        check_int_range("torch_threads", self.torch_threads, 1, 256)
        check_choice("device", self.device, ("cpu", "cuda", "auto"))
        if self.algo == "ppo" and self.batch_size > self.n_steps * self.n_envs:
            raise ParameterError(
                f"batch_size={self.batch_size} is out of range; allowed range "
                f"[1, n_steps * n_envs = {self.n_steps * self.n_envs}] for ppo"
            )

    def scenario_list(self) -> list[str]:
        """The training scenarios, in the order they are given to sub-envs."""
        names = [name.strip() for name in self.scenarios.split(",") if name.strip()]
        if not names:
            raise ParameterError(
                f"scenarios={self.scenarios!r} is empty; allowed: {', '.join(RL_SCENARIOS)}"
            )
        return names

    def sub_env_scenarios(self) -> list[str]:
        """The scenario of each training sub-env: sub-env i runs scenario i modulo their
        number, so every scenario needs a sub-env (``ParameterError`` otherwise). Checked when
        training starts, not when a saved run's arguments load."""
        names = self.scenario_list()
        if self.n_envs < len(names):
            raise ParameterError(
                f"n_envs={self.n_envs} is out of range for scenarios={self.scenarios!r}; allowed "
                f"range [{len(names)}, {MAX_ENVS}]: each scenario needs a sub-env"
            )
        return [names[rank % len(names)] for rank in range(self.n_envs)]

    def design_options(self) -> dict[str, dict[str, float]]:
        """The env reset options of the episode design, ``{"wheel": {...}, "pid": {...}}``.

        A key is present only when given (the env then uses the scenario's wheel / gains).
        """
        given = {
            "wheel": parse_key_values("wheel", self.wheel),
            "pid": parse_key_values("pid", self.pid),
        }
        return {key: values for key, values in given.items() if values}

    def env_kwargs(self, scenario: str) -> dict[str, Any]:
        """``gym.make`` kwargs of one sub-env that runs ``scenario``.

        Every reset draws the path seed from the env RNG (a new racetrack each episode) and,
        with ``sine_amplitude`` / ``sine_periods`` set, a new sine amplitude / number of
        periods from those ranges.
        """
        randomize = {
            name: tuple(interval)
            for name, interval in (
                ("friction", self.randomize_friction),
                ("cohesion", self.randomize_cohesion),
                ("density", self.randomize_density),
            )
            if interval is not None
        }
        keys = scenario_entry(scenario).path_keys
        drawn = {"amplitude": self.sine_amplitude, "periods": self.sine_periods}
        path = {k: tuple(v) for k, v in drawn.items() if k in keys and v is not None} or None
        return {
            "scenario": scenario,
            "spacing": self.spacing,
            "control": self.control,
            "control_period": self.control_period,
            "arch": self.arch,
            "max_episode_time": self.max_episode_time,
            "randomize": randomize or None,
            "path_seed": None,
            "path_randomization": path,
        }

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-able dict of the fields (tuples become lists)."""
        return asdict(self)

    @classmethod
    def from_json_dict(cls, values: dict[str, Any]) -> Args:
        """Inverse of :meth:`to_json_dict`; unknown keys raise ``ParameterError``."""
        check_known_keys("args", values, [f.name for f in fields(cls)])
        tuples = {key: tuple(value) for key, value in values.items() if isinstance(value, list)}
        return cls(**{**values, **tuples})


def _check_interval(name: str, interval: tuple[float, float] | None) -> None:
    if interval is None:
        return
    if len(interval) != 2:
        raise ParameterError(f"{name}={interval!r} must be two numbers lo hi")
    lo = check_range(f"{name}[0]", interval[0])
    check_range(f"{name}[1]", interval[1], lo)


def run_name(algo: str, seed: int, unix_time: float) -> str:
    """``RoverCRM-v0__<algo>__<seed>__<unix time, whole seconds>`` (CleanRL's naming)."""
    return f"{ENV_ID}__{algo}__{seed}__{int(unix_time)}"


def hyperparameters(args: Args) -> dict[str, Any]:
    """Every keyword argument given to the SB3 constructor, besides policy, env and seed."""
    policy_kwargs = {"net_arch": list(args.net_arch), "log_std_init": args.log_std_init}
    common = {
        "learning_rate": args.learning_rate,
        "gamma": args.gamma,
        "batch_size": args.batch_size,
        "use_sde": False,
        "stats_window_size": 100,
        "policy_kwargs": policy_kwargs,
        "device": args.device,
    }
    if args.algo == "ppo":
        return {
            **common,
            "n_steps": args.n_steps,
            "n_epochs": args.n_epochs,
            "gae_lambda": args.gae_lambda,
            "clip_range": args.clip_range,
            "clip_range_vf": None,
            "normalize_advantage": True,
            "ent_coef": args.ent_coef,
            "vf_coef": args.vf_coef,
            "max_grad_norm": args.max_grad_norm,
            "target_kl": None,
        }
    return {
        **common,
        "buffer_size": args.buffer_size,
        "learning_starts": args.learning_starts,
        "tau": args.tau,
        "train_freq": args.train_freq,
        "gradient_steps": args.gradient_steps,
        "ent_coef": "auto",
        "target_update_interval": 1,
        "target_entropy": "auto",
    }


def hyperparameter_table(args: Args) -> str:
    """Markdown table of the run: the SB3 hyperparameters, then the env and run settings."""
    rows = {f"sb3.{key}": value for key, value in hyperparameters(args).items()}
    rows.update({key: value for key, value in args.to_json_dict().items() if key != "resume"})
    rows["version"] = __version__
    lines = ["| parameter | value |", "|---|---|"]
    lines += [f"| {key} | {value} |" for key, value in rows.items()]
    return "\n".join(lines) + "\n"


def load_args(run_dir: str | Path) -> Args:
    """The :class:`Args` saved in a run directory."""
    path = Path(run_dir) / ARGS_FILE
    if not path.is_file():
        raise ParameterError(f"run directory {str(run_dir)!r} has no {ARGS_FILE}")
    values = json.loads(path.read_text())
    values.pop("version", None)
    return Args.from_json_dict(values)
