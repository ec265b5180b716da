"""Rolling resistance as the work of pressing the rut, sand against model (docs/validation.md §5.6).

Bekker's pressure-sinkage law p = k z^n is fitted to Pavlov and Johnson's wheel pressed at
rest (:mod:`validation.cases.wheel_theory`, loads 10-40 N). The compaction resistance
R_c = b k z^(n+1) / (n+1) of the rut their driven wheel leaves (its measured sinkage) is what
pressing the rut costs per unit of travel; DP/W + R_c/W is then what the rest of the rim's
stresses (above all the shear along it) must give. Against these, the simulated wheel's pull
split into its pressure and shear parts on the rim (``scripts/rim_stress.py``), and the
shape of each simulated press: the stiffness dW/dz from 10 to 24 N and from 24 to 40 N (a
hardening soil stiffens, a perfectly plastic one does not), for the case's bed at every
spacing run and for the soil variants of ``scripts/wheel_ablation.py --press``. Every drive
and rim-stress run it reads holds the slip at the wheel's radius r_o, the ablation's datum
(docs/validation.md §5.2), so that all beds compare at one datum; the presses do not depend
on it.

Writes ``compaction.json``, ``compaction.md`` (two tables) and a figure.

Usage::

    python scripts/compaction_resistance.py --out validation/results/compaction \\
        --figure docs/figures/validation/compaction.png
"""

from __future__ import annotations

import argparse
import functools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from validation.cases import wheel_tests
from validation.cases.wheel_theory import PressLaw, fit_press_law, static_load
from validation.journal import read_journal

#: the loads [N] over which the sand's law is fitted: the range of the static tests compared
FIT_LOADS_N = (10.0, 40.0)
#: the loads [N] bounding the two stretches of a press whose stiffness is compared (those at
#: which the case reads the press)
STIFFNESS_LOADS_N = wheel_tests.STATIC_COMPARED_N
#: the slips whose ruts are weighed (those with the largest deficit)
SLIPS = (0.0, 0.231)
#: press statuses whose sinkage at the lower loads counts ("short": the press reached its
#: deepest point before the highest load)
PRESSED = ("ok", "short")
CASE_JOURNALS = Path("validation/results/wheel")
ABLATION_JOURNAL = Path("validation/results/wheel_ablation/journal.jsonl")
RIM_STRESS = Path("validation/results/rim_stress")


@functools.cache
def sand_law() -> tuple[PressLaw, np.ndarray, np.ndarray, np.ndarray]:
    """The law fitted to the mean of the three static tests; with the loads [N], the mean
    sinkage [m] and the tests' standard deviation [m] at each load."""
    loads = np.asarray(wheel_tests.STATIC_LOADS_N)
    tests = np.asarray(wheel_tests.STATIC_SINKAGE_MM) / 1e3
    mean, spread = tests.mean(axis=0), tests.std(axis=0, ddof=1)
    fitted = (loads >= FIT_LOADS_N[0]) & (loads <= FIT_LOADS_N[1])
    law = fit_press_law(
        mean[fitted], loads[fitted], wheel_tests.WHEEL_RADIUS, wheel_tests.WHEEL_WIDTH
    )
    return law, loads, mean, spread


def stiffness(sinkage_at_loads: list[float]) -> dict[str, float]:
    """The sinkage [m] at which a press first carried each load of STIFFNESS_LOADS_N (the
    case's ``sinkage_at_loads_m``) -> those in mm, the secant stiffness [N/mm] of the two
    stretches between them, and their ratio (> 1: the soil stiffens as it is pressed)."""
    at = {load: 1e3 * z for load, z in zip(STIFFNESS_LOADS_N, sinkage_at_loads, strict=True)}
    low, mid, high = STIFFNESS_LOADS_N

    def secant(lower: float, upper: float) -> float:
        rise = at[upper] - at[lower]
        return (upper - lower) / rise if rise > 0 else math.nan

    first, second = secant(low, mid), secant(mid, high)
    return {
        **{f"sinkage_{load:g}N_mm": value for load, value in at.items()},
        "stiffness_low_n_per_mm": first,
        "stiffness_high_n_per_mm": second,
        "stiffening": second / first,
    }


def _at_wheel_radius(record: dict[str, Any]) -> bool:
    """Whether a drive or rim-stress run held the slip at r_o (runs that do not record the
    datum all did)."""
    radius = record.get("slip_radius_m")
    return radius is None or math.isclose(radius, wheel_tests.WHEEL_RADIUS)


def _latest(records: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """A journal's presses of the no-slip rim and its drives at the wheel's radius, the
    latest record of each key."""
    kept = {}
    for record in records:
        if record.get("body_slip", "no_slip") != "no_slip":
            continue
        if record["kind"] == "press" or _at_wheel_radius(record):
            kept[record["key"]] = record
    return kept


def _press(runs: dict[str, dict[str, Any]]) -> dict[str, Any] | None:
    """The press among ``runs`` (:func:`_latest`), if it counts (status in PRESSED)."""
    press = next((r for r in runs.values() if r["kind"] == "press"), None)
    return press if press is not None and press["status"] in PRESSED else None


def _drives(runs: dict[str, dict[str, Any]], prefix: str, spacing: float) -> dict[str, Any]:
    """DP/W and driven sinkage [m] at each slip of SLIPS from ``runs`` (:func:`_latest`)."""
    found = {}
    for slip in SLIPS:
        run = runs.get(f"{prefix}/s={slip:g}/d0={spacing:g}")
        if run and run["status"] == "ok":
            found[f"s={slip:g}"] = {"dp_over_w": run["ratio"], "sinkage_m": run["sinkage_m"]}
    return found


def sand_row() -> dict[str, Any]:
    """The experiments: their law, press stiffness, and per slip DP/W, sinkage, R_c/W and
    DP/W + R_c/W."""
    law, loads, mean, _ = sand_law()
    row: dict[str, Any] = {
        "bed": "experiment",
        "exponent": law.exponent,
        "modulus": law.modulus,
        "rms_log_error": law.rms_log_error,
        **stiffness([float(mean[list(loads).index(load)]) for load in STIFFNESS_LOADS_N]),
    }
    for point in wheel_tests.measured_points("smooth"):
        if point.slip in SLIPS:
            resistance = (
                law.compaction_resistance(point.sinkage_mean_m, wheel_tests.WHEEL_WIDTH)
                / point.load_n
            )
            row[f"s={point.slip:g}"] = {
                "dp_over_w": point.ratio_mean,
                "sinkage_m": point.sinkage_mean_m,
                "compaction_over_w": resistance,
                "rest_over_w": point.ratio_mean + resistance,
            }
    return row


def model_rows() -> list[dict[str, Any]]:
    """The case's bed at every spacing run (with the rim's pressure and shear parts where
    ``scripts/rim_stress.py`` measured them), then the ablation's pressed variants."""
    rim = {}
    for path in sorted(RIM_STRESS.glob("default-s*.json")):
        run = json.loads(path.read_text())
        if _at_wheel_radius(run):
            rim[(run["spacing"], run["slip"])] = run
    rows = []
    for path in sorted(CASE_JOURNALS.glob("wheel_drawbar_d*mm.jsonl")):
        runs = _latest(read_journal(path))
        press = _press(runs)
        if press is None:
            continue
        spacing = press["spacing"]
        row = {
            "bed": f"CRM {100 * spacing:g} cm",
            "spacing": spacing,
            **stiffness(press["sinkage_at_loads_m"]),
            **_drives(runs, "smooth", spacing),
        }
        for slip in SLIPS:
            measured = rim.get((spacing, slip))
            if measured and f"s={slip:g}" in row:
                row[f"s={slip:g}"]["rim_pressure_over_w"] = -measured["dp_pressure_over_w"]
                row[f"s={slip:g}"]["rim_shear_over_w"] = measured["dp_shear_over_w"]
        rows.append(row)
    runs = _latest(read_journal(ABLATION_JOURNAL)) if ABLATION_JOURNAL.exists() else {}
    for press in runs.values():
        if press["kind"] != "press" or press["status"] not in PRESSED:
            continue
        variant, spacing = press["variant"], press["spacing"]
        rows.append(
            {
                "bed": f"{variant}, {100 * spacing:g} cm",
                "spacing": spacing,
                **stiffness(press["sinkage_at_loads_m"]),
                **_drives(runs, variant, spacing),
            }
        )
    return rows


def rolling_excess_mm(row: dict[str, Any]) -> float:
    """How much deeper [mm] a bed lets the wheel sink driven at zero slip (about 24.6 N) than
    pressed at rest to 24 N; NaN without the drive."""
    rolling = row.get("s=0")
    return math.nan if rolling is None else 1e3 * rolling["sinkage_m"] - row["sinkage_24N_mm"]


def _cell(value: float | None, fmt: str = "+.3f") -> str:
    return "—" if value is None or not math.isfinite(value) else format(value, fmt)


def markdown(sand: dict[str, Any], models: list[dict[str, Any]]) -> str:
    """Table 1: the pull split at zero and 23 % slip; table 2: the presses' stiffness."""
    lines = [
        f"Sand's law: n = {sand['exponent']:.2f}, k = {sand['modulus']:.3g} Pa/m^n, "
        f"fit rms {sand['rms_log_error']:.3f} in log W.",
        "",
        "| bed | slip | sinkage [mm] | DP/W | R_c/W (sand's law) | DP/W + R_c/W "
        "| rim pressure part | rim shear part |",
        "|---|---|---|---|---|---|---|---|",
    ]
    law, *_ = sand_law()
    for row in [sand, *models]:
        for slip in SLIPS:
            part = row.get(f"s={slip:g}")
            if part is None or ("rim_pressure_over_w" not in part and row is not sand):
                continue
            resistance = part.get("compaction_over_w")
            if resistance is None:  # the sand's charge for the model's (deeper) rut
                load = next(
                    p.load_n for p in wheel_tests.measured_points("smooth") if p.slip == slip
                )
                resistance = (
                    law.compaction_resistance(part["sinkage_m"], wheel_tests.WHEEL_WIDTH) / load
                )
            lines.append(
                f"| {row['bed']} | {slip:g} | {1e3 * part['sinkage_m']:.1f} "
                f"| {_cell(part['dp_over_w'])} | {_cell(resistance)} "
                f"| {_cell(part.get('rest_over_w'))} "
                f"| {_cell(part.get('rim_pressure_over_w'))} "
                f"| {_cell(part.get('rim_shear_over_w'))} |"
            )
    lines += [
        "",
        "| bed | sinkage at 10 / 24 / 40 N [mm] | stiffness 10-24 N / 24-40 N [N/mm] "
        "| stiffening | DP/W s=0 (sinkage) | DP/W s=0.231 (sinkage) "
        "| driven s=0 less pressed at 24 N [mm] |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in [sand, *models]:
        sinks = " / ".join(_cell(row[f"sinkage_{load:g}N_mm"], ".1f") for load in STIFFNESS_LOADS_N)
        pulls = []
        for slip in SLIPS:
            part = row.get(f"s={slip:g}")
            pulls.append(
                "—"
                if part is None
                else f"{part['dp_over_w']:+.3f} ({1e3 * part['sinkage_m']:.1f} mm)"
            )
        excess = rolling_excess_mm(row)
        lines.append(
            f"| {row['bed']} | {sinks} "
            f"| {_cell(row['stiffness_low_n_per_mm'], '.2f')} / "
            f"{_cell(row['stiffness_high_n_per_mm'], '.2f')} "
            f"| {_cell(row['stiffening'], '.2f')} | {pulls[0]} | {pulls[1]} "
            f"| {_cell(excess, '+.1f')} |"
        )
    return "\n".join(lines) + "\n"


def figure(models: list[dict[str, Any]], path: Path) -> None:
    """Left: load against sinkage of the wheel pressed at rest, the experiments (with the
    sand's fitted law) and the case's bed at each spacing. Right: how much deeper each
    bed lets the wheel sink driven than pressed, against its DP/W at zero slip."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (press_ax, shape_ax) = plt.subplots(1, 2, figsize=(11, 4.3))
    law, loads, mean, spread = sand_law()
    press_ax.errorbar(1e3 * mean, loads, xerr=1e3 * spread, fmt="ko", ms=4, label="experiments")
    depths = np.linspace(1e-4, 0.03, 120)
    fitted = [
        static_load(law, z, wheel_tests.WHEEL_RADIUS, wheel_tests.WHEEL_WIDTH) for z in depths
    ]
    press_ax.plot(1e3 * depths, fitted, "k--", lw=1, label=f"Bekker's law, n = {law.exponent:.2f}")
    for index, path_ in enumerate(sorted(CASE_JOURNALS.glob("wheel_drawbar_d*mm.jsonl"))):
        press = _press(_latest(read_journal(path_)))
        if press is None:
            continue
        press_ax.plot(
            1e3 * np.asarray(press["sinkage_m"]),
            press["force_n"],
            "-",
            color=f"C{index}",
            lw=1,
            label=f"CRM {100 * press['spacing']:g} cm",
        )
    press_ax.set_xlim(-5, 30)
    press_ax.set_ylim(0, 45)
    press_ax.set_xlabel("sinkage of the wheel pressed at rest [mm]")
    press_ax.set_ylabel("load [N]")
    press_ax.legend(fontsize=7)
    press_ax.grid(alpha=0.3)
    for row in [sand_row(), *models]:
        excess = rolling_excess_mm(row)
        if not math.isfinite(excess):
            continue
        named = row["bed"] == "experiment" or row["bed"].startswith(("CRM", "cohesion"))
        style = "s" if row["bed"] == "experiment" else ("o" if named else ".")
        color = "k" if row["bed"] == "experiment" else "C0"
        shape_ax.plot(excess, row["s=0"]["dp_over_w"], style, color=color, ms=6)
        if named:
            label = row["bed"].split(" (")[0]
            shape_ax.annotate(label, (excess, row["s=0"]["dp_over_w"]), fontsize=7)
    shape_ax.set_xlabel("driven sinkage at zero slip less pressed sinkage at 24 N [mm]")
    shape_ax.set_ylabel("DP / W at zero slip")
    shape_ax.set_title("dots: the ablation's soil variants at 2 cm", fontsize=8)
    shape_ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    """Write the tables, their JSON and the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/compaction"), help="output folder")
    parser.add_argument("--figure", type=Path, default=None, help="figure path (PNG)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    sand, models = sand_row(), model_rows()
    (args.out / "compaction.json").write_text(json.dumps([sand, *models], indent=1))
    text = markdown(sand, models)
    (args.out / "compaction.md").write_text(text)
    print(text)
    figure(models, args.figure or args.out / "compaction.png")


if __name__ == "__main__":
    main()
