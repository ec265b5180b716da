"""Report: time split, best designs, figures and exports from a synthetic store."""

from __future__ import annotations

import numpy as np
import pytest

from optim.runs.report import (
    REFERENCE_MACHINE_S,
    best_designs,
    campaign_curve,
    campaign_table,
    hours_to_reach,
    plot_campaigns,
    time_split,
    trial_times,
    write_report,
)
from optim.runs.store import TrialStore
from rover_terrain_env.cli import main

DESIGN = {
    "r_o": 0.1,
    "w_r": 1.0,
    "g_r": 0.15,
    "n_g": 8.0,
    "alpha_g": 90.0,
    "kp": 5.5,
    "ki": 0.0,
    "kd": 1.0,
}
METRICS = {"time_s": 2.0, "rms_error_m": 0.02, "mean_power_w": 30.0, "side_slip_rms_rad": 0.1}


def _synthetic_store(path):
    """Stage 1: centre + 3 Sobol (sim 10 s) + 2 BO (sim 10 s, fit 1 s, acq 0.5 s), one
    failed Sobol trial; stage 2: two Sobol trials."""
    with TrialStore(path) as store:
        store.save_stage("looped", 1, {"scenario": "sine", "space": {"free": ["r_o"]}})
        kinds = ["center", "sobol", "sobol", "sobol", "bo", "bo"]
        for index, kind in enumerate(kinds):
            overhead = (1.0, 0.5) if kind == "bo" else (0.0, 0.0)
            tid = store.start_trial(
                study="looped",
                stage=1,
                trial_index=index,
                kind=kind,
                params={**DESIGN, "r_o": 0.06 + 0.01 * index},
                spacing=0.02,
                seed=0,
                fit_s=overhead[0],
                acq_s=overhead[1],
            )
            status = "stuck" if index == 2 else "ok"
            store.finish_trial(
                tid, status=status, metrics=METRICS, objective=10.0 - index, sim_wall_s=10.0
            )
        for index in range(2):
            tid = store.start_trial(
                study="looped",
                stage=2,
                trial_index=index,
                kind="sobol",
                params=DESIGN,
                spacing=0.02,
                seed=0,
            )
            store.finish_trial(
                tid, status="ok", metrics=METRICS, objective=3.0 + index, sim_wall_s=5.0
            )
        return store.frame()


def test_time_split_separates_simulation_and_overhead(tmp_path):
    frame = _synthetic_store(tmp_path / "s.db")
    table = time_split(frame).set_index(["stage", "kind"])
    bo = table.loc[(1, "bo")]
    assert bo["trials"] == 2 and bo["sim_total_s"] == 20.0
    assert bo["fit_mean_s"] == 1.0 and bo["acq_mean_s"] == 0.5
    assert bo["overhead_total_s"] == 3.0
    # trial_s = journal wall time (tiny here) + overhead
    assert bo["trial_total_s"] == pytest.approx(3.0, abs=0.5)
    assert table.loc[(1, "sobol")]["overhead_total_s"] == 0.0
    assert (trial_times(frame)["overhead_s"] >= 0).all()


def test_best_designs_are_sorted_and_skip_failures(tmp_path):
    frame = _synthetic_store(tmp_path / "s.db")
    best = best_designs(frame, top=2)
    stage1 = best[best["stage"] == 1]
    assert list(stage1["trial_index"]) == [5, 4]
    assert list(best[best["stage"] == 2]["objective"]) == [3.0, 4.0]


def test_write_report_and_cli(tmp_path, capsys):
    _synthetic_store(tmp_path / "s.db")
    written = write_report(tmp_path / "s.db", tmp_path / "out")
    for name in ("convergence", "cost"):
        data = written[name].read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    paper = written["paper_looped_1"].read_text().splitlines()
    assert len(paper) == 1 + 5  # header + the five successful stage-1 trials
    assert main(["report", str(tmp_path / "s.db"), "--out", str(tmp_path / "cli")]) == 0
    out = capsys.readouterr().out
    assert "best designs" in out and "time split" in out
    assert (tmp_path / "cli" / "time_split.csv").exists()


def _campaign_store(path, trials, reference_s, study="pull", stage=1):
    """One stage of ``study``; ``trials``: (spacing, status, J, sim seconds) per trial, and
    optionally the trial's own reference_s as a fifth field (else ``reference_s``)."""
    with TrialStore(path) as store:
        store.save_stage(study, stage, {"scenario": "pull", "space": {"free": ["r_o"]}})
        for index, (spacing, status, objective, sim_s, *own) in enumerate(trials):
            tid = store.start_trial(
                study=study,
                stage=stage,
                trial_index=index,
                kind="sobol",
                params=DESIGN,
                spacing=spacing,
                seed=0,
            )
            store.finish_trial(
                tid,
                status=status,
                metrics=METRICS,
                objective=objective,
                sim_wall_s=sim_s,
                reference_s=own[0] if own else reference_s,
            )
        return store.frame()


def test_campaign_costs_are_compared_at_the_reference_machine_speed(tmp_path):
    """A campaign on a machine twice as slow as the reference (reference_s twice
    REFERENCE_MACHINE_S) is charged half its seconds; only target-spacing J count as best."""
    slow_machine = 2.0 * REFERENCE_MACHINE_S
    multi = _campaign_store(
        tmp_path / "mf.db",
        [
            (0.03, "ok", 1.0, 36.0),
            (0.02, "ok", 5.0, 72.0),
            (0.03, "flipped", None, 36.0),
            (0.02, "ok", 3.0, 72.0),
        ],
        slow_machine,
    )
    single = _campaign_store(
        tmp_path / "sf.db",
        [(0.02, "ok", 4.0, 36.0), (0.02, "pruned", None, 18.0)],
        REFERENCE_MACHINE_S,
    )
    curve = campaign_curve(multi)
    assert curve["hours"].tolist() == pytest.approx([0.01, 0.03, 0.04, 0.06])
    assert curve["hours_ref"].tolist() == pytest.approx([0.005, 0.015, 0.02, 0.03])
    # the 3 cm J = 1 is not a result at the target; best so far: NaN, 5, 5, 3
    assert np.isnan(curve["best"][0]) and curve["best"][1:].tolist() == [5.0, 5.0, 3.0]
    assert hours_to_reach(curve, 4.0) == pytest.approx(0.03)
    assert np.isnan(hours_to_reach(curve, 2.0))
    table = campaign_table({"mf": curve, "sf": campaign_curve(single)}).set_index("campaign")
    assert table.loc["mf", "failed"] == 1 and table.loc["sf", "pruned"] == 1
    assert table.loc["mf", "best"] == 3.0 and table.loc["sf", "best"] == 4.0
    assert table.loc["mf", "hours_ref_to_sf"] == pytest.approx(0.03)
    assert table.loc["sf", "hours_ref_to_sf"] == pytest.approx(0.01)
    assert np.isnan(table.loc["sf", "hours_ref_to_mf"])
    plot_campaigns({"mf": curve, "sf": campaign_curve(single)}, tmp_path / "c.png")
    assert (tmp_path / "c.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_campaign_before_its_first_target_trial_has_no_best(tmp_path):
    """A multi-fidelity campaign that has so far run only its cheap level: J at 3 cm is not a
    result at the 2 cm target its stage config names, so there is no best yet, and the
    campaign does not compare with one whose finest trials ran at 3 cm."""
    trials = [(0.03, "ok", 2.0, 36.0), (0.03, "ok", 1.0, 36.0)]
    frame = _campaign_store(tmp_path / "early.db", trials, REFERENCE_MACHINE_S)
    config = {"spacing": 0.02, "fidelities": [0.03, 0.02]}
    early = campaign_curve(frame, config)
    assert early["target_spacing"].eq(0.02).all() and early["best"].isna().all()
    unknown = campaign_curve(frame)  # without its config, the finest spacing present counts
    assert unknown["best"].tolist() == [2.0, 1.0]
    table = campaign_table({"early": early, "coarse": unknown}).set_index("campaign")
    assert table.loc["early", "target_spacing"] == 0.02
    assert np.isnan(table.loc["coarse", "hours_ref_to_early"])
    assert np.isnan(table.loc["early", "hours_ref_to_coarse"])


def test_a_stage_without_a_reference_leaves_the_reference_hours_unknown(tmp_path):
    frame = _campaign_store(tmp_path / "old.db", [(0.02, "ok", 4.0, 36.0)], None)
    assert np.isnan(campaign_curve(frame)["hours_ref"]).all()


def test_a_trial_without_a_measurement_takes_its_stage_median(tmp_path):
    """An error trial measures nothing: it is charged at the stage's median machine speed,
    and the campaign's reference hours stay known; an abandoned trial without a wall time is
    charged its journal time (tiny here)."""
    trials = [
        (0.02, "ok", 4.0, 36.0, REFERENCE_MACHINE_S),
        (0.02, "error", None, 36.0, None),
        (0.02, "hung", None, None, None),
        (0.02, "ok", 3.0, 36.0, REFERENCE_MACHINE_S),
    ]
    curve = campaign_curve(_campaign_store(tmp_path / "gap.db", trials, None))
    assert curve["hours_ref"].tolist() == pytest.approx([0.01, 0.02, 0.02, 0.03], abs=1e-4)
    assert curve["best"].tolist()[-1] == 3.0


def test_campaigns_of_other_studies_or_stages_are_not_compared(tmp_path):
    """A pull stage is compared with itself only: not with a joint study, nor with the gains
    stage of a looped study, whose J weigh other terms."""

    def curve(name, **where):
        trials = [(0.02, "ok", 1.0, 36.0)]
        store = _campaign_store(tmp_path / f"{name}.db", trials, REFERENCE_MACHINE_S, **where)
        return campaign_curve(store)

    curves = {
        "pull": curve("p"),
        "joint": curve("j", study="joint"),
        "gains": curve("g", study="looped", stage=2),
        "wheel": curve("w", study="looped", stage=1),
    }
    table = campaign_table(curves).set_index("campaign")
    assert table.loc["pull", "hours_ref_to_pull"] == pytest.approx(0.01)
    assert np.isnan(table.loc["pull", "hours_ref_to_joint"])
    assert np.isnan(table.loc["wheel", "hours_ref_to_gains"])
    assert table.loc["wheel", "hours_ref_to_wheel"] == pytest.approx(0.01)


def test_report_cli_compares_several_stores(tmp_path, capsys):
    _campaign_store(tmp_path / "mf.db", [(0.02, "ok", 3.0, 36.0)], REFERENCE_MACHINE_S)
    _campaign_store(tmp_path / "sf.db", [(0.02, "ok", 4.0, 72.0)], REFERENCE_MACHINE_S)
    stores = [str(tmp_path / "mf.db"), str(tmp_path / "sf.db")]
    assert main(["report", *stores, "--out", str(tmp_path / "both")]) == 0
    assert "campaigns" in capsys.readouterr().out
    table = (tmp_path / "both" / "campaigns.csv").read_text()
    assert "hours_ref_to_sf" in table
    assert (tmp_path / "both" / "campaigns.png").exists()
    assert (tmp_path / "both" / "mf" / "convergence.png").exists()
    (tmp_path / "other").mkdir()
    _campaign_store(tmp_path / "other" / "mf.db", [(0.02, "ok", 3.0, 36.0)], None)
    assert main(["report", stores[0], str(tmp_path / "other" / "mf.db")]) == 2
    assert "file names" in capsys.readouterr().err


def test_best_designs_of_a_multi_fidelity_stage_are_listed_per_spacing(tmp_path):
    frame = _campaign_store(
        tmp_path / "mf.db",
        [(0.03, "ok", 1.0, 36.0), (0.02, "ok", 5.0, 72.0), (0.02, "ok", 4.0, 72.0)],
        REFERENCE_MACHINE_S,
    )
    best = best_designs(frame, top=5)
    assert best["spacing"].tolist() == [0.02, 0.02, 0.03]  # the target first
    assert best["objective"].tolist() == [4.0, 5.0, 1.0]
