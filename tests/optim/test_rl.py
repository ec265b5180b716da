"""The RL run setup (``optim.rl.config``) and checkpoints (``optim.rl.train``).

Args validation, run naming, SB3 hyperparameters, checkpoint discovery and saving.

The hyperparameter checks build PPO/SAC models on Gymnasium's ``Pendulum-v1`` (a 1-D continuous
action like the rover's steering) only to verify that every value reaches the model; training,
saving, loading and resuming are then tested on ``RoverCRM-v0`` itself.
"""

import json
import re

import gymnasium as gym
import numpy as np
import pytest

from optim.rl.config import (
    ENV_ID,
    HELD_OUT_SEED_OFFSET,
    MAX_ENVS,
    TRAIN_SEED_LIMIT,
    Args,
    hyperparameter_table,
    hyperparameters,
    run_name,
)
from optim.rl.train import held_out_seeds, latest_checkpoint, save_checkpoint
from rover_terrain_env.validation import ParameterError


def test_defaults_are_valid_and_train_steer_mode_with_ppo():
    args = Args()
    assert (args.algo, args.control, args.scenario_list()) == ("ppo", "steer", ["sine"])
    assert args.design_options() == {}  # the env's scenario wheel and 5.5 / 0 / 1 gains
    assert Args(pid="kp=3").design_options() == {"pid": {"kp": 3.0}}


@pytest.mark.parametrize(
    ("changes", "named"),
    [
        ({"algo": "dqn"}, "algo"),
        ({"control": "full"}, "control"),
        ({"scenarios": "sine,pull"}, "scenarios"),
        ({"scenarios": " , "}, "scenarios"),
        ({"spacing": 0.5}, "spacing"),
        ({"wheel": "r_o=0.1,radius=2"}, "wheel"),
        ({"pid": "kp=oops"}, "pid"),
        ({"control_period": 0.0}, "control_period"),
        ({"max_episode_time": -1.0}, "max_episode_time"),
        ({"randomize_friction": (0.8, 0.4)}, "randomize_friction[1]"),
        ({"n_envs": 0}, "n_envs"),
        ({"gamma": 1.5}, "gamma"),
        ({"net_arch": ()}, "net_arch"),
        ({"net_arch": (64, 0)}, "net_arch"),
        ({"total_timesteps": 0}, "total_timesteps"),
        ({"batch_size": 600, "n_steps": 256, "n_envs": 2}, "batch_size"),
        ({"device": "tpu"}, "device"),
    ],
)
def test_bad_args_raise_parameter_error_naming_the_field(changes, named):
    with pytest.raises(ParameterError, match=re.escape(named)):
        Args(**changes)


def test_batch_size_limit_applies_to_ppo_only():
    Args(algo="sac", batch_size=600, n_steps=256)  # SAC samples its replay buffer, no rollout


def test_env_kwargs_carry_the_run_settings_and_only_the_given_randomization():
    args = Args(spacing=0.04, control="pid", randomize_cohesion=(0.0, 200.0), max_episode_time=2.0)
    kwargs = args.env_kwargs("racetrack")
    assert kwargs["scenario"] == "racetrack"
    assert kwargs["spacing"] == 0.04 and kwargs["control"] == "pid"
    assert kwargs["max_episode_time"] == 2.0
    assert kwargs["randomize"] == {"cohesion": (0.0, 200.0)}
    assert kwargs["path_seed"] is None  # each reset draws a new racetrack from the env RNG
    assert Args().env_kwargs("sine")["randomize"] is None
    assert Args().env_kwargs("sine")["path_randomization"] is None  # the paper's sine


def test_sine_amplitude_range_becomes_the_envs_per_reset_path_randomization():
    args = Args(sine_amplitude=(0.1, 0.3), seed=4)
    assert args.env_kwargs("sine")["path_randomization"] == {"amplitude": (0.1, 0.3)}
    assert args.env_kwargs("racetrack")["path_randomization"] is None


def test_json_round_trip_restores_tuples_and_rejects_unknown_keys():
    args = Args(net_arch=(32, 16), randomize_density=(1500.0, 1800.0), seed=7)
    text = json.dumps(args.to_json_dict())
    assert Args.from_json_dict(json.loads(text)) == args
    with pytest.raises(ParameterError, match="learning_rat"):
        Args.from_json_dict({"learning_rat": 0.1})


def test_run_name_is_env_algo_seed_time():
    assert run_name("sac", 3, 1765684800.7) == f"{ENV_ID}__sac__3__1765684800"


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_every_hyperparameter_reaches_the_sb3_model(algo):
    from stable_baselines3 import PPO, SAC

    args = Args(
        algo=algo,
        learning_rate=1e-3,
        gamma=0.95,
        batch_size=32,
        n_steps=64,
        net_arch=(16, 8),
        buffer_size=500,
        learning_starts=10,
        tau=0.01,
    )
    cls = {"ppo": PPO, "sac": SAC}[algo]
    model = cls("MlpPolicy", gym.make("Pendulum-v1"), seed=0, **hyperparameters(args))
    assert model.learning_rate == args.learning_rate
    assert model.gamma == args.gamma
    assert model.batch_size == args.batch_size
    if algo == "ppo":
        assert model.n_steps == args.n_steps
        assert model.n_epochs == args.n_epochs
        assert model.gae_lambda == args.gae_lambda
        assert model.ent_coef == args.ent_coef
        assert model.policy.net_arch == list(args.net_arch)
        assert float(model.policy.log_std.detach()[0]) == pytest.approx(args.log_std_init)
    else:
        assert model.buffer_size == args.buffer_size
        assert model.learning_starts == args.learning_starts
        assert model.tau == args.tau
        assert model.policy.net_arch == list(args.net_arch)
    table = hyperparameter_table(args)
    for key in hyperparameters(args):
        assert f"| sb3.{key} |" in table
    assert "| spacing | 0.02 |" in table and "| version |" in table


def test_latest_checkpoint_picks_the_most_steps_with_its_companions(tmp_path):
    for steps in (200, 1000, 400):
        (tmp_path / f"rl_model_{steps}_steps.zip").write_bytes(b"")
        (tmp_path / f"rl_model_vecnormalize_{steps}_steps.pkl").write_bytes(b"")
    (tmp_path / "rl_model_replay_buffer_400_steps.pkl").write_bytes(b"")
    (tmp_path / "rl_model_final.zip").write_bytes(b"")  # not a checkpoint name
    found = latest_checkpoint(tmp_path)
    assert found.timesteps == 1000
    assert found.model.name == "rl_model_1000_steps.zip"
    assert found.vecnormalize.name == "rl_model_vecnormalize_1000_steps.pkl"
    assert found.replay_buffer is None  # the buffer of step 400 belongs to another checkpoint
    assert latest_checkpoint(tmp_path / "missing") is None


def test_save_checkpoint_writes_model_and_replay_buffer_found_again(tmp_path):
    from stable_baselines3 import SAC

    args = Args(algo="sac", buffer_size=100, learning_starts=5, batch_size=8, net_arch=(8,))
    model = SAC("MlpPolicy", gym.make("Pendulum-v1"), seed=0, **hyperparameters(args))
    model.learn(total_timesteps=12)
    saved = save_checkpoint(model, tmp_path / "checkpoints")
    assert saved.timesteps == 12 and saved.replay_buffer is not None
    loaded = SAC.load(saved.model)
    assert loaded.num_timesteps == 12
    obs = np.zeros(3, dtype=np.float32)
    assert np.array_equal(
        loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
    )


def test_held_out_seeds_are_disjoint_from_training_seeds():
    seeds = held_out_seeds(5, start=2)
    assert seeds == list(range(HELD_OUT_SEED_OFFSET + 2, HELD_OUT_SEED_OFFSET + 7))
    # training sub-env seeds are (seed [+ timesteps done]) mod TRAIN_SEED_LIMIT + rank
    assert min(seeds) >= TRAIN_SEED_LIMIT + MAX_ENVS
    with pytest.raises(ParameterError, match="seed"):
        Args(seed=TRAIN_SEED_LIMIT)
    with pytest.raises(ParameterError, match="episodes"):
        held_out_seeds(0)


# ---------------------------------------------------------------------- on RoverCRM-v0
#: the cheapest configuration that still runs the whole co-simulation: 8 cm particles (about
#: 1.2k soil particles, one SPH step per ~2 ms of simulated time) and 0.3 s episodes (30 env
#: steps, inside the 0.5 s start hold). These tests check the training machinery on the real
#: env, not what the policy learns.
TINY = {
    "spacing": 0.08,
    "max_episode_time": 0.3,
    "arch": "cpu",
    "n_steps": 64,
    "batch_size": 32,
    "n_epochs": 2,
    "net_arch": (16, 16),
    "progress": False,
}


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    from optim.rl.train import train

    output = tmp_path_factory.mktemp("rl_runs")
    return train(Args(total_timesteps=128, checkpoint_every=64, output_dir=str(output), **TINY))


def test_ppo_trains_on_the_env_and_saves_an_sb3_zip(ppo_run):
    import zipfile

    assert ppo_run.num_timesteps == 128 and ppo_run.resumed_from == 0
    with zipfile.ZipFile(ppo_run.policy_path) as archive:
        assert {"data", "policy.pth", "_stable_baselines3_version"} <= set(archive.namelist())
    saved = json.loads((ppo_run.run_dir / "args.json").read_text())
    assert saved["spacing"] == 0.08 and saved["version"]
    assert latest_checkpoint(ppo_run.run_dir / "checkpoints").timesteps == 128
    log = (ppo_run.run_dir / "logs" / "from_0" / "progress.csv").read_text().splitlines()
    header = log[0].split(",")
    returns = [float(row.split(",")[header.index("rollout/ep_rew_mean")]) for row in log[1:]]
    assert len(returns) == 2 and all(np.isfinite(returns))  # 30-step episodes ended in each rollout


def test_saved_policy_acts_deterministically(ppo_run):
    from optim.rl.train import TrainedPolicy

    env = gym.make(ENV_ID, **Args(**TINY).env_kwargs("sine"))
    obs, _ = env.reset(seed=HELD_OUT_SEED_OFFSET)
    first, second = TrainedPolicy(ppo_run.policy_path), TrainedPolicy(ppo_run.run_dir)
    action = first.act(obs)
    assert action.shape == (1,) and action.dtype == np.float32 and abs(action[0]) <= 1.0
    assert np.array_equal(action, first.act(obs))
    assert np.array_equal(action, second.act(obs))
    final_checkpoint = TrainedPolicy(latest_checkpoint(ppo_run.run_dir / "checkpoints").model)
    assert np.array_equal(action, final_checkpoint.act(obs))  # same weights and statistics
    assert first.normalizer is not None and first.normalizer.obs_rms.mean.shape == (17,)
    obs2, *_ = env.step(action)
    assert np.array_equal(first.act(obs2), second.act(obs2))


def test_resume_continues_the_timestep_count(ppo_run):
    from optim.rl.train import train

    resumed = train(Args(resume=str(ppo_run.run_dir), total_timesteps=192, progress=False))
    assert resumed.run_dir == ppo_run.run_dir
    assert resumed.resumed_from == 128 and resumed.num_timesteps == 192
    assert latest_checkpoint(ppo_run.run_dir / "checkpoints").timesteps == 192
    assert (ppo_run.run_dir / "logs" / "from_128" / "progress.csv").is_file()


def test_sac_in_pid_mode_resumes_with_its_replay_buffer(tmp_path):
    from stable_baselines3 import SAC

    from optim.rl.train import train

    args = Args(
        algo="sac",
        control="pid",
        total_timesteps=40,
        learning_starts=16,
        buffer_size=1000,
        checkpoint_every=1000,
        output_dir=str(tmp_path),
        **TINY,
    )
    first = train(args)
    assert first.num_timesteps == 40
    resumed = train(Args(resume=str(first.run_dir), total_timesteps=56, progress=False))
    assert resumed.resumed_from == 40 and resumed.num_timesteps == 56
    checkpoint = latest_checkpoint(first.run_dir / "checkpoints")
    model = SAC.load(checkpoint.model)
    model.load_replay_buffer(checkpoint.replay_buffer)
    assert model.replay_buffer.size() == 56  # the first 40 transitions were carried over


def test_two_spawned_processes_train_on_sine_and_racetrack(tmp_path):
    """``n_envs=2``: SubprocVecEnv (spawn), sub-envs given the scenarios in turn."""
    from stable_baselines3.common.callbacks import BaseCallback

    from optim.rl.train import train

    class RecordSubEnvs(BaseCallback):
        def _on_training_start(self) -> None:
            self.kinds = type(self.training_env.unwrapped).__name__
            specs = self.training_env.get_attr("spec")
            self.scenarios = [spec.kwargs["scenario"] for spec in specs]
            self.path_seeds = [spec.kwargs["path_seed"] for spec in specs]
            self.designs = self.training_env.get_attr("design_options")

        def _on_step(self) -> bool:
            return True

    recorder = RecordSubEnvs()
    args = Args(
        **{**TINY, "n_steps": 32},
        n_envs=2,
        scenarios="sine,racetrack",
        pid="kp=4",
        total_timesteps=64,
        output_dir=str(tmp_path),
    )
    result = train(args, callbacks=[recorder])
    assert result.num_timesteps == 64
    assert recorder.kinds == "SubprocVecEnv"
    assert recorder.scenarios == ["sine", "racetrack"]
    assert recorder.path_seeds == [None, None]  # tracks drawn from each sub-env's RNG
    assert recorder.designs == [{"pid": {"kp": 4.0}}] * 2
