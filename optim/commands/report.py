"""``rover-crm report FILE [FILE ...]``: figures and tables of trial stores.

Writes into ``--out`` (default: ``<FILE stem>_report`` next to the store) the convergence
plot, the per-trial cost figure (simulation only / Sobol trials / BO trials), the best designs,
the time split between simulation and BO overhead, and CSV / JSON exports (see
:func:`optim.runs.report.write_report`); prints the best designs and the time split. With
several stores (default ``--out``: ``campaigns_report`` next to the first) each gets its
report in ``--out/<stem>``, and ``--out`` gets the comparison of
the campaigns (every study stage of every store): best J at the target spacing against
reference-machine hours and trials (``campaigns.png``) and ``campaigns.csv``
(docs/optimization.md §7).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rover_terrain_env.validation import ParameterError, check_int_range, check_writable

HELP = "Plot convergence and time split, and list the best designs of a trial store."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``rover-crm report``."""
    parser.add_argument(
        "store", nargs="+", help="SQLite trial stores written by rover-crm optimize"
    )
    parser.add_argument(
        "--out",
        default=None,
        help="output folder (default: <store>_report for one store, campaigns_report for several)",
    )
    parser.add_argument(
        "--top", default="5", help="best designs listed per stage and spacing (default 5)"
    )


def run(args: argparse.Namespace) -> int:
    """Write the report of each store (and the comparison of several); return 0."""
    stores = [Path(name) for name in args.store]
    for store in stores:
        if not store.is_file():
            raise ParameterError(f"store={str(store)!r} is not an existing file")
    if len({store.stem for store in stores}) < len(stores):
        raise ParameterError(
            "the stores' file names (without suffix) must differ: they name the campaigns"
        )
    try:
        top = check_int_range("--top", float(args.top), 1, 1000)
    except ValueError as error:
        if isinstance(error, ParameterError):
            raise
        raise ParameterError(f"--top={args.top!r} is not an integer in [1, 1000]") from None
    first = stores[0]
    default = first.with_name(first.stem + "_report" if len(stores) == 1 else "campaigns_report")
    out = check_writable("--out", args.out or default, folder=True)
    if len(stores) == 1:
        return _report(first, out, top)
    for store in stores:
        _report(store, out / store.stem, top)
    _compare(stores, out)
    return 0


def _report(store: Path, out: Path, top: int) -> int:
    """One store's report into ``out``, its best designs and time split printed; return 0."""
    import pandas as pd

    from optim.runs.report import best_designs, time_split, write_report
    from optim.runs.store import TrialStore

    written = write_report(store, out, top)
    if not written:
        print(f"{store}: no trials")
        return 0
    with TrialStore(store) as trials:
        frame = trials.frame()
    with pd.option_context("display.width", 160, "display.max_columns", 30):
        print(f"{store}: best designs:")
        print(best_designs(frame, top).to_string(index=False, float_format="%.4g"))
        print("\ntime split (seconds):")
        print(time_split(frame).to_string(index=False, float_format="%.4g"))
    print(f"\nwrote {len(written)} files to {out}")
    return 0


def _compare(stores: list[Path], out: Path) -> None:
    """The campaigns' comparison figure and table into ``out``, the table printed."""
    import pandas as pd

    from optim.runs.report import campaign_curve, campaign_table, plot_campaigns
    from optim.runs.store import TrialStore

    curves = {}
    for store in stores:
        with TrialStore(store) as trials:
            frame = trials.frame()
            configs = trials.stage_configs()
        stages = list(frame.groupby(["study", "stage"], sort=True))
        for (study, stage), group in stages:
            label = store.stem if len(stages) == 1 else f"{store.stem}:{study}/{stage}"
            curves[label] = campaign_curve(group, configs.get((study, int(stage))))
    if not curves:
        print("no trials in any store")
        return
    table = campaign_table(curves)
    table.to_csv(out / "campaigns.csv", index=False)
    plot_campaigns(curves, out / "campaigns.png")
    with pd.option_context("display.width", 200, "display.max_columns", 40):
        print("campaigns (hours_ref: hours on the reference machine):")
        print(table.to_string(index=False, float_format="%.4g"))
    print(f"wrote campaigns.csv and campaigns.png to {out}")
