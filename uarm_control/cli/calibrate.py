"""``calibrate``: fit rig parameters, common to every law, to recorded runs or to seed 000's tables.

``calibrate --bags BAG... --fit friction_coulomb,command_delay,encoder_noise --output rig.yaml``
reruns each bag's law, disturbance and design on candidate rigs and fits the named parameters to
the recorded positions and efforts (and the encoder-noise level); ``calibrate --tables seed000
--fit ... --output rig.yaml`` fits them to the seed's Tables 6–7 and reports Table 8 as a held-out
prediction. Output: RIG.yaml, a ``plant_sim`` params file (``--params-file``), and with ``--json``
a report: per parameter ``{fitted, start, bounds}``, the loss, per target ``{target, ours, ratio}``,
evaluations and wall time.

``--fit`` entries: ``NAME`` (a per-joint parameter then shares one value over its joints) or
``NAME[j,k]`` (those joints share one value). Runs go in ``--jobs`` processes.

--through direct (default): every run is the ROS-free experiment; at the fitted rig, before
anything is written, a seeded sample of the runs (one in --check-every, at least one per law) is
run again through the plant, disturbance, controller and recorder nodes in lockstep and must agree
bit for bit, else calibrate stops (exit 1) and writes nothing. --through nodes: every run of the
fit through the nodes (about ten times slower; the same fit).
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
from ..calibration.fit import CONVERGED, FitOptions, FitResult
from ..calibration.objective import (
    L2_READINGS,
    BagObjective,
    RunCase,
    TableObjective,
    mean_log_ratio_squared,
    self_check,
)
from ..calibration.output import write_report, write_rig_file
from ..calibration.procedure import AnalysisOptions, calibrate_rig
from ..calibration.space import PHYSICAL_FIT, parse_fit
from ..calibration.targets import HELD_OUT_DISTURBANCES, bag_target, setpoint_cases, table_cases, table_targets
from ..contract import PLANT_NODE
from ..experiment import ExperimentParameters
from ..harness.config import rig_plant_parameters
from ..harness.selfcheck import DIRECT, SelfCheckError
from ..scoring import load_run
from ..scoring.bagdata import BagError
from .common import add_jobs_argument, add_list_argument, add_rig_argument, add_through_arguments, command

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="calibrate", description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n".join(__doc__.split("\n")[2:]))
    target = p.add_mutually_exclusive_group(required=True)
    add_list_argument(target, "--bags", None, metavar="BAG", help="recorded runs (rosbag2 directories) to fit")
    target.add_argument("--tables", choices=("seed000",), help="fit to the seed's Tables 6-7 (Table 8 held out)")
    p.add_argument("--fit", nargs="+", default=[PHYSICAL_FIT], metavar="A,B",
                   help="parameters that may be fitted, a list as a,b or a b, e.g. friction_coulomb[0,2],"
                        "encoder_noise (default: one per physical thing of the identical joint modules and the "
                        f"sensor: {PHYSICAL_FIT})")
    p.add_argument("--output", required=True, type=Path, help="the fitted rig, a plant_sim params file")
    p.add_argument("--json", type=Path, help="the report")
    add_rig_argument(p, "the rig the fit starts from and whose other parameters it keeps (to refit "
                        "config/plant_calibrated.yaml from the clean rig: --rig default)")
    p.add_argument("--design-file", help="the design file of the runs (bags: overrides the one they name; "
                                         "tables: default, synthesized now into OUTPUT's folder)")
    add_list_argument(p, "--bounds", (), metavar="NAME=LO:HI", help="search range overrides")
    p.add_argument("--l2-reading", default="deg2", choices=L2_READINGS,
                   help="tables: compare the printed L2 with our mean square in deg² (default) or our RMS in deg")
    add_jobs_argument(p, "worker processes the runs go in", old_name=True)
    add_through_arguments(p, "at the fitted rig")
    p.add_argument("--max-evaluations", type=int, default=FitOptions.max_evaluations)
    p.add_argument("--time-limit", type=float, default=FitOptions.time_limit_s, help="wall seconds (default 540)")
    p.add_argument("--refine-evaluations", type=int, default=FitOptions.refine_evaluations,
                   help="compass-search evaluations after differential evolution (0: none)")
    p.add_argument("--seed", type=int, default=0, help="the optimizer's seed")
    p.add_argument("--local", action="store_true",
                   help="no differential evolution: the compass search alone from --rig (to refine an earlier fit)")
    p.add_argument("--no-hold", action="store_true",
                   help="fit every --fit parameter even where the targets do not identify it (report only)")
    p.add_argument("--profile-points", type=int, default=AnalysisOptions.profile_points,
                   help="points of each fitted parameter's profile (0: none)")
    p.add_argument("--profile-rounds", type=int, default=AnalysisOptions.profile_rounds,
                   help="compass rounds re-fitting the others at each profile point")
    p.add_argument("--slice-points", type=int, default=AnalysisOptions.slice_points,
                   help="points of each parameter's slice, which decides what is held (at least 2)")
    p.add_argument("--no-setpoint-targets", action="store_true",
                   help="tables: leave out the seed's text (every run at its set-points) as a target")
    p.add_argument("--no-progress", action="store_true")
    return p


def _cases(objective: BagObjective | TableObjective, held: list[RunCase]) -> list[RunCase]:
    """Every distinct run of the calibration (fitted, set-point and held-out)."""
    if isinstance(objective, TableObjective):
        return [*objective.cases, *objective.setpoint_cases, *held]
    return [t.case for t in objective.targets]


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
        fit = parse_fit(",".join(args.fit), base, _bounds(args.bounds))
        options = FitOptions(workers=args.jobs, max_evaluations=args.max_evaluations,
                             time_limit_s=args.time_limit, seed=args.seed,
                             refine_evaluations=args.refine_evaluations, global_search=not args.local)
        check_writable(args.output)
        if args.json:
            check_writable(args.json)
        measured = {}
        if args.bags and any(p.name == "command_delay" for p in fit):
            measured = _measure_delay(args.bags, next(p for p in fit if p.name == "command_delay"), base)
            fit = [p for p in fit if p.name != "command_delay"]
        objective: BagObjective | TableObjective
        held_cases: list[RunCase] = []
        if args.bags:
            targets = [bag_target(bag, args.design_file, through=args.through) for bag in args.bags]
            objective = BagObjective(base, fit, targets)
        else:
            design = _design_file(args, log)
            fit_cases, held_cases = table_cases(design, through=args.through)
            objective = TableObjective(base, fit, fit_cases, table_targets(), args.l2_reading,
                                       [] if args.no_setpoint_targets else setpoint_cases(design, through=args.through))
    except (ValueError, OSError, BagError) as error:
        print(f"calibrate: {error}", file=sys.stderr)
        return 2
    analysis = AnalysisOptions(hold_unidentified=not args.no_hold, profile_points=args.profile_points,
                               profile_rounds=args.profile_rounds, slice_points=args.slice_points)
    if fit:
        calibration = calibrate_rig(objective, base, options, analysis, progress=not args.no_progress, log=log)
        result, identifiability = calibration.result, calibration.report
    else:  # only the delay was asked for: it is measured, nothing is left to search
        loss = objective([])
        result, identifiability = FitResult({}, dict(base), loss, loss, 1, 0, 0.0, "nothing to search"), {}
    result.parameters.update(measured)
    report = {"target": "bags" if args.bags else f"tables {args.tables}", "fit": [p.label for p in fit],
              "parameters": result.parameters, "loss": result.loss, "start_loss": result.start_loss,
              "evaluations": result.evaluations, "generations": result.generations,
              "stopped_by": result.stopped_by, "converged": result.stopped_by == CONVERGED,
              "optimizer": "scipy.optimize.differential_evolution, then a compass search",
              "seed": args.seed, "base_rig": args.rig, "identifiability": identifiability,
              "bounds": {p.label: {"lower": p.lower, "upper": p.upper, "scale": p.scale, "reason": p.reason}
                         for p in fit}}
    if isinstance(objective, BagObjective):  # args.bags given
        report["bags"] = objective.terms(result.plant)
    else:
        cells, setpoints = objective.evaluate(result.plant)
        held = objective.cells(result.plant, held_cases)
        report.update(l2_reading=args.l2_reading, cells=cells, held_out=held, setpoints=setpoints,
                      fit_mean_abs_log_ratio=_mean_abs_log(cells), held_out_mean_abs_log_ratio=_mean_abs_log(held),
                      held_out_loss=mean_log_ratio_squared(held))
    report["through"] = args.through
    if args.through == DIRECT:
        try:
            checked = self_check(_cases(objective, held_cases), result.plant, args.check_every, args.seed, log)
        except SelfCheckError as error:
            print(f"calibrate: self-check failed, nothing written: {error}", file=sys.stderr)
            return 1
        report["self_check"] = {"every": args.check_every, "runs": checked, "agreed": True}
        log(f"self-check: {len(checked)} runs through the nodes at the fitted rig agree bit for bit "
            f"({', '.join(checked)})")
    report["wall_s"] = round(time.perf_counter() - t0, 3)
    fitted = ", ".join(f"{label} = {p['fitted']:.6g}" if "fitted" in p else f"{label} = {p['held']:.6g} (held)"
                       for label, p in result.parameters.items())
    header = (f"{PLANT_NODE} fitted by calibrate ({report['target']}, loss {result.loss:.4g} from "
              f"{result.start_loss:.4g}, {result.evaluations} evaluations, {report['wall_s']:.0f} s):\n{fitted}\n"
              f"Use: plant_sim --ros-args --params-file {args.output.name}")
    write_rig_file(args.output, result.plant, header)
    if args.json:
        write_report(args.json, report)
    print(f"fitted {fitted}; loss {result.loss:.4g} (start {result.start_loss:.4g}), {result.evaluations} "
          f"evaluations in {report['wall_s']:.0f} s ({result.stopped_by}); wrote {args.output}"
          + (f", {args.json}" if args.json else ""))
    print_identifiability(identifiability)
    if not args.bags:
        missed = [f"{r['law']}/{r['disturbance']}" for r in report["setpoints"] if not r["within"]]
        if report["setpoints"]:
            print(f"set-points: {len(report['setpoints']) - len(missed)} of {len(report['setpoints'])} runs within "
                  f"{seed000.SETPOINT_TOLERANCE_DEG} deg" + (f"; missed: {', '.join(missed)}" if missed else ""))
        print(f"mean |ln(ours/seed)|: fitted cells {report['fit_mean_abs_log_ratio']:.3f}, "
              f"held-out {', '.join(seed000.DISTURBANCE_TABLES[p][0] for p in HELD_OUT_DISTURBANCES)} "
              f"{report['held_out_mean_abs_log_ratio']:.3f}")
    return 0


def print_identifiability(report: dict[str, Any]) -> None:
    """The identifiability table: per parameter its sensitivity and slice at the fitted rig, fitted or held and why."""
    if not report:
        return
    end, th = report["fitted_rig"], report["thresholds"]
    print(f"identifiability at the fitted rig (held: a slice rising < {th['flat_profile']:.0%} over the range, or "
          f"the weakest of a set with collinearity index > {th['max_collinearity']:g}; Brun et al. 2001):")
    slices = {s["label"]: s for s in report["slices"]}
    profiles = {p["label"]: p for p in report.get("profiles", [])}
    for label, d in zip(end["parameters"], end["sensitivity"]):
        status = "fitted" if label in report["fitted"] else f"held ({report['held'].get(label, '')})"
        rise = [f"{kind} rises {_rise(shape)}" for kind, shape in (("slice", slices.get(label)),
                                                                   ("profile", profiles.get(label))) if shape]
        print(f"  {label:34s} sensitivity {d:9.3g}, {', '.join(rise)}: {status}")
    gamma = end["collinearity_index_fitted"]
    print(f"  singular values {[float(f'{v:.3g}') for v in end['singular_values']]}; collinearity index of the "
          f"fitted set {'inf' if gamma is None else f'{gamma:.3g}'}")


def _rise(shape: dict[str, Any]) -> str:
    return "without bound" if shape["rise"] is None else f"{shape['rise']:.3g}×"


def _mean_abs_log(cells) -> float:
    return sum(abs(math.log(c["ratio"])) for c in cells) / len(cells)


if __name__ == "__main__":
    sys.exit(main())
