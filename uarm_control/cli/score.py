"""``score``: E_τ and L2 (seed 000, eq. 28) of recorded bags, as tables, JSON, CSV and figures.

Usage: ``score BAG... [--paper] [--json PATH] [--csv PATH] [--plot DIR]``. Every bag is read
and checked before anything is written; files appear whole (temporary name, then rename).
Exit status 0, or 2 with a message naming the bag and the problem (e.g. a missing topic).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..atomic import check_writable
from ..contract import JOINT_STATES
from ..scoring import (
    BagError,
    RunData,
    RunScore,
    format_tables,
    load_run,
    score_run,
    write_csv,
    write_json,
)
from ..scoring.bagdata import experiment_window
from .common import add_list_argument, command


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``score``."""
    parser = argparse.ArgumentParser(
        prog="score", description="Score recorded runs: E_τ (N·m·s) and L2 (°) of seed 000, eq. 28.")
    add_list_argument(parser, "bags", None, metavar="BAG", help="rosbag2 bag directories (sqlite3 or mcap)")
    parser.add_argument("--paper", action="store_true", help="show seed 000's Tables 6-8 values beside ours")
    parser.add_argument("--json", metavar="PATH", help="write one record per bag: bag, controller, "
                                                        "disturbance, E_tau, L2_deg, L2_sq_deg, T_f, complete")
    parser.add_argument("--csv", metavar="PATH", help="write the same records as CSV")
    parser.add_argument("--plot", metavar="DIR", help="write per-run figures, one per controller "
                        "(law_<law>.png: its runs overlaid, like seed 000's Figs. 4-7) and comparison.png to DIR")
    parser.add_argument("--readings", action="store_true",
                        help="also print every reading of eq. 28 the seed leaves open: E_τ as Σ|τ_j| and ‖τ‖₂, "
                             "without the disturbance (the commands), to the end of T2 (4 s), of the 10-ms "
                             "mean torque; L2 in ° and °² over both windows (docs/assumptions.md, S11)")
    return parser


@command
def main(argv: list[str] | None = None) -> int:
    """Console script ``score``."""
    args = build_parser().parse_args(argv)
    try:  # every output path before any work
        for path in (args.json, args.csv):
            if path:
                check_writable(path)
        if args.plot:
            check_writable(args.plot, directory=True)
    except OSError as error:
        print(f"score: {error}", file=sys.stderr)
        return 2
    try:
        # a bag with the controller's phase messages is scored over the experiment (first
        # reference .. phase 3), as the study does: a realtime recording also holds idle time
        runs = [_experiment(load_run(bag, need_phase=bool(args.plot))) for bag in args.bags]
    except BagError as error:
        print(f"score: {error}", file=sys.stderr)
        return 2
    scores = [score_run(run) for run in runs]
    for run, score in zip(runs, scores):
        for warning in run_warnings(run, score):
            print(f"score: warning: {warning}", file=sys.stderr)
    print(format_tables(scores, paper=args.paper), end="")
    if args.readings:
        from ..scoring.readings import format_readings, readings_of

        print("\nReadings of eq. (28)\n\n" + format_readings([readings_of(run) for run in runs]), end="")
    if args.json:
        write_json(args.json, scores)
    if args.csv:
        write_csv(args.csv, scores, paper=args.paper)
    if args.plot:
        from ..scoring.paper_figures import plot_laws  # matplotlib only when needed
        from ..scoring.plots import figure_names, plot_comparison, plot_run

        directory = Path(args.plot)
        for run, score, name in zip(runs, scores, figure_names(runs)):
            plot_run(run, directory / name, score)
        plot_laws(runs, directory)  # one per controller, its runs overlaid: law_<law>.png
        plot_comparison(scores, directory / "comparison.png", paper=args.paper)
    return 0


def _experiment(run: RunData) -> RunData:
    """A recording cropped to its experiment window (first reference .. phase 3), as the study
    scores it, in every mode: a realtime one also holds idle time, a lockstep one whose controller
    holds after T_f goes on past it. A bag without phases is scored whole."""
    return experiment_window(run) if run.phases or run.reference_phases else run


def run_warnings(run: RunData, score: RunScore) -> list[str]:
    """What a reader of the numbers should know about one bag (incomplete, gaps, labels)."""
    warnings = []
    if not run.recording_complete:
        warnings.append(f"{run.bag}: the recorder did not close this bag (killed?): its last split is missing")
    if not run.run_finished:
        warnings.append(f"{run.bag}: the run never reached phase 3 (faulted or cut short): its scores cover "
                        f"only what was recorded (complete: false)")
    if score.missing_periods:
        warnings.append(f"{run.bag}: {score.missing_periods} periods missing from {JOINT_STATES}; "
                        f"each recorded torque is held over the gap before it")
    if run.unmatched_references:
        warnings.append(f"{run.bag}: {run.unmatched_references} references have no joint state of the same "
                        f"stamp and were ignored")
    for key in ("controller", "disturbance"):
        if getattr(run, key) is None:
            warnings.append(f"{run.bag}: no '{key}' label in the bag's custom_data")
    return warnings


if __name__ == "__main__":
    sys.exit(main())
