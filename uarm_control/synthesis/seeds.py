"""One entry point per seed for the designs: ``SEED_DESIGNS[seed](request, log)`` designs that
seed's controllers and writes its design file (and its figures and report when asked).

=====  ============================================================================================
000    the robust controllers of seed 000 (H2, H∞, H2/H∞, μ per phase): :func:`.pipeline.design_all`
001    seed 001's four Chen–Lee–Feng cases and Johansson's reference: :mod:`.robotic_hinf`
004    seed 004's LMI controllers K and K̂ of problems (14) and (22): :mod:`.seed004`
=====  ============================================================================================

Every entry raises the package's errors (:class:`~uarm_control.errors.UarmError`), ``OSError`` or
``ValueError``; ``design`` reports them in one line.
"""
from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass

from ..atomic import atomic_write_text
from ..contract import LMI_HINF, SEED000, SEED001, SEED004
from .design_file import design_to_dict, write_design_file
from .options import DesignOptions
from .pipeline import METHODS, OnProgress, design_all
from .report import make_figures, render_report, sensitivity_studies
from .robotic_hinf import design_file_content, seed001_designs
from .seed004.analysis import design_problem_22, design_seed004
from .seed004.design_file import seed004_design_to_dict, write_seed004_design
from .seed004.figures import make_seed004_figures

__all__ = ["DesignRequest", "SEED_DESIGNS", "seed000_files", "seed001_files", "seed004_files"]

Log = Callable[[str], None]


@dataclass(frozen=True)
class DesignRequest:
    """What ``design`` was asked for (the paths already checked writable)."""

    json: str
    """The design file to write."""
    dt: float
    """Control period (s) the controllers are discretised for."""
    options: DesignOptions | None = None
    """Seed 000's synthesis options (``None``: the defaults at ``dt``)."""
    phases: tuple[int, ...] = (1, 2)
    methods: tuple[str, ...] = METHODS
    figures: str | None = None
    """Folder for the PNG figures, if any."""
    report: str | None = None
    """Seed 000's markdown report (docs/design.md), if any."""
    command: str = "design"
    """The command line, quoted in the report."""
    on_progress: OnProgress | None = None
    """Seed 000: receives each method of each phase, and each D-K iteration, as it ends."""


def seed000_files(request: DesignRequest, log: Log) -> None:
    """Seed 000: the design file, and the sensitivity studies, figures and report when asked."""
    opts = request.options if request.options is not None else DesignOptions(dt=request.dt)
    t0 = time.perf_counter()
    designs = design_all(opts, phases=request.phases, methods=request.methods, log=log,
                         on_progress=request.on_progress)
    studies = None
    if request.report:
        studies = sensitivity_studies(opts)
        log(f"sensitivity studies {studies['seconds']:.2f} s")
    total = time.perf_counter() - t0
    data = design_to_dict(designs, opts, total_seconds=total)
    if studies is not None:
        data["studies"] = studies
    write_design_file(request.json, data)
    log(f"wrote {request.json} ({sum(len(p.methods) for p in designs.values())} controllers, "
        f"synthesis total {total:.2f} s)")
    figures = None
    if request.figures:
        figures = make_figures(designs, request.figures, opts.dt)
        log(f"wrote {len(figures)} figures to {request.figures}")
    if request.report:
        render_report(data, figures, request.report, request.command)
        log(f"wrote {request.report}")


def seed001_files(request: DesignRequest, log: Log) -> None:
    """Seed 001: T0 and K of each case (γ, R, Q), the design file."""
    t0 = time.perf_counter()
    designs = seed001_designs()
    atomic_write_text(request.json, json.dumps(design_file_content(designs), indent=2) + "\n")
    for case, design in designs.items():
        log(f"{case:<10s} gamma {design.gamma:g}, R {design.R[0, 0]:g} I: T11 = T12 = {design.T0[0, 0]:.6f} I, "
            f"residual of eq. 43 {design.residual:.1e}")
    log(f"wrote {request.json} ({len(designs)} cases in {time.perf_counter() - t0:.3f} s)")


def seed004_files(request: DesignRequest, log: Log) -> None:
    """Seed 004: K and K̂ of problems (14) and (22), the design file and the figures."""
    designs = design_seed004(log=log)
    problem_22 = design_problem_22(designs[LMI_HINF].gp, log=log)
    write_seed004_design(request.json, seed004_design_to_dict(designs, request.dt, None, problem_22))
    log(f"wrote {request.json}")
    if request.figures:
        paths = make_seed004_figures(designs, request.figures, problem_22[1])
        log(f"wrote {len(paths)} figures to {request.figures}")


#: The designs by seed.
SEED_DESIGNS: dict[str, Callable[[DesignRequest, Log], None]] = {
    SEED000: seed000_files, SEED001: seed001_files, SEED004: seed004_files}
