"""``design``: synthesise the robust controllers of seed 000 and write the design file.

Examples
--------
``design --json out/design.json``
    all phases and methods at dt = 1 ms.
``design --json out/design.json --report docs/design.md --figures docs/figures``
    also the sensitivity studies, the PNG figures and the report (regenerates docs/design.md).
``python -m uarm_control.cli.design --json d.json --dt 0.002 --methods hinf mu``
``design --seed 001 --json out/design_001.json``
    seed 001's four Chen–Lee–Feng cases and Johansson's reference (γ, R, Q, R1, T0, K, residual).
``design --seed 004 --json out/design004.json --figures docs/figures``
    seed 004's LMI controllers K and K̂ of problems (14) and (22) (docs/seed004.md).
"""
from __future__ import annotations

import argparse
import json
import shlex
import sys
import time

from ..atomic import atomic_write_text, check_writable
from ..contract import LMI_HINF, RATE_RANGE_HZ, SEED000, SEED001, SEED004
from ..errors import UarmError
from ..synthesis.design_file import design_to_dict, write_design_file
from ..synthesis.options import DesignOptions
from ..synthesis.pipeline import METHODS, design_all
from ..synthesis.report import make_figures, render_report, sensitivity_studies
from ..synthesis.robotic_hinf import (
    design_file_content,
    seed001_designs,
)
from ..synthesis.seed004.analysis import design_problem_22, design_seed004
from ..synthesis.seed004.design_file import seed004_design_to_dict, write_seed004_design
from ..synthesis.seed004.figures import make_seed004_figures
from .common import command

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """Command-line options."""
    p = argparse.ArgumentParser(prog="design", description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n".join(__doc__.split("\n")[2:]))
    p.add_argument("--json", required=True, metavar="PATH", help="design file to write")
    p.add_argument("--seed", default=SEED000, choices=(SEED000, SEED001, SEED004),
                   help="000: the robust controllers of seed 000 (default); 001: the Chen-Lee-Feng cases; "
                        "004: the LMI controllers of the flexible joint")
    p.add_argument("--dt", type=float, default=1e-3, help="control period in s (default 1e-3)")
    p.add_argument("--phases", type=int, nargs="+", default=[1, 2], choices=[1, 2])
    p.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
    p.add_argument("--figures", metavar="DIR", help="write PNG figures to DIR")
    p.add_argument("--report", metavar="MD", help="write the markdown report (docs/design.md)")
    p.add_argument("--kv-phase1", type=float, default=20.0,
                   help="phase-1 Kv (missing in seed Table 2; default 20)")
    p.add_argument("--eps", type=float, default=None,
                   help="performance-weight epsilon, absolute (default 1e-4 = 0.01 %%)")
    p.add_argument("--phase2-e2", type=float, default=0.01,
                   help="entry of the repaired phase-2 E2 (default 0.01)")
    p.add_argument("--hinf-margin", type=float, default=1e-2,
                   help="central H-infinity controller at (1 + margin) gamma_opt (default 0.01)")
    p.add_argument("--mixed-margin", type=float, default=1e-2,
                   help="mixed design at (1 + margin) gamma_opt of its channel (default 0.01)")
    p.add_argument("--prewarp", type=float, default=None,
                   help="Tustin pre-warp frequency of the controllers in rad/s (default none)")
    p.add_argument("--no-lmi", action="store_true", help="skip the LMI cross-check")
    p.add_argument("--timeout", type=float, default=60.0,
                   help="time limit of each SLICOT call in s (default 60)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    return p


@command
def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``design`` console script."""
    args = build_parser().parse_args(argv)

    def log(msg: str) -> None:
        if not args.quiet:
            print(msg, flush=True)

    try:  # every output path before any work
        check_writable(args.json)
        if args.report:
            check_writable(args.report)
        if args.figures:
            check_writable(args.figures, directory=True)
    except OSError as exc:
        print(f"design: error: {exc}", file=sys.stderr)
        return 2
    if args.seed == SEED001:
        return _seed001(args.json, log)
    if args.seed == SEED004:
        return _seed004(args, log)
    try:
        opts = DesignOptions(dt=args.dt, kv_phase1=args.kv_phase1, eps=args.eps,
                             phase2_e2=args.phase2_e2, prewarp=args.prewarp,
                             hinf_margin=args.hinf_margin, mixed_margin=args.mixed_margin,
                             lmi_crosscheck=not args.no_lmi, timeout=args.timeout)
    except ValueError as exc:
        print(f"design: error: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    try:
        designs = design_all(opts, phases=tuple(args.phases), methods=tuple(args.methods),
                             log=log)
        studies = None
        if args.report:
            studies = sensitivity_studies(opts)
            log(f"sensitivity studies {studies['seconds']:.2f} s")
        total = time.perf_counter() - t0
        data = design_to_dict(designs, opts, total_seconds=total)
        if studies is not None:
            data["studies"] = studies
        write_design_file(args.json, data)
        log(f"wrote {args.json} ({sum(len(p.methods) for p in designs.values())} controllers, "
            f"synthesis total {total:.2f} s)")
        figures = None
        if args.figures:
            figures = make_figures(designs, args.figures, opts.dt)
            log(f"wrote {len(figures)} figures to {args.figures}")
        if args.report:
            cmd = "design " + " ".join(shlex.quote(a) for a in (argv if argv is not None
                                                               else sys.argv[1:]))
            render_report(data, figures, args.report, cmd)
            log(f"wrote {args.report}")
    except (UarmError, OSError, ValueError) as exc:
        print(f"design: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    return 0


def _seed001(path: str, log) -> int:
    t0 = time.perf_counter()
    try:
        designs = seed001_designs()
        content = design_file_content(designs)
        atomic_write_text(path, json.dumps(content, indent=2) + "\n")
    except (UarmError, OSError) as exc:
        print(f"design: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    for case, design in designs.items():
        log(f"{case:<10s} gamma {design.gamma:g}, R {design.R[0, 0]:g} I: T11 = T12 = {design.T0[0, 0]:.6f} I, "
            f"residual of eq. 43 {design.residual:.1e}")
    log(f"wrote {path} ({len(designs)} cases in {time.perf_counter() - t0:.3f} s)")
    return 0


def _seed004(args, log) -> int:
    """``design --seed 004``: K and K̂ of problems (14) and (22), the design file and the figures."""
    shortest, longest = 1.0 / RATE_RANGE_HZ[1], 1.0 / RATE_RANGE_HZ[0]
    if not shortest <= args.dt <= longest:  # the nodes' rates (1-10 000 Hz)
        print(f"design: error: --dt must be a period within {shortest:g}..{longest:g} s, got {args.dt}",
              file=sys.stderr)
        return 2
    try:
        designs = design_seed004(log=log)
        problem_22 = design_problem_22(designs[LMI_HINF].gp, log=log)
        data = seed004_design_to_dict(designs, args.dt, None, problem_22)
        write_seed004_design(args.json, data)
        log(f"wrote {args.json}")
        if args.figures:
            paths = make_seed004_figures(designs, args.figures, problem_22[1])
            log(f"wrote {len(paths)} figures to {args.figures}")
    except (UarmError, OSError) as exc:
        print(f"design: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
