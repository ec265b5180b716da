"""``rover-crm rl-train`` / ``rl-eval``: option parsing, one-line errors, the comparison table.

The table, statistics and figure are checked on hand-built episode records (their numbers are
only inputs here; the expected statistics are recomputed with :mod:`statistics`). The run on the
real environment is in ``test_rl_env.py``.
"""

import argparse
import math
import statistics
from dataclasses import fields

import numpy as np
import pandas as pd
import pytest

from optim.commands import rl_train
from optim.rl.compare import (
    EpisodeRecord,
    best_ok_trial,
    episodes_frame,
    paired_differences,
    paired_markdown,
    plot_trajectories,
    summary_frame,
    summary_markdown,
)
from optim.rl.config import Args
from rover_terrain_env.cli import main
from rover_terrain_env.validation import ParameterError


def test_every_args_field_is_an_option_with_its_docstring_as_help():
    docs = rl_train.field_docs(Args)
    assert set(docs) == {spec.name for spec in fields(Args)}
    assert all(docs.values())
    parser = argparse.ArgumentParser()
    rl_train.add_arguments(parser)
    defaults = rl_train.args_from_namespace(parser.parse_args([]))
    assert defaults == Args()
    help_text = parser.format_help()
    assert docs["n_steps"] in " ".join(help_text.split())


def test_options_parse_into_typed_args():
    parser = argparse.ArgumentParser()
    rl_train.add_arguments(parser)
    namespace = parser.parse_args(
        [
            "--algo",
            "sac",
            "--control",
            "pid",
            "--randomize-friction",
            "0.4",
            "0.8",
            "--net-arch",
            "32",
            "16",
            "--no-normalize-obs",
            "--max-episode-time",
            "1.5",
            "--spacing",
            "0.04",
            "--wheel",
            "r_o=0.1,n_g=10",
        ]
    )
    args = rl_train.args_from_namespace(namespace)
    assert args.algo == "sac" and args.control == "pid"
    assert args.randomize_friction == (0.4, 0.8)
    assert args.net_arch == (32, 16)
    assert args.normalize_obs is False
    assert args.max_episode_time == 1.5 and args.spacing == 0.04
    assert args.design_options() == {"wheel": {"r_o": 0.1, "n_g": 10.0}}


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["rl-train", "--algo", "a2c"], "algo"),
        (["rl-train", "--gamma", "2"], "gamma"),
        (["rl-train", "--wheel", "r_o"], "wheel"),
        (["rl-train", "--wheel", "r_o=0.3,w_r=1,g_r=0.1,n_g=8,alpha_g=90"], "wheel.r_o"),
        (["rl-train", "--wheel", "r_o=0.2"], "wheel.r_o=0.2 is out of range; allowed range [0.05"),
        (["rl-train", "--sine-amplitude", "0.1", "5"], "amplitude"),
        (["rl-train", "--resume", "no_such_run"], "no_such_run"),
        (["rl-train", "--scenarios", "sine,racetrack"], "n_envs=1 is out of range"),
        (
            ["rl-eval", "missing.zip", "--wheel", "r_o=0.1,w_r=1,g_r=0.1,n_g=40,alpha_g=90"],
            "wheel.n_g",
        ),
        (["rl-eval", "missing.zip", "--scenario", "pull"], "--scenario"),
        (["rl-eval", "missing.zip", "--path-seed", "-3"], "--path-seed"),
        (["rl-eval", "missing.zip", "--episodes", "0"], "episodes"),
        (["rl-eval", "missing.zip", "--store", "trials.db"], "--study"),
        (["rl-eval", "missing.zip", "--pid", "kp=-1"], "pid.kp"),
        (["rl-eval", "missing.zip", "--spacing", "1"], "spacing"),
        (["rl-eval", "missing.zip"], "missing.zip"),
        (["rl-eval", "missing.zip", "--wheel", "r_o=0.1"], "missing.zip"),  # partial: accepted
        (["rl-eval", "missing.zip", "--equal-budget"], "--equal-budget needs --store"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, named, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert named in err
    assert not (tmp_path / "runs").exists()  # nothing was started


def _record(controller, seed, status, time_s, rms, power, objective):
    xy = np.column_stack([np.linspace(0.0, 1.0, 5), np.full(5, 0.01 * seed)])
    metrics = {
        "status": status,
        "time_s": time_s,
        "rms_error_m": rms,
        "mean_power_w": power,
        "objective": objective,
        "scenario": "sine",
        "spacing": 0.04,
        "seed": seed + 100,
        "version": "test",
    }
    return EpisodeRecord(controller, seed, metrics, -objective, xy, xy + np.array([0.0, 0.05]))


@pytest.fixture
def records():
    return [
        _record("rl", 1, "ok", 2.0, 0.02, 30.0, 4.0),
        _record("pid", 1, "ok", 2.2, 0.03, 32.0, 4.5),
        _record("rl", 2, "ok", 2.4, 0.04, 34.0, 5.0),
        _record("pid", 2, "ok", 2.1, 0.05, 31.0, 4.7),
        _record("rl", 3, "flipped", 0.7, 0.30, 60.0, math.nan),
        _record("pid", 3, "ok", 2.3, 0.04, 33.0, 4.6),
    ]


def test_summary_has_mean_and_spread_over_ok_episodes_only(records):
    summary = summary_frame(episodes_frame(records)).set_index("controller")
    assert summary.loc["rl", "episodes"] == 3 and summary.loc["rl", "ok"] == 2
    assert summary.loc["rl", "time_s_mean"] == pytest.approx(statistics.mean([2.0, 2.4]))
    assert summary.loc["rl", "rms_error_m_std"] == pytest.approx(statistics.stdev([0.02, 0.04]))
    assert summary.loc["pid", "objective_mean"] == pytest.approx(statistics.mean([4.5, 4.7, 4.6]))
    assert summary.loc["pid", "mean_power_w_std"] == pytest.approx(statistics.stdev([32, 31, 33]))
    table = summary_markdown(summary.reset_index())
    lines = table.strip().splitlines()
    assert lines[0].startswith("| controller | ok / episodes | time [s]")
    assert lines[2].startswith("| rl | 2 / 3 | 2.2 ± 0.28 |")
    assert lines[3].startswith("| pid | 3 / 3 |")


def test_episodes_frame_records_provenance(records):
    frame = episodes_frame(records)
    assert list(frame["controller"]) == ["rl", "pid"] * 3
    assert set(frame["spacing"]) == {0.04} and set(frame["version"]) == {"test"}
    assert list(frame["episode_seed"][:2]) == [101, 101]


def test_trajectory_figure_is_a_png_with_one_panel_per_seed(records, tmp_path):
    path = plot_trajectories(records, tmp_path / "trajectories.png")
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image

    one_seed = plot_trajectories(records[:2], tmp_path / "one.png")
    height_three = matplotlib.image.imread(path).shape[0]
    height_one = matplotlib.image.imread(one_seed).shape[0]
    assert height_three == pytest.approx(3 * height_one, rel=0.05)  # panels stack vertically


def test_the_best_ok_trial_has_the_lowest_objective_among_finished_runs():
    trials = pd.DataFrame(
        {
            "status": ["ok", "ok", "diverged", "ok", "pending"],
            "objective": [5.0, 3.5, math.nan, 4.0, math.nan],
            "kp": [5.5, 3.0, 9.0, 4.0, 1.0],
            "ki": [0.0, 0.2, 0.1, 0.0, 0.0],
            "kd": [1.0, 0.5, 2.0, 1.5, 0.0],
        }
    )
    best = best_ok_trial(trials)
    assert (best["kp"], best["ki"], best["kd"]) == (3.0, 0.2, 0.5)
    with pytest.raises(ParameterError, match="status ok"):
        best_ok_trial(trials[trials["status"] != "ok"])
    with pytest.raises(ParameterError, match="kd"):
        best_ok_trial(trials.drop(columns="kd"))


def test_rl_train_then_rl_eval_on_a_tiny_configuration(tmp_path, capsys):
    """The two commands on the real env: 8 cm particles, short episodes that end as "timeout".

    Evaluation runs 0.7 s, past the 0.5 s start hold after which the cross-track error counts.
    """
    import json

    argv = [
        "rl-train",
        "--spacing",
        "0.08",
        "--max-episode-time",
        "0.3",
        "--total-timesteps",
        "64",
        "--checkpoint-every",
        "32",
        "--n-steps",
        "32",
        "--batch-size",
        "16",
        "--n-epochs",
        "1",
        "--net-arch",
        "8",
        "--output-dir",
        str(tmp_path / "runs"),
        "--no-progress",
    ]
    assert main(argv) == 0
    trained = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    out = tmp_path / "eval"
    evaluate = ["rl-eval", trained["policy"], "--episodes", "1", "--max-episode-time", "0.7"]
    assert main([*evaluate, "--out", str(out)]) == 0
    table = capsys.readouterr().out
    assert table.startswith("| controller | ok / episodes |")
    assert "| rl | 0 / 1 |" in table and "| pid | 0 / 1 |" in table
    assert table.startswith((out / "summary.md").read_text())
    assert "| rl - pid |" in table and "n/a (0)" in table  # no scored pair: both timed out
    assert (out / "paired.md").read_text() in table and (out / "budget.md").read_text() in table
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary["controller"]) == ["rl", "pid"]
    assert set(summary["spacing"]) == {0.08} and summary["pid"][1] == "kp=5.5,ki=0,kd=1"
    episodes = pd.read_csv(out / "episodes.csv")
    assert list(episodes["status"]) == ["timeout", "timeout"]
    assert episodes["episode_seed"].nunique() == 1  # both controllers ran the same episode
    assert np.isfinite(episodes[["time_s", "rms_error_m", "mean_power_w"]].to_numpy()).all()
    assert (episodes["time_s"] >= 0.7).all() and (episodes["rms_error_m"] > 0.0).all()
    assert (out / "trajectories.png").read_bytes()[:4] == b"\x89PNG"
    # against a BO-tuned baseline, and the policy's checkpoint at the BO's simulated time
    store = _gains_store(tmp_path / "looped.db")
    tuned = tmp_path / "eval_tuned"
    argv = [*evaluate, "--store", str(store), "--study", "looped", "--equal-budget"]
    assert main([*argv, "--out", str(tuned)]) == 0
    table = capsys.readouterr().out
    episodes = pd.read_csv(tuned / "episodes.csv")
    assert list(episodes["controller"]) == ["rl", "rl @ 32 steps", "pid", "pid tuned"]
    assert "| rl - pid tuned |" in table and "BO: 2 episodes" in table
    assert "| rl | RL: 64 env steps |" in table
    assert "| rl @ 32 steps | RL: 32 env steps |" in table  # the checkpoint's own budget


def _gains_store(path):
    """A store with one looped gains stage of two scored trials (0.2 s simulated each, less
    than the tiny policy's 64 training steps of 0.01 s)."""
    from optim.bo.space import PID_PARAMS, DesignSpace
    from optim.runs.store import TrialStore

    wheel = {"r_o": 0.1, "w_r": 1.0, "g_r": 0.15, "n_g": 8, "alpha_g": 90.0}
    with TrialStore(path) as store:
        space = DesignSpace.create(PID_PARAMS, wheel)
        store.save_stage("looped", 2, {"space": space.to_dict()})
        for index, gains in enumerate(((4.0, 0.0, 0.5), (6.0, 0.1, 1.0))):
            params = {**wheel, **dict(zip(PID_PARAMS, gains, strict=True))}
            trial = store.start_trial(
                study="looped",
                stage=2,
                trial_index=index,
                kind="sobol",
                params=params,
                spacing=0.08,
                seed=0,
            )
            store.finish_trial(trial, status="ok", objective=5.0 - index, metrics={"time_s": 0.2})
    return path


def test_the_tuned_baseline_is_the_last_gains_stage_with_its_wheel(tmp_path):
    from optim.bo.space import PID_PARAMS, WHEEL_PARAMS, DesignSpace
    from optim.rl.compare import tuned_baseline
    from optim.runs.store import TrialStore

    path = tmp_path / "campaign.db"
    wheel_a = {"r_o": 0.1, "w_r": 1.0, "g_r": 0.15, "n_g": 8, "alpha_g": 90.0}
    wheel_b = {"r_o": 0.12, "w_r": 1.2, "g_r": 0.1, "n_g": 10, "alpha_g": 80.0}
    stages = {
        1: (WHEEL_PARAMS, [("ok", 2.0, wheel_a, (5.5, 0.0, 1.0))]),  # a better J, no gains
        2: (
            PID_PARAMS,
            [
                ("ok", 4.2, wheel_b, (5.5, 0.0, 1.0)),
                ("ok", 3.9, wheel_b, (2.5, 0.1, 0.4)),
                ("stuck", None, wheel_b, (9, 1, 2)),
            ],
        ),
    }
    with TrialStore(path) as store:
        for stage, (free, trials) in stages.items():
            values = {**wheel_b, "kp": 5.5, "ki": 0.0, "kd": 1.0}
            fixed = {k: v for k, v in values.items() if k not in free}
            space = DesignSpace.create(free, fixed)
            store.save_stage("looped", stage, {"space": space.to_dict()})
            for index, (status, objective, wheel, (kp, ki, kd)) in enumerate(trials):
                params = {**wheel, "kp": kp, "ki": ki, "kd": kd}
                trial = store.start_trial(
                    study="looped",
                    stage=stage,
                    trial_index=index,
                    kind="sobol",
                    params=params,
                    spacing=0.02,
                    seed=0,
                )
                store.finish_trial(
                    trial, status=status, objective=objective, metrics={"time_s": 3.0}
                )
    tuned = tuned_baseline(path, "looped")
    assert tuned.gains == {"kp": 2.5, "ki": 0.1, "kd": 0.4} and tuned.wheel == wheel_b
    assert tuned.episodes == 3 and tuned.simulated_s == pytest.approx(9.0)
    assert "stage 2" in tuned.source
    with TrialStore(path) as store:
        store.save_stage("pull", 1, {"space": DesignSpace.create(WHEEL_PARAMS).to_dict()})
        trial = store.start_trial(
            study="pull",
            stage=1,
            trial_index=0,
            kind="center",
            params={**wheel_a, "kp": 5.5, "ki": 0.0, "kd": 1.0},
            spacing=0.02,
            seed=0,
        )
        store.finish_trial(trial, status="ok", objective=1.0)
    with pytest.raises(ParameterError, match="optimizes no steering gain"):
        tuned_baseline(path, "pull")
    with pytest.raises(ParameterError, match="other"):
        tuned_baseline(path, "other")
    with pytest.raises(ParameterError, match=r"missing\.db"):
        tuned_baseline(tmp_path / "missing.db", "looped")
    assert not (tmp_path / "missing.db").exists()


def test_paired_differences_pair_seeds_and_pool_policies(records):
    """RL minus PID over the seeds both scored; seed 3 (RL flipped) drops out; the bootstrap
    interval holds the mean; two policies pool per seed."""
    episodes = episodes_frame(records)
    table = paired_differences(episodes, ["rl"], "pid", resamples=2000)
    objective = table.set_index("metric").loc["objective"]
    assert objective["pairs"] == 2
    assert objective["mean"] == pytest.approx(statistics.mean([4.0 - 4.5, 5.0 - 4.7]))
    assert objective["ci_low"] <= objective["mean"] <= objective["ci_high"]
    assert objective["ci_low"] == pytest.approx(-0.5) and objective["ci_high"] == pytest.approx(0.3)
    twin = episodes[episodes["controller"] == "rl"].assign(controller="rl b")
    twin["objective"] = twin["objective"] - 1.0
    both = pd.concat([episodes, twin], ignore_index=True)
    pooled = paired_differences(both, ["rl", "rl b"], "pid", resamples=2000)
    pooled = pooled[(pooled["policy"] == "all policies") & (pooled["metric"] == "objective")].iloc[
        0
    ]
    assert pooled["pairs"] == 4
    assert pooled["mean"] == pytest.approx(statistics.mean([-0.5, 0.3, -1.5, -0.7]))
    assert "rl - pid" in paired_markdown(table) and "(2)" in paired_markdown(table)


def test_policies_trained_on_other_env_settings_cannot_be_paired():
    from types import SimpleNamespace

    from optim.rl.compare import _shared_env_kwargs

    same = [(f"rl {i}", SimpleNamespace(args=Args(seed=i))) for i in range(3)]
    assert _shared_env_kwargs(same, "sine")["spacing"] == Args().spacing
    other = [*same, ("rl coarse", SimpleNamespace(args=Args(spacing=0.04)))]
    with pytest.raises(ParameterError, match="spacing"):
        _shared_env_kwargs(other, "sine")


def test_sine_periods_join_the_per_reset_path_randomization():
    kwargs = Args(sine_amplitude=(0.1, 0.3), sine_periods=(1.0, 2.0)).env_kwargs("sine")
    assert kwargs["path_randomization"] == {"amplitude": (0.1, 0.3), "periods": (1.0, 2.0)}
    assert Args(sine_periods=(1.0, 2.0)).env_kwargs("racetrack")["path_randomization"] is None
