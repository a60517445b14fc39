"""One seed-004 design per test session (problems (14) and (22), what ``design --seed 004`` makes),
shared by the synthesis and the study tests."""
from __future__ import annotations

import functools
import tempfile
from pathlib import Path


@functools.cache
def seed004_design() -> tuple[dict, tuple[list[dict], dict], str]:
    """``(problem (14)'s designs, problem (22)'s (attempts, designs), path of the design file at 1 ms)``."""
    from uarm_control.contract import LMI_HINF
    from uarm_control.synthesis.seed004.analysis import design_problem_22, design_seed004
    from uarm_control.synthesis.seed004.design_file import seed004_design_to_dict, write_seed004_design
    d14 = design_seed004()
    p22 = design_problem_22(d14[LMI_HINF].gp)
    path = Path(tempfile.mkdtemp(prefix="uarm_seed004_")) / "design.json"
    write_seed004_design(path, seed004_design_to_dict(d14, 1e-3, None, p22))
    return d14, p22, str(path)
