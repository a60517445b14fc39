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
import shlex
import sys

from ..atomic import check_writable
from ..contract import RATE_RANGE_HZ, SEED000, SEED004
from ..errors import UarmError
from ..synthesis.options import DesignOptions
from ..synthesis.pipeline import METHODS, DesignProgress
from ..synthesis.seeds import SEED_DESIGNS, DesignRequest
from .common import add_list_argument, command

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """Command-line options."""
    p = argparse.ArgumentParser(prog="design", description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n".join(__doc__.split("\n")[2:]))
    p.add_argument("--json", required=True, metavar="PATH", help="design file to write")
    p.add_argument("--seed", default=SEED000, choices=tuple(SEED_DESIGNS),
                   help="000: the robust controllers of seed 000 (default); 001: the Chen-Lee-Feng cases; "
                        "004: the LMI controllers of the flexible joint")
    p.add_argument("--dt", type=float, default=1e-3, help="control period in s (default 1e-3)")
    add_list_argument(p, "--phases", (1, 2), allowed=(1, 2), convert=int)
    add_list_argument(p, "--methods", tuple(METHODS), allowed=tuple(METHODS))
    p.add_argument("--figures", metavar="DIR", help="write PNG figures to DIR")
    p.add_argument("--report", metavar="MD", help="write the markdown report (docs/design.md)")
    p.add_argument("--kv-phase1", type=float, default=20.0,
                   help="phase-1 Kv (missing in seed Table 2; default 20)")
    p.add_argument("--eps", type=float, default=None,
                   help="performance-weight epsilon, absolute (default 1e-4 = 0.01 %%)")
    p.add_argument("--phase2-e2", type=float, default=DesignOptions.phase2_e2,
                   help="entry e of the repaired phase-2 E2 = [[0,0],[0,0],[e,0],[0,e]] (default: the "
                        f"printed {DesignOptions.phase2_e2:g}; 0.01 is the reading used before issue 20)")
    p.add_argument("--hinf-margin", type=float, default=1e-2,
                   help="central H-infinity controller at (1 + margin) gamma_opt (default 0.01)")
    p.add_argument("--mixed-margin", type=float, default=1e-2,
                   help="mixed design at (1 + margin) gamma_opt of its channel (default 0.01)")
    p.add_argument("--prewarp", type=float, default=None,
                   help="Tustin pre-warp frequency of the controllers in rad/s (default none)")
    p.add_argument("--no-lmi", action="store_true", help="skip the LMI cross-check")
    p.add_argument("--timeout", type=float, default=60.0,
                   help="time limit of each SLICOT call in s (default 60)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress lines (stdout: each controller's norms; stderr: each phase and method, and "
                        "each D-K iteration, as it ends)")
    return p


def progress_line(step: DesignProgress) -> str:
    """The stderr line of one step of seed 000's design."""
    head = f"design: phase {step.phase} {step.method}"
    it = step.iteration
    if it is None:
        return f"{head} done {step.seconds:.1f} s"
    return (f"{head} D-K iteration {it.index} ({step.route}): mu peak {it.mu_peak:.4f} at "
            f"{it.mu_peak_frequency:.3g} rad/s, {'accepted' if it.accepted else 'rejected'}, "
            f"{step.seconds:.1f} s")


def _print_progress(step: DesignProgress) -> None:
    sys.stderr.write(progress_line(step) + "\n")  # one write: a Ctrl-C cannot fall between line and newline
    sys.stderr.flush()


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
    shortest, longest = 1.0 / RATE_RANGE_HZ[1], 1.0 / RATE_RANGE_HZ[0]
    if args.seed == SEED004 and not shortest <= args.dt <= longest:  # the nodes' rates (1-10 000 Hz)
        print(f"design: error: --dt must be a period within {shortest:g}..{longest:g} s, got {args.dt}",
              file=sys.stderr)
        return 2
    options = None
    if args.seed == SEED000:
        try:
            options = DesignOptions(dt=args.dt, kv_phase1=args.kv_phase1, eps=args.eps,
                                    phase2_e2=args.phase2_e2, prewarp=args.prewarp,
                                    hinf_margin=args.hinf_margin, mixed_margin=args.mixed_margin,
                                    lmi_crosscheck=not args.no_lmi, timeout=args.timeout)
        except ValueError as exc:
            print(f"design: error: {exc}", file=sys.stderr)
            return 2
    quoted = " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    request = DesignRequest(json=args.json, dt=args.dt, options=options, phases=tuple(args.phases),
                            methods=tuple(args.methods), figures=args.figures,
                            report=args.report if args.seed == SEED000 else None, command=f"design {quoted}",
                            on_progress=None if args.quiet else _print_progress)
    try:
        SEED_DESIGNS[args.seed](request, log)
    except (UarmError, OSError, ValueError) as exc:
        print(f"design: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
