"""``sweep``: the Monte-Carlo robustness campaign — every law on N perturbed rigs, on Dask distributed.

For each sample i (a true rig drawn around the calibrated one from seed S and i alone:
``docs/assumptions.md``, P1-P12), each law and each disturbance, one run (the controllers keep the
nominal model and design), scored (E_tau, L2) and judged (failed: a joint more than 0.5 deg
(joints 1, 3) or 1.0 deg (joint 2) off its target, a torque limit hit, or a fault). One run is one Dask task.

--through direct (default): each run is the ROS-free experiment, scored from its arrays with the
functions `score` uses on bags; a seeded sample (one in --check-every, at least one per law) is
run again through the plant, disturbance, controller and recorder nodes in lockstep on a ROS domain
of its own, and the two must agree bit for bit, else the sweep stops (exit 1). --through nodes:
every run through the nodes exactly as the study runs them. Each record says which (`through`,
`checked`).

Writes ``DIR/results.json`` (one record per run, saved as each arrives), ``DIR/design.json``,
``DIR/report.md`` and ``DIR/figures/*.png`` (statistics, the seed's orderings with their
confidence, a sensitivity ranking); ``--bags`` keeps each run's bag in ``DIR/bags/``. The same
command again runs only what is missing (a killed sweep continues where it stopped).

Runs on a ``LocalCluster`` with one single-threaded worker process per core unless
``--scheduler tcp://host:8786`` names a cluster started with ``dask scheduler`` and
``dask worker tcp://host:8786 --nthreads 1``; ``--jobs K``: K local workers.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..atomic import check_writable
from ..campaign.records import SweepMismatch
from ..campaign.sweep import SweepOptions, run_sweep
from ..contract import APA_LAWS, SEED000_DISTURBANCE_PROFILES
from ..harness.selfcheck import SelfCheckError
from .common import add_jobs_argument, add_list_argument, add_rig_argument, add_through_arguments, command

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sweep", description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n".join(__doc__.split("\n")[2:]))
    p.add_argument("--samples", type=int, default=100, help="perturbed rigs (default: 100)")
    add_list_argument(p, "--laws", APA_LAWS, allowed=APA_LAWS)
    add_list_argument(p, "--disturbances", SEED000_DISTURBANCE_PROFILES, allowed=SEED000_DISTURBANCE_PROFILES)
    p.add_argument("--seed", type=int, default=0, help="seed of the perturbations (default: 0)")
    p.add_argument("--output", type=Path, default=Path("sweep"), help="output folder (default: sweep)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (default: a LocalCluster)")
    add_jobs_argument(p, "LocalCluster: worker processes, one run at a time each (a scheduler: ignored)",
                      old_name=True)
    add_through_arguments(p)
    p.add_argument("--bags", action="store_true",
                   help="keep every run's bag in DIR/bags/ (each run then also goes through the nodes, recorded)")
    add_rig_argument(p, "the nominal rig the samples are drawn around")
    p.add_argument("--config", type=Path, help="folder with plant.yaml, controller.yaml, disturbance.yaml")
    p.add_argument("--design-file", help="the nominal design to run (default: DIR/design.json, else designed now)")
    p.add_argument("--dashboard-address", default=None,
                   help="LocalCluster's dashboard (default: 127.0.0.1:8787; every interface with UARM_NETWORK=open)")
    p.add_argument("--no-report", action="store_true", help="skip report.md and the figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


@command
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.seed < 0 or args.samples < 0:
        print("sweep: --seed and --samples must be >= 0", file=sys.stderr)
        return 2
    options = SweepOptions(output=args.output, samples=args.samples, laws=args.laws, disturbances=args.disturbances,
                           seed=args.seed, scheduler=args.scheduler, workers=args.jobs or None, bags=args.bags,
                           through=args.through, check_every=args.check_every,
                           rig=args.rig, config=args.config, design_file=args.design_file,
                           progress=not args.no_progress, report=not args.no_report,
                           dashboard_address=args.dashboard_address,
                           command=" ".join(["sweep", *(sys.argv[1:] if argv is None else argv)]))
    try:
        check_writable(args.output, directory=True)
        outcome = run_sweep(options, log=lambda message: print(message, flush=True))
    except SelfCheckError as error:
        print(f"sweep: {error}", file=sys.stderr)
        return 1
    except (SweepMismatch, FileExistsError, FileNotFoundError, ValueError, OSError) as error:
        print(f"sweep: {error}", file=sys.stderr)
        return 2
    print(f"sweep: {outcome.ran} runs now, {outcome.kept} kept, {len(outcome.errors)} errors, "
          f"{outcome.wall_s:.1f} s -> {options.output / 'results.json'}"
          + (f", {outcome.report}" if outcome.report else ""))
    return 1 if outcome.errors else 0


if __name__ == "__main__":
    sys.exit(main())
