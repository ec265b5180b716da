"""Tables and figures of a trial store: convergence, best designs, and where the time went.

Per-trial times (seconds), for finished trials:

* ``sim_wall_s``: the evaluation itself, measured in the worker ("simulation only");
* ``overhead_s = fit_s + acq_s``: GP fit or conditioning plus acquisition optimization spent
  producing the trial (0 for centre and Sobol trials);
* ``trial_s = (finished_at - started_at) + overhead_s``: what the trial cost the campaign,
  i.e. the simulation plus transfer and journaling plus the BO overhead (the paper's
  "Sobol samples" and "BO samples" timing categories);
* ``cost_s = sim_wall_s + overhead_s`` (a trial abandoned without ``sim_wall_s`` is charged
  its journal time) and ``cost_ref_s``, the simulation at the speed of the reference machine
  plus the overhead as measured: ``sim_wall_s * REFERENCE_MACHINE_S / reference_s +
  overhead_s``, with ``reference_s`` the reference workload's seconds per pass measured in the
  trial's worker. A trial without a measurement (an error or abandoned trial) takes the median
  of its study stage's; a stage with none has NaN. Campaigns run on different machines or
  hours compare in ``cost_ref_s`` (docs/optimization.md §7).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from optim.bo.space import ALL_PARAMS
from optim.runs.store import target_spacing
from rover_terrain_env.metrics import SCORED_STATUSES

#: seconds per pass of the reference workload on the reference machine: the project's 2-core
#: AMD EPYC VM with both cores free (benchmarks/README.md, median of 44 runs, 2026-12-18)
REFERENCE_MACHINE_S = 0.0375


def trial_times(frame):
    """Finished trials with ``overhead_s``, ``trial_s``, ``cost_s`` and ``cost_ref_s`` columns
    added (seconds; see the module docstring)."""
    import pandas as pd

    done = frame[frame["status"] != "pending"].copy()
    started = pd.to_datetime(done["started_at"], utc=True)
    finished = pd.to_datetime(done["finished_at"], utc=True)
    journal_s = (finished - started).dt.total_seconds()
    done["overhead_s"] = done["fit_s"].fillna(0.0) + done["acq_s"].fillna(0.0)
    done["trial_s"] = journal_s + done["overhead_s"]
    simulation = done["sim_wall_s"].fillna(journal_s)
    done["cost_s"] = simulation + done["overhead_s"]
    stage_median = done.groupby(["study", "stage"])["reference_s"].transform("median")
    reference = done["reference_s"].fillna(stage_median)
    done["cost_ref_s"] = simulation * REFERENCE_MACHINE_S / reference + done["overhead_s"]
    return done


def campaign_curve(frame, config: Mapping | None = None):
    """Best J so far against the cost spent, for a one-stage campaign (rows of
    :meth:`TrialStore.frame`, one study and stage; ``config`` its saved stage config, or None).

    One row per finished trial in journal order: ``study``, ``stage``, ``trial_index``, ``spacing``,
    ``status``, ``target_spacing`` (:func:`~optim.runs.store.target_spacing`), cumulative
    ``hours`` (``cost_s``) and ``hours_ref`` (``cost_ref_s``; NaN when the stage has no
    reference measurement), and ``best``, the lowest J so far among the scored trials at the
    target spacing (NaN before the first)."""
    done = trial_times(frame).sort_values("trial_id")
    target = target_spacing(done, config)
    at_target = np.isclose(done["spacing"], target) & done["status"].isin(SCORED_STATUSES)
    curve = done[["study", "stage", "trial_index", "spacing", "status"]].copy()
    curve["target_spacing"] = target
    curve["hours"] = done["cost_s"].cumsum() / 3600.0
    curve["hours_ref"] = done["cost_ref_s"].cumsum(skipna=False) / 3600.0
    curve["best"] = done["objective"].where(at_target).cummin().ffill()
    return curve.reset_index(drop=True)


def hours_to_reach(curve, level: float, column: str = "hours_ref") -> float:
    """The cost (``column`` of :func:`campaign_curve`) at which the campaign's best J first was
    at or below ``level``; NaN if it never was."""
    reached = curve[curve["best"] <= level]
    return float(reached[column].iloc[0]) if len(reached) else float("nan")


def campaign_table(curves):
    """One row per campaign (``curves``: label -> :func:`campaign_curve`): trials, failures
    (statuses other than scored and pruned), pruned, total ``hours`` and ``hours_ref``, best J
    at the target, and ``hours_ref_to_<label>``: the reference-machine hours it needed to reach
    each campaign's best J (its own included; NaN: never reached, or a campaign of another
    study or target spacing, whose J do not compare)."""
    import pandas as pd

    rows = []
    for label, curve in curves.items():
        statuses = curve["status"]
        row = {
            "campaign": label,
            "target_spacing": _target(curve),
            "trials": len(curve),
            "pruned": int((statuses == "pruned").sum()),
            "failed": int((~statuses.isin([*SCORED_STATUSES, "pruned"])).sum()),
            "hours": curve["hours"].iloc[-1] if len(curve) else np.nan,
            "hours_ref": curve["hours_ref"].iloc[-1] if len(curve) else np.nan,
            "best": curve["best"].min(),
        }
        for other, other_curve in curves.items():
            level = other_curve["best"].min()
            comparable = _same_problem(curve, other_curve) and np.isfinite(level)
            row[f"hours_ref_to_{other}"] = hours_to_reach(curve, level) if comparable else np.nan
        rows.append(row)
    return pd.DataFrame(rows)


def _same_problem(curve, other) -> bool:
    """Whether two campaign curves optimize the same stage of the same study (scenario,
    weights, free parameters) at the same target spacing. Stages after the first also fix
    the other half of the design at their own campaign's earlier results, so their J compare
    only approximately."""
    same_stage = set(zip(curve["study"], curve["stage"], strict=True)) == set(
        zip(other["study"], other["stage"], strict=True)
    )
    return same_stage and bool(np.isclose(_target(curve), _target(other)))


def _target(curve) -> float:
    """A campaign curve's target spacing [m] (NaN for an empty curve)."""
    return float(curve["target_spacing"].iloc[0]) if len(curve) else float("nan")


def plot_campaigns(curves, path: str | Path) -> None:
    """Best J at the target fidelity of each campaign (``curves``: label ->
    :func:`campaign_curve`) against reference-machine hours (left) and trials (right), as a
    PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (by_cost, by_trial) = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for label, curve in curves.items():
        (line,) = by_cost.step(curve["hours_ref"], curve["best"], where="post", label=label)
        by_trial.step(
            np.arange(1, len(curve) + 1), curve["best"], where="post", color=line.get_color()
        )
    by_cost.set_xlabel(f"hours on the reference machine ({REFERENCE_MACHINE_S:g} s per pass)")
    by_trial.set_xlabel("trials")
    by_cost.set_ylabel("best J at the target spacing")
    by_cost.legend(fontsize=8)
    for ax in (by_cost, by_trial):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def time_split(frame):
    """Mean and total seconds per study, stage, kind and spacing: simulation vs BO overhead."""
    done = trial_times(frame)
    groups = done.groupby(["study", "stage", "kind", "spacing"], sort=True)
    table = groups.agg(
        trials=("trial_id", "size"),
        sim_mean_s=("sim_wall_s", "mean"),
        fit_mean_s=("fit_s", "mean"),
        acq_mean_s=("acq_s", "mean"),
        trial_mean_s=("trial_s", "mean"),
        sim_total_s=("sim_wall_s", "sum"),
        overhead_total_s=("overhead_s", "sum"),
        trial_total_s=("trial_s", "sum"),
        cost_ref_total_s=("cost_ref_s", lambda c: c.sum(skipna=False)),
    ).reset_index()
    table["overhead_share"] = table["overhead_total_s"] / table["trial_total_s"]
    return table


def best_designs(frame, top: int = 5):
    """The ``top`` scored trials ("ok" or "timeout") of each study, stage and spacing, lowest
    objective first; a multi-fidelity stage lists its target (finest) spacing first, since J
    at different spacings do not compare."""
    import pandas as pd

    ok = frame[frame["status"].isin(SCORED_STATUSES)]
    cols = ["study", "stage", "trial_index", "kind", "objective", *ALL_PARAMS]
    cols += ["time_s", "rms_error_m", "mean_power_w", "spacing", "seed", "version"]
    parts = [
        group.nsmallest(top, "objective")[cols]
        for _, group in ok.groupby(["study", "stage", "spacing"])
    ]
    if not parts:
        return pd.DataFrame(columns=cols)
    best = pd.concat(parts, ignore_index=True)
    return best.sort_values(["study", "stage", "spacing"], kind="stable", ignore_index=True)


def plot_convergence(
    frame, path: str | Path, configs: Mapping[tuple[str, int], Mapping] | None = None
) -> None:
    """Objective per scored trial (dots, one marker per spacing when a stage has several) and
    best so far at the stage's target spacing (line; ``configs``: the saved stage configs by
    (study, stage), :meth:`TrialStore.stage_configs`), pruned trials at their lower bound
    (triangles) and failures as crosses at the worst scored objective, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    stages = list(frame.groupby(["study", "stage"], sort=True))
    fig, axes = plt.subplots(len(stages), 1, figsize=(7, 2.8 * max(1, len(stages))), squeeze=False)
    colors = {"center": "k", "sobol": "tab:gray", "bo": "tab:blue", "final": "tab:green"}
    markers = ".sd^v"
    for ax, ((study, stage), group) in zip(axes[:, 0], stages, strict=True):
        group = group.sort_values("trial_index")
        spacings = sorted(group["spacing"].dropna().unique(), reverse=True)
        ok = group[group["status"].isin(SCORED_STATUSES)]
        for level, marker in zip(spacings, markers, strict=False):
            at_level = ok[np.isclose(ok["spacing"], level)]
            for kind, color in colors.items():
                part = at_level[at_level["kind"] == kind]
                label = kind if len(spacings) == 1 else f"{kind}, {100 * level:g} cm"
                if len(part):
                    ax.plot(
                        part["trial_index"],
                        part["objective"],
                        marker,
                        ms=3,
                        color=color,
                        label=label,
                    )
        target = target_spacing(group, (configs or {}).get((study, int(stage))))
        at_target = np.isclose(group["spacing"], target) & group["status"].isin(SCORED_STATUSES)
        objective = group["objective"].where(at_target)
        ax.plot(
            group["trial_index"], objective.cummin().ffill(), "-", color="tab:red", label="best"
        )
        pruned = group[group["status"] == "pruned"]
        if len(pruned):
            ax.plot(
                pruned["trial_index"],
                pruned["objective_bound"],
                "v",
                color="tab:purple",
                ms=3,
                label="pruned (bound)",
            )
        failed = group[~group["status"].isin([*SCORED_STATUSES, "pending", "pruned"])]
        if len(failed):
            ax.plot(
                failed["trial_index"],
                np.full(len(failed), ok["objective"].max()),
                "x",
                color="tab:orange",
                ms=4,
                label="failed or abandoned",
            )
        levels = ", ".join(f"{d:g}" for d in spacings)
        ax.set_title(f"{study} stage {stage} (spacing {levels} m)")
        ax.set_xlabel("trial")
        ax.set_ylabel("objective J")
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_cost(frame, path: str | Path) -> None:
    """Distributions of per-trial time (simulation only / Sobol trials / BO trials) as a PNG.

    The legend gives each category's mean and total (hours), as the paper's computational
    cost figures do.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = trial_times(frame)
    categories = [
        ("simulation only", done["sim_wall_s"].dropna()),
        ("Sobol trials", done.loc[done["kind"].isin(["center", "sobol"]), "trial_s"].dropna()),
        ("BO trials", done.loc[done["kind"].isin(["bo", "final"]), "trial_s"].dropna()),
    ]
    fig, ax = plt.subplots(figsize=(7, 4))
    values = [v for _, v in categories if len(v)]
    edges = np.histogram_bin_edges(np.concatenate(values), bins=40) if values else 10
    for label, series in categories:
        if not len(series):
            continue
        text = f"{label}: mean {series.mean():.3g} s, total {series.sum() / 3600:.3g} h"
        ax.hist(series, bins=edges, alpha=0.5, label=text)
    ax.set_xlabel("time per trial [s]")
    ax.set_ylabel("trials")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_report(store_path: str | Path, out_dir: str | Path, top: int = 5) -> dict[str, Path]:
    """Write every table and figure of a store into ``out_dir``; returns name -> path.

    Files: convergence.png, cost.png, best_designs.csv, time_split.csv, trials.csv (all
    columns), trials.json, and the paper code's ``trials.csv`` per stage
    (``paper_trials_<study>_stage<k>.csv``).
    """
    from optim.runs.store import TrialStore

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    with TrialStore(store_path) as store:
        frame = store.frame()
        if frame.empty:
            return written
        written["convergence"] = out / "convergence.png"
        plot_convergence(frame, written["convergence"], store.stage_configs())
        written["cost"] = out / "cost.png"
        plot_cost(frame, written["cost"])
        written["best_designs"] = out / "best_designs.csv"
        best_designs(frame, top).to_csv(written["best_designs"], index=False)
        written["time_split"] = out / "time_split.csv"
        time_split(frame).to_csv(written["time_split"], index=False)
        written["trials_csv"] = out / "trials.csv"
        store.export_csv(written["trials_csv"])
        written["trials_json"] = out / "trials.json"
        store.export_json(written["trials_json"])
        for (study, stage), _ in frame.groupby(["study", "stage"], sort=True):
            path = out / f"paper_trials_{study}_stage{stage}.csv"
            store.export_paper_csv(path, study, int(stage))
            written[f"paper_{study}_{stage}"] = path
    return written
