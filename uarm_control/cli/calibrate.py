"""``calibrate``: fit rig parameters, common to every law, to recorded runs or to seed 000's tables.

``calibrate --bags BAG... --fit friction_coulomb,command_delay,encoder_noise --output rig.yaml``
reruns each bag's law, disturbance and design on candidate rigs and fits the named parameters to
the recorded positions and efforts (and the encoder-noise level); ``calibrate --tables seed000
--fit ... --output rig.yaml`` fits them to the seed's Tables 6–7 and reports Table 8 as a held-out
prediction. Output: RIG.yaml, a ``plant_sim`` params file (``--params-file``), and with ``--json``
a report: per parameter ``{fitted, start, bounds}``, the loss, per target ``{target, ours, ratio}``,
evaluations and wall time.

``--fit`` entries: ``NAME`` (a per-joint parameter then shares one value over its joints) or
``NAME[j,k]`` (those joints share one value). Every run is the ROS-free experiment, bit-identical
to the nodes in lockstep, in ``--workers`` processes.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

from .. import seed000
from ..atomic import check_writable
from ..calibration.delay import estimate_command_delay
from ..calibration.fit import FitOptions, FitResult, fit_rig
from ..calibration.objective import L2_READINGS, BagObjective, TableObjective, mean_log_ratio_squared
from ..calibration.output import write_report, write_rig_file
from ..calibration.space import parse_fit
from ..calibration.targets import HELD_OUT_PROFILES, bag_target, table_cases, table_targets
from ..contract import PLANT_NODE
from ..experiment import ExperimentParameters
from ..harness.config import RIGS, rig_plant_parameters
from ..scoring import load_run
from ..scoring.bagdata import BagError
from .common import command

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="calibrate", description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n".join(__doc__.split("\n")[2:]))
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument("--bags", nargs="+", help="recorded runs (rosbag2 directories) to fit")
    target.add_argument("--tables", choices=("seed000",), help="fit to the seed's Tables 6-7 (Table 8 held out)")
    p.add_argument("--fit", required=True, help="parameters to fit, e.g. friction_coulomb[0,2],encoder_noise")
    p.add_argument("--output", required=True, type=Path, help="the fitted rig, a plant_sim params file")
    p.add_argument("--json", type=Path, help="the report")
    p.add_argument("--rig", default="default",
                   help=f"the rig the fit starts from and whose other parameters it keeps: {', '.join(RIGS)} "
                        "or a params file (default: default)")
    p.add_argument("--design-file", help="the design file of the runs (bags: overrides the one they name; "
                                         "tables: default, synthesized now into OUTPUT's folder)")
    p.add_argument("--bounds", nargs="*", default=[], metavar="NAME=LO:HI", help="search range overrides")
    p.add_argument("--l2-reading", default="deg2", choices=L2_READINGS,
                   help="tables: compare the printed L2 with our mean square in deg² (default) or our RMS in deg")
    p.add_argument("--workers", type=int, default=0, help="worker processes (default: one per CPU core)")
    p.add_argument("--max-evaluations", type=int, default=FitOptions.max_evaluations)
    p.add_argument("--time-limit", type=float, default=FitOptions.time_limit_s, help="wall seconds (default 540)")
    p.add_argument("--refine-evaluations", type=int, default=FitOptions.refine_evaluations,
                   help="compass-search evaluations after differential evolution (0: none)")
    p.add_argument("--seed", type=int, default=0, help="the optimizer's seed")
    p.add_argument("--no-progress", action="store_true")
    return p


def _bounds(entries: list[str]) -> dict[str, tuple[float, float]]:
    out = {}
    for entry in entries:
        try:
            name, span = entry.split("=")
            lo, hi = (float(x) for x in span.split(":"))
        except ValueError:
            raise ValueError(f"--bounds entry {entry!r} is not NAME=LO:HI") from None
        out[name.strip()] = (lo, hi)
    return out


def _measure_delay(bags: list[str], parameter, base: dict) -> dict:
    """``command_delay`` measured from the bags (their median), written into ``base``; its report entry."""
    per_bag: list[dict[str, Any]] = []
    for bag in bags:
        d, corr = estimate_command_delay(load_run(bag), max_delay=int(parameter.upper))
        per_bag.append({"bag": bag, "delay": d, "correlation": corr})
    delay = sorted(b["delay"] for b in per_bag)[len(per_bag) // 2]
    start = base["command_delay"]
    base["command_delay"] = delay
    return {"command_delay": {"fitted": delay, "start": start, "bounds": [parameter.lower, parameter.upper],
                              "scale": "integer", "method": "measured: correlation of the recorded commands "
                              "and efforts (calibration.delay)", "per_bag": per_bag}}


def _design_file(args: argparse.Namespace, log) -> str:
    if args.design_file:
        if not Path(args.design_file).is_file():
            raise FileNotFoundError(f"design file {args.design_file} does not exist")
        return args.design_file
    from ..harness.study import run_design
    path, seconds = run_design(args.output.parent, None, log)
    return str(path)


@command
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    def log(message):
        print(message, file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    try:
        base = ExperimentParameters(plant=rig_plant_parameters(args.rig)).complete()[0]
        fit = parse_fit(args.fit, base, _bounds(args.bounds))
        options = FitOptions(workers=args.workers, max_evaluations=args.max_evaluations,
                             time_limit_s=args.time_limit, seed=args.seed,
                             refine_evaluations=args.refine_evaluations)
        check_writable(args.output)
        if args.json:
            check_writable(args.json)
        measured = {}
        if args.bags and any(p.name == "command_delay" for p in fit):
            measured = _measure_delay(args.bags, next(p for p in fit if p.name == "command_delay"), base)
            fit = [p for p in fit if p.name != "command_delay"]
        objective: BagObjective | TableObjective
        if args.bags:
            targets = [bag_target(bag, args.design_file) for bag in args.bags]
            objective = BagObjective(base, fit, targets)
        else:
            design = _design_file(args, log)
            fit_cases, held_cases = table_cases(design)
            objective = TableObjective(base, fit, fit_cases, table_targets(), args.l2_reading)
    except (ValueError, OSError, BagError) as error:
        print(f"calibrate: {error}", file=sys.stderr)
        return 2
    result = fit_rig(objective, fit, base, options, progress=not args.no_progress) if fit else None
    if result is None:  # only the delay was asked for: it is measured, nothing is left to search
        loss = objective([])
        result = FitResult({}, dict(base), loss, loss, 1, 0, 0.0, "nothing to search")
    result.parameters.update(measured)
    report = {"target": "bags" if args.bags else f"tables {args.tables}", "fit": [p.label for p in fit],
              "parameters": result.parameters, "loss": result.loss, "start_loss": result.start_loss,
              "evaluations": result.evaluations, "generations": result.generations,
              "stopped_by": result.stopped_by, "optimizer": "scipy.optimize.differential_evolution",
              "seed": args.seed, "base_rig": args.rig}
    if isinstance(objective, BagObjective):  # args.bags given
        report["bags"] = objective.terms(result.plant)
    else:
        cells = objective.cells(result.plant)
        held = objective.cells(result.plant, held_cases)
        report.update(l2_reading=args.l2_reading, cells=cells, held_out=held,
                      fit_mean_abs_log_ratio=_mean_abs_log(cells), held_out_mean_abs_log_ratio=_mean_abs_log(held),
                      held_out_loss=mean_log_ratio_squared(held))
    report["wall_s"] = round(time.perf_counter() - t0, 3)
    fitted = ", ".join(f"{label} = {p['fitted']:.6g}" for label, p in result.parameters.items())
    header = (f"{PLANT_NODE} fitted by calibrate ({report['target']}, loss {result.loss:.4g} from "
              f"{result.start_loss:.4g}, {result.evaluations} evaluations, {report['wall_s']:.0f} s):\n{fitted}\n"
              f"Use: plant_sim --ros-args --params-file {args.output.name}")
    write_rig_file(args.output, result.plant, header)
    if args.json:
        write_report(args.json, report)
    print(f"fitted {fitted}; loss {result.loss:.4g} (start {result.start_loss:.4g}), {result.evaluations} "
          f"evaluations in {report['wall_s']:.0f} s ({result.stopped_by}); wrote {args.output}"
          + (f", {args.json}" if args.json else ""))
    if not args.bags:
        print(f"mean |ln(ours/seed)|: fitted cells {report['fit_mean_abs_log_ratio']:.3f}, "
              f"held-out {', '.join(seed000.DISTURBANCE_TABLES[p][0] for p in HELD_OUT_PROFILES)} "
              f"{report['held_out_mean_abs_log_ratio']:.3f}")
    return 0


def _mean_abs_log(cells) -> float:
    return sum(abs(math.log(c["ratio"])) for c in cells) / len(cells)


if __name__ == "__main__":
    sys.exit(main())
