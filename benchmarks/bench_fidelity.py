"""Resolution study: how J, its terms and the ranking of wheel designs move with particle spacing.

Runs a fixed set of wheel designs (the corners of the study box with the smallest and the
largest wheel, the centre, two more corners, and eight scrambled-Sobol points of the box) in
the pull and sine scenarios at every spacing of ``--spacings``, and the first five designs in
the pull test at each of ``--fine-spacings``. Work goes coarse to fine, so a run cut short still
holds complete coarse levels. Every finished episode is one JSON line in ``OUT/journal.jsonl``
(the full :class:`EpisodeResult` plus the design's name, the wall time and its reference
ratio); a rerun skips what the journal holds, so a killed sweep resumes where it stopped.

``--report`` reads the journal and prints one JSON record per (scenario, spacing): the failure
rate and failures by status, the median and maximum relative error of J and of each of its
terms against the finest spacing at which the same design was scored, and Kendall's tau of
the designs' J against the finest level that ran every design (``kendall_tau``) and against
each finer level (``kendall_tau_by_finer_spacing``, over the designs scored at both). It
writes ``OUT/summary.md`` (that summary as a table), ``OUT/fidelity.csv`` (one row per
episode) and ``OUT/fidelity.png`` (J per design against spacing; tau and failure rate).
docs/results.md §1 reads the figures.

Usage::

    python benchmarks/bench_fidelity.py                # run (resumes)
    python benchmarks/bench_fidelity.py --report       # tables and figure
    python benchmarks/bench_fidelity.py --scenarios pull --designs centre   # one design's share
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from reporting import Reference, Unit, emit

from rover_terrain_env.vehicle import STUDY_LANDMARKS

#: named corners and centre of the wheel box (``vehicle.STUDY_BOUNDS``), in run order
ANCHOR_DESIGNS: dict[str, dict[str, float]] = {
    **STUDY_LANDMARKS,
    "small_wide_grousered": {"r_o": 0.05, "w_r": 1.4, "g_r": 0.3, "n_g": 16, "alpha_g": 45.0},
    "large_narrow_smooth": {"r_o": 0.14, "w_r": 0.7, "g_r": 0.0, "n_g": 2, "alpha_g": 135.0},
}
SOBOL_POINTS = 8
SOBOL_SEED = 0
SCENARIOS = ("pull", "sine")
#: the fine levels run the first ``FINE_DESIGNS`` designs in the pull test only
FINE_DESIGNS = 5
FINE_SCENARIOS = ("pull",)
TIMINGS: dict[str, Unit] = {"wall_s": "s"}


def designs() -> dict[str, dict[str, float]]:
    """The study's designs: the anchors, then ``sobol_0`` ... (wheel box, seed 0)."""
    from optim.bo.space import sobol_wheels

    return {**ANCHOR_DESIGNS, **sobol_wheels(SOBOL_POINTS, SOBOL_SEED)}


def plan(
    spacings: Sequence[float],
    fine_spacings: Sequence[float],
    scenarios: Sequence[str] = SCENARIOS,
    selected: Sequence[str] | None = None,
) -> Iterator[tuple]:
    """(design name, scenario, spacing) in run order: coarse to fine, then the fine levels.

    ``scenarios`` keeps only those scenarios, so that one scenario's level can be completed
    before the other's; ``selected`` keeps only those designs (None: all), so that two
    processes can share one level's episodes without running the same one twice.
    """
    names = list(designs())
    fine_names = names[:FINE_DESIGNS]
    if selected is not None:
        names = [name for name in names if name in selected]
        fine_names = [name for name in fine_names if name in selected]
    for spacing in sorted(spacings, reverse=True):
        for name in names:
            for scenario in SCENARIOS:
                if scenario in scenarios:
                    yield name, scenario, spacing
    for spacing in sorted(fine_spacings, reverse=True):
        for name in fine_names:
            for scenario in FINE_SCENARIOS:
                if scenario in scenarios:
                    yield name, scenario, spacing


def read_journal(path: Path) -> list[dict[str, Any]]:
    """The journal's rows; a torn last line (a kill mid-write) is dropped."""
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def run(args: argparse.Namespace) -> None:
    """Run every planned episode that the journal lacks, appending each as it finishes."""
    from tqdm import tqdm

    from rover_terrain_env import evaluate

    journal = args.out / "journal.jsonl"
    done = {(r["design_name"], r["scenario"], r["spacing"]) for r in read_journal(journal)}
    todo = [
        key
        for key in plan(args.spacings, args.fine_spacings, args.scenarios, args.designs)
        if key not in done
    ]
    table = designs()
    reference = Reference(args.arch)

    def episode(name: str, scenario: str, spacing: float) -> dict[str, Any]:
        result = evaluate(table[name], scenario=scenario, spacing=spacing, arch=args.arch)
        return {"benchmark": "fidelity", "design_name": name, "ok": result.ok, **result.to_dict()}

    for name, scenario, spacing in tqdm(todo, desc="fidelity episodes", unit="episode"):
        emit(reference.measure(TIMINGS, episode, name, scenario, spacing), str(journal))


def _relative(value: float | None, finest: float | None) -> float | None:
    if value is None or finest is None or finest == 0:
        return None
    return abs(value - finest) / abs(finest)


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One record per (scenario, spacing): failures, errors against the finest, Kendall tau."""
    records = []
    for scenario in SCENARIOS:
        runs = [r for r in rows if r["scenario"] == scenario]
        spacings = sorted({r["spacing"] for r in runs}, reverse=True)
        if not spacings:
            continue
        by_key = {(r["design_name"], r["spacing"]): r for r in runs}
        scored_j = {
            spacing: {
                r["design_name"]: r["objective"]
                for r in runs
                if r["spacing"] == spacing and r["ok"]
            }
            for spacing in spacings
        }
        # the ranking reference: the finest level that ran every design
        runs_at = {s: sum(r["spacing"] == s for r in runs) for s in spacings}
        full = min(s for s in spacings if runs_at[s] == max(runs_at.values()))
        for spacing in spacings:
            level = [r for r in runs if r["spacing"] == spacing]
            scored = [r for r in level if r["ok"]]
            errors: dict[str, list[float]] = {}
            for r in scored:
                best = min(
                    (s for (n, s) in by_key if n == r["design_name"] and by_key[(n, s)]["ok"]),
                )
                reference_row = by_key[(r["design_name"], best)]
                if best == spacing:
                    continue
                pairs = {"J": (r["objective"], reference_row["objective"])}
                for term, value in r["objective_terms"].items():
                    pairs[term] = (value, reference_row["objective_terms"].get(term))
                for term, (value, fine) in pairs.items():
                    error = _relative(value, fine)
                    if error is not None:
                        errors.setdefault(term, []).append(error)
            coarse_j = {r["design_name"]: r["objective"] for r in scored}
            taus = {
                finer: _kendall(coarse_j, scored_j[finer]) for finer in spacings if finer < spacing
            }
            records.append(
                {
                    "benchmark": "fidelity-summary",
                    "scenario": scenario,
                    "spacing": spacing,
                    "reference_spacing": full,
                    "episodes": len(level),
                    "failures": {
                        status: sum(r["status"] == status for r in level)
                        for status in sorted({r["status"] for r in level if not r["ok"]})
                    },
                    "failure_rate": 1.0 - len(scored) / len(level),
                    "kendall_tau": taus.get(full, (None, 0))[0],
                    "kendall_tau_by_finer_spacing": {
                        str(f): {"tau": t, "designs": n} for f, (t, n) in taus.items()
                    },
                    "relative_error_median": {
                        t: float(sorted(e)[len(e) // 2]) for t, e in errors.items()
                    },
                    "relative_error_max": {t: float(max(e)) for t, e in errors.items()},
                    "median_wall_s": _median([r["wall_s"] for r in level]),
                    "median_wall_s_ref": _median([r["wall_s_ref"] for r in level]),
                }
            )
    return records


def _kendall(coarse: dict[str, float], fine: dict[str, float]) -> tuple[float | None, int]:
    """Kendall's tau of the designs scored at both levels, and how many there are (None
    below three designs or when one level ties them all)."""
    from scipy.stats import kendalltau

    common = [name for name in coarse if name in fine]
    if len(common) < 3:
        return None, len(common)
    statistic = kendalltau([coarse[n] for n in common], [fine[n] for n in common]).statistic
    return (None if math.isnan(statistic) else float(statistic)), len(common)


def _median(values: list[float]) -> float | None:
    values = sorted(v for v in values if v is not None)
    return values[len(values) // 2] if values else None


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """One row per episode: design, scenario, spacing, status, J, its terms and the cost."""
    terms = sorted({t for r in rows for t in r["objective_terms"]})
    wheel_keys = list(ANCHOR_DESIGNS["centre"])
    fields = ["design_name", *wheel_keys, "scenario", "spacing", "status", "objective"]
    fields += [f"term_{t}" for t in terms]
    fields += ["time_s", "rms_error_m", "mean_power_w", "wall_s", "wall_s_ref", "particles"]
    fields += ["formula_set", "preset", "seed", "version", "commit"]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fields, extrasaction="ignore")
        writer.writeheader()
        for r in rows:
            flat = {**r, **r["wheel"], **{f"term_{t}": v for t, v in r["objective_terms"].items()}}
            writer.writerow(flat)


def plot(rows: list[dict[str, Any]], summary: list[dict[str, Any]], path: Path) -> None:
    """J per design against spacing (one panel per scenario), and tau and failure rate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(SCENARIOS) + 1, figsize=(5.0 * (len(SCENARIOS) + 1), 4.2))
    palette = plt.get_cmap("tab20").colors  # 13 designs: one colour each
    for ax, scenario in zip(axes, SCENARIOS, strict=False):
        for index, name in enumerate(designs()):
            points = sorted(
                (100 * r["spacing"], r["objective"])
                for r in rows
                if r["scenario"] == scenario and r["design_name"] == name and r["ok"]
            )
            if points:
                color = palette[index % len(palette)]
                ax.plot(*zip(*points, strict=True), "o-", ms=3, lw=1, color=color, label=name)
        ax.set_xlabel("particle spacing d0 [cm]")
        ax.set_ylabel("J")
        ax.set_title(f"{scenario}: J per design (scored runs)")
        ax.invert_xaxis()
    axes[0].legend(fontsize=6, ncol=2)
    ax = axes[-1]
    for scenario, marker in zip(SCENARIOS, ("o", "s"), strict=True):
        levels = [s for s in summary if s["scenario"] == scenario]
        taus = []
        for level in levels:
            finer = level["kendall_tau_by_finer_spacing"]
            if finer:  # against the next finer level
                nearest = finer[max(finer, key=float)]
                if nearest["tau"] is not None:
                    taus.append((100 * level["spacing"], nearest["tau"]))
        if taus:
            label = f"{scenario}: tau vs the next finer level"
            ax.plot(*zip(*taus, strict=True), marker + "-", label=label)
        fails = [(100 * s["spacing"], s["failure_rate"]) for s in levels]
        ax.plot(*zip(*fails, strict=True), marker + "--", label=f"{scenario}: failure rate")
    ax.set_xlabel("particle spacing d0 [cm]")
    ax.set_ylim(-1.05, 1.05)
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set_title("ranking against the next finer level; failures")
    ax.invert_xaxis()
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def summary_markdown(summary: list[dict[str, Any]]) -> str:
    """The summary as one Markdown table: a row per (scenario, spacing)."""
    head = "| scenario | d0 [cm] | episodes | failures | Kendall tau (designs) vs finer levels | "
    head += "J error vs finest, median / max | median wall [s] (reference passes) |"
    lines = [head, "|---|---|---|---|---|---|---|"]
    for r in summary:
        failures = ", ".join(f"{n} {status}" for status, n in r["failures"].items()) or "none"
        taus = [
            f"{100 * float(finer):g} cm: "
            + ("—" if t["tau"] is None else f"{t['tau']:+.2f}")
            + f" ({t['designs']})"
            for finer, t in r["kendall_tau_by_finer_spacing"].items()
        ]
        tau = "; ".join(taus) or "—"
        median, worst = r["relative_error_median"].get("J"), r["relative_error_max"].get("J")
        error = "—" if median is None else f"{100 * median:.1f} % / {100 * worst:.1f} %"
        wall = f"{r['median_wall_s']:.0f} ({r['median_wall_s_ref']:.0f})"
        lines.append(
            f"| {r['scenario']} | {100 * r['spacing']:g} | {r['episodes']} | {failures} | "
            f"{tau} | {error} | {wall} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> None:
    """Run the sweep (resuming) or, with ``--report``, summarize the journal."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=Path("benchmarks/results/fidelity"), help="output folder"
    )
    parser.add_argument(
        "--spacings", type=float, nargs="+", default=[0.04, 0.03, 0.02, 0.015], help="[m]"
    )
    parser.add_argument(
        "--fine-spacings",
        type=float,
        nargs="*",
        default=[0.01],
        help="spacings [m] run for the first five designs, pull only",
    )
    parser.add_argument(
        "--scenarios",
        nargs="+",
        default=list(SCENARIOS),
        choices=SCENARIOS,
        help="run only these scenarios (the report always covers the whole journal)",
    )
    parser.add_argument(
        "--designs",
        nargs="+",
        metavar="NAME",
        help="run only these designs (names as in the journal; default: all)",
    )
    parser.add_argument("--arch", default="cpu", choices=["cpu", "cuda", "auto"])
    parser.add_argument("--report", action="store_true", help="summarize the journal, run none")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.designs or ()) - set(designs()))
    if unknown:
        parser.error(f"--designs: unknown {unknown}; choose from {list(designs())}")
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.report:
        run(args)
        return
    rows = read_journal(args.out / "journal.jsonl")
    if not rows:
        sys.exit(f"bench_fidelity: no journal rows in {args.out}")
    summary = summarize(rows)
    for record in summary:
        print(json.dumps(record))
    (args.out / "summary.md").write_text(summary_markdown(summary))
    write_csv(rows, args.out / "fidelity.csv")
    plot(rows, summary, args.out / "fidelity.png")


if __name__ == "__main__":
    main()
