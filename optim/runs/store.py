"""SQLite journal of optimization trials: one row per trial, committed at once.

The file is in WAL mode with ``synchronous=FULL``: a trial is on disk when
:meth:`TrialStore.start_trial` or :meth:`TrialStore.finish_trial` returns, so a campaign killed at
any point (even SIGKILL) loses nothing it has recorded. A trial is first written as ``pending``
with its parameters before it is evaluated, and completed in place; ``UNIQUE(study, stage,
trial_index)`` rules out duplicates. On resume, pending rows are evaluated again under the same
id (see :mod:`optim.studies.stages`).

Besides ``trials``, a ``stages`` table records each stage's configuration (design space,
weights, budget...), so that ``--resume`` can check that it continues the same campaign.
A trial records how it was made: fidelity (``spacing``), seed, package version, and the
result's formula set and preset; a pruned trial keeps its ``objective_bound``; ``reference_s``
is the worker machine's speed measured after the trial (docs/optimization.md §7). A store
from an earlier version gains the newer columns (empty) when opened.
"""

from __future__ import annotations

import json
import math
import sqlite3
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd

from optim.bo.space import ALL_PARAMS, PID_PARAMS
from rover_terrain_env.metrics import SCORED_STATUSES

METRIC_COLUMNS: tuple[str, ...] = ("time_s", "rms_error_m", "mean_power_w", "side_slip_rms_rad")
TIMING_COLUMNS: tuple[str, ...] = ("sim_wall_s", "fit_s", "acq_s")
#: columns of :meth:`TrialStore.frame`, in order
COLUMNS: tuple[str, ...] = (
    *("trial_id", "study", "stage", "trial_index", "kind", "status"),
    *ALL_PARAMS,
    "objective",
    "objective_bound",
    *METRIC_COLUMNS,
    *("spacing", "seed", "version", "formula_set", "preset"),
    *TIMING_COLUMNS,
    *("started_at", "finished_at", "reason"),
    "reference_s",
)
#: columns added after the first release, with their SQL types (added to older stores)
_ADDED_COLUMNS: dict[str, str] = {
    "objective_bound": "REAL",
    "formula_set": "TEXT",
    "preset": "TEXT",
    "reference_s": "REAL",
}
#: how a trial was chosen: the cube centre (or incumbent), Sobol, BO, or the final
#: recommendation of a multi-fidelity stage evaluated at the target fidelity
KINDS = ("center", "sobol", "bo", "final")

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS trials (
    trial_id INTEGER PRIMARY KEY AUTOINCREMENT,
    study TEXT NOT NULL, stage INTEGER NOT NULL, trial_index INTEGER NOT NULL,
    kind TEXT NOT NULL, status TEXT NOT NULL,
    {", ".join(f"{p} REAL" for p in ALL_PARAMS)},
    objective REAL, objective_bound REAL,
    {", ".join(f"{m} REAL" for m in METRIC_COLUMNS)},
    spacing REAL, seed INTEGER, version TEXT, formula_set TEXT, preset TEXT,
    sim_wall_s REAL, fit_s REAL, acq_s REAL,
    started_at TEXT, finished_at TEXT, reason TEXT, reference_s REAL,
    UNIQUE (study, stage, trial_index)
);
CREATE TABLE IF NOT EXISTS stages (
    study TEXT NOT NULL, stage INTEGER NOT NULL, config TEXT NOT NULL,
    PRIMARY KEY (study, stage)
);
"""


def utc_now() -> str:
    """ISO-8601 UTC time with a ``Z`` suffix (as the paper code's trials.csv)."""
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def _number(value: float | None) -> float | None:
    """SQLite has no NaN: store missing or non-finite numbers as NULL."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def nan_if_none(value: object) -> float:
    """A metric as a float; None (how ``EpisodeResult.to_dict`` writes NaN in JSON) is NaN."""
    return math.nan if value is None else float(value)


def best_trial(trials: pd.DataFrame) -> pd.Series | None:
    """The row of ``trials`` (rows of :meth:`TrialStore.frame`) with the lowest finite
    objective among the scored trials (status "ok" or "timeout",
    ``rover_terrain_env.metrics.SCORED_STATUSES``), or None when there is none."""
    scored = trials[trials["status"].isin(SCORED_STATUSES)]
    objective = pd.to_numeric(scored["objective"], errors="coerce")
    objective = objective[np.isfinite(objective)]
    if objective.empty:
        return None
    return scored.loc[objective.idxmin()]


def target_spacing(trials: pd.DataFrame, config: Mapping | None) -> float:
    """The spacing [m] at which one stage's J counts: ``config["spacing"]`` for a stage whose
    saved config (:meth:`TrialStore.stage_config`) names it, else the finest spacing among
    ``trials`` (NaN when there are none). A multi-fidelity stage's target is known before
    its first trial at that spacing has run."""
    if config and config.get("spacing") is not None:
        return float(config["spacing"])
    spacings = pd.to_numeric(trials["spacing"], errors="coerce")
    return float(spacings.min()) if spacings.notna().any() else float("nan")


def at_target_fidelity(trials: pd.DataFrame, config: Mapping | None) -> pd.DataFrame:
    """The rows of one stage's ``trials`` that ran at its target spacing: all of them for a
    single-fidelity stage or one whose config is unknown (None, as for a store copied without
    its stages), those at ``config["spacing"]`` for a multi-fidelity one (``config`` as
    :meth:`TrialStore.stage_config` returns it). Its J at a cheaper level is another
    function, so a stage's best design, its sensitivity and its tuned gains come from these
    rows only."""
    if not config or not config.get("fidelities"):
        return trials
    return trials[np.isclose(trials["spacing"], target_spacing(trials, config))]


class TrialStore:
    """Trial journal in one SQLite file (created if missing).

    Args:
        path: the database file.
    """

    def __init__(self, path: str | Path) -> None:
        from rover_terrain_env import __version__

        self.path = Path(path)
        self.version = __version__
        self._db = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")
        self._db.executescript(_SCHEMA)
        present = {row[1] for row in self._db.execute("PRAGMA table_info(trials)")}
        for name, kind in _ADDED_COLUMNS.items():
            if name not in present:
                self._db.execute(f"ALTER TABLE trials ADD COLUMN {name} {kind}")

    def close(self) -> None:
        """Close the connection."""
        self._db.close()

    def __enter__(self) -> TrialStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- writing ----------------------------------------------------------------------------

    def start_trial(
        self,
        *,
        study: str,
        stage: int,
        trial_index: int,
        kind: str,
        params: Mapping[str, float],
        spacing: float,
        seed: int,
        fit_s: float | None = None,
        acq_s: float | None = None,
    ) -> int:
        """Record a trial as ``pending`` before it is evaluated; returns its ``trial_id``.

        ``params`` must hold all of :data:`~optim.bo.space.ALL_PARAMS` (fixed ones included);
        ``fit_s`` / ``acq_s`` are the seconds the BO spent producing it (0 for Sobol).
        """
        missing = [p for p in ALL_PARAMS if p not in params]
        if missing:
            raise ValueError(f"params lack {', '.join(missing)}")
        if kind not in KINDS:
            raise ValueError(f"kind={kind!r}; allowed: {', '.join(KINDS)}")
        cols = ["study", "stage", "trial_index", "kind", "status", *ALL_PARAMS]
        cols += ["spacing", "seed", "version", "fit_s", "acq_s", "started_at"]
        values = [study, int(stage), int(trial_index), kind, "pending"]
        values += [float(params[p]) for p in ALL_PARAMS]
        values += [float(spacing), int(seed), self.version, _number(fit_s or 0.0)]
        values += [_number(acq_s or 0.0), utc_now()]
        marks = ", ".join("?" * len(cols))
        cursor = self._db.execute(
            f"INSERT INTO trials ({', '.join(cols)}) VALUES ({marks})", values
        )
        return int(cursor.lastrowid)

    def finish_trial(
        self,
        trial_id: int,
        *,
        status: str,
        metrics: Mapping[str, float] | None = None,
        objective: float | None = None,
        sim_wall_s: float | None = None,
        fit_s: float | None = None,
        acq_s: float | None = None,
        reason: str | None = None,
        objective_bound: float | None = None,
        provenance: Mapping[str, object] | None = None,
        reference_s: float | None = None,
    ) -> None:
        """Complete a trial in place: its final status, metrics, timings.

        ``fit_s`` / ``acq_s`` left as None keep the values given to :meth:`start_trial`;
        ``reason`` is a free-text explanation of a failure; ``objective_bound`` the lower
        bound of a pruned trial; ``provenance`` the result's ``formula_set`` and ``preset``;
        ``reference_s`` the reference workload's seconds per pass measured with the trial.
        """
        if status == "pending":
            raise ValueError("finish_trial needs a final status, not 'pending'")
        metrics = dict(metrics or {})
        sets = {"status": status, "objective": _number(objective), "reason": reason}
        sets["objective_bound"] = _number(objective_bound)
        for key in ("formula_set", "preset"):
            value = (provenance or {}).get(key)
            sets[key] = None if value is None else str(value)
        sets.update({m: _number(metrics.get(m)) for m in METRIC_COLUMNS})
        sets["sim_wall_s"] = _number(sim_wall_s)
        sets["reference_s"] = _number(reference_s)
        if fit_s is not None:
            sets["fit_s"] = _number(fit_s)
        if acq_s is not None:
            sets["acq_s"] = _number(acq_s)
        sets["finished_at"] = utc_now()
        assignment = ", ".join(f"{k} = ?" for k in sets)
        cursor = self._db.execute(
            f"UPDATE trials SET {assignment} WHERE trial_id = ?", [*sets.values(), trial_id]
        )
        if cursor.rowcount != 1:
            raise KeyError(f"no trial with trial_id={trial_id}")

    def save_stage(self, study: str, stage: int, config: Mapping[str, object]) -> None:
        """Record a stage's configuration (first write wins; see :meth:`stage_config`)."""
        self._db.execute(
            "INSERT OR IGNORE INTO stages (study, stage, config) VALUES (?, ?, ?)",
            (study, int(stage), json.dumps(config, sort_keys=True)),
        )

    # -- reading ----------------------------------------------------------------------------

    def stage_config(self, study: str, stage: int) -> dict | None:
        """The configuration saved for a stage, or None."""
        row = self._db.execute(
            "SELECT config FROM stages WHERE study = ? AND stage = ?", (study, int(stage))
        ).fetchone()
        return None if row is None else json.loads(row[0])

    def stage_configs(self) -> dict[tuple[str, int], dict]:
        """Every saved stage configuration, keyed by (study, stage)."""
        rows = self._db.execute("SELECT study, stage, config FROM stages").fetchall()
        return {(study, int(stage)): json.loads(config) for study, stage, config in rows}

    def studies(self) -> list[str]:
        """Names of the studies in the file."""
        rows = self._db.execute("SELECT DISTINCT study FROM trials ORDER BY study").fetchall()
        return [r[0] for r in rows]

    def frame(self, study: str | None = None, stage: int | None = None):
        """All trials (optionally of one study / stage) as a DataFrame, one row per trial.

        Columns are :data:`COLUMNS`; missing numbers are NaN; ordered by ``trial_id``.
        """
        import pandas as pd

        where, args = [], []
        if study is not None:
            where.append("study = ?")
            args.append(study)
        if stage is not None:
            where.append("stage = ?")
            args.append(int(stage))
        clause = f" WHERE {' AND '.join(where)}" if where else ""
        query = f"SELECT {', '.join(COLUMNS)} FROM trials{clause} ORDER BY trial_id"
        frame = pd.read_sql_query(query, self._db, params=args)
        numeric = [*ALL_PARAMS, "objective", "objective_bound", *METRIC_COLUMNS, "spacing"]
        numeric += [*TIMING_COLUMNS, "reference_s"]
        frame[numeric] = frame[numeric].astype(float)
        return frame

    # -- export -----------------------------------------------------------------------------

    def export_csv(self, path: str | Path, study: str | None = None, stage: int | None = None):
        """Write :meth:`frame` to a CSV file (every column, every trial)."""
        self.frame(study, stage).to_csv(path, index=False)

    def export_json(self, path: str | Path, study: str | None = None) -> None:
        """Write the trials and stage configurations as one JSON document."""
        frame = self.frame(study)
        trials = json.loads(frame.to_json(orient="records"))
        rows = self._db.execute("SELECT study, stage, config FROM stages").fetchall()
        stages = [
            {"study": s, "stage": g, "config": json.loads(c)}
            for s, g, c in rows
            if study is None or s == study
        ]
        Path(path).write_text(json.dumps({"stages": stages, "trials": trials}, indent=1))

    def export_paper_csv(self, path: str | Path, study: str, stage: int) -> int:
        """Write the paper code's ``trials.csv`` for one stage; returns the number of rows.

        Only scored trials are written, "ok" and "timeout" (the paper code wrote a timeout
        with its capped time and logged failures elsewhere).
        Columns: ``timestamp, trial_index, metric, total_time_to_reach, rms_error,
        average_power, beta_rms, rad_outer, w_by_r, what_percent_is_grouser, g_density,
        fan_theta_deg[, steering_kp, steering_ki, steering_kd], particle_spacing``; the pull
        study drops ``rms_error`` and ``beta_rms``; the steering columns appear when a gain is
        free in the stage. ``rad_outer`` is ``r_o`` in units of the particle spacing (as in the
        paper code, where ``rad_outer * particle_spacing`` is the radius), not rounded.
        """
        frame = self.frame(study, stage)
        frame = frame[frame["status"].isin(SCORED_STATUSES)].sort_values("trial_index")
        config = self.stage_config(study, stage) or {}
        free = set(config.get("space", {}).get("free", []))
        pull = config.get("scenario") == "pull"
        steering = bool(free & set(PID_PARAMS))
        header = ["timestamp", "trial_index", "metric", "total_time_to_reach"]
        header += [] if pull else ["rms_error"]
        header += ["average_power"] + ([] if pull else ["beta_rms"])
        header += ["rad_outer", "w_by_r", "what_percent_is_grouser", "g_density", "fan_theta_deg"]
        header += ["steering_kp", "steering_ki", "steering_kd"] if steering else []
        header += ["particle_spacing"]
        lines = [",".join(header)]
        for row in frame.itertuples(index=False):
            cells = [row.finished_at, str(row.trial_index), f"{row.objective:.4f}"]
            cells.append(f"{row.time_s:.6f}")
            cells += [] if pull else [f"{row.rms_error_m:.6f}"]
            cells.append(f"{row.mean_power_w:.2f}")
            cells += [] if pull else [f"{row.side_slip_rms_rad:.6f}"]
            cells += [f"{row.r_o / row.spacing:.6f}", f"{row.w_r:.6f}", f"{row.g_r:.6f}"]
            cells += [str(int(row.n_g)), f"{row.alpha_g:.6f}"]
            if steering:
                cells += [f"{row.kp:.6f}", f"{row.ki:.6f}", f"{row.kd:.6f}"]
            cells.append(f"{row.spacing:g}")
            lines.append(",".join(cells))
        Path(path).write_text("\n".join(lines) + "\n")
        return len(lines) - 1
