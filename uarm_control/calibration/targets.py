"""The targets of a calibration: the seed's Tables 6–8 or recorded bags, each as runs to redo."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from .. import seed000
from ..contract import (
    COMPUTED_TORQUE,
    ROBUST_LAWS,
    SEED000_DISTURBANCE_PROFILES,
)
from ..harness.config import experiment_parameters
from ..harness.selfcheck import DIRECT
from ..recording.metadata import read_custom_data
from ..scoring import load_run, score_run
from ..scoring.bagdata import BagError, experiment_window
from .objective import BagTarget, RunCase

__all__ = ["TABLE_LAWS", "FIT_DISTURBANCES", "HELD_OUT_DISTURBANCES", "DESIGN_FILE_KEY", "table_cases",
           "setpoint_cases", "bag_target"]

#: The seed's rows (no computed-torque row), the tables fitted (6 and 7) and the one held out (8).
TABLE_LAWS = ROBUST_LAWS
FIT_DISTURBANCES = SEED000_DISTURBANCE_PROFILES[:2]
HELD_OUT_DISTURBANCES = SEED000_DISTURBANCE_PROFILES[2:]
#: The bag's custom_data key naming the design file the run used (the study writes it).
DESIGN_FILE_KEY = "design_file"


def _case(law: str, disturbance: str, design_file: str, config: Path | None, through: str) -> RunCase:
    parameters = experiment_parameters(law, disturbance, design_file, config)
    return RunCase(law, disturbance, dict(parameters.controller), dict(parameters.disturbance), through)


def table_cases(design_file: str, config: Path | None = None,
                through: str = DIRECT) -> tuple[list[RunCase], list[RunCase]]:
    """The runs behind the fitted cells (Tables 6–7) and the held-out ones (Table 8), each run
    ``through`` the ROS-free experiment or the nodes."""
    fit = [_case(law, d, design_file, config, through) for d in FIT_DISTURBANCES for law in TABLE_LAWS]
    held = [_case(law, d, design_file, config, through) for d in HELD_OUT_DISTURBANCES for law in TABLE_LAWS]
    return fit, held


def setpoint_cases(design_file: str, config: Path | None = None, through: str = DIRECT) -> list[RunCase]:
    """Every run of the study (computed torque and the four robust laws, each disturbance): the
    seed's text says each ends at its set-points (:data:`uarm_control.seed000.SETPOINT_TOLERANCE_DEG`)."""
    return [_case(law, disturbance, design_file, config, through) for disturbance in SEED000_DISTURBANCE_PROFILES
            for law in (COMPUTED_TORQUE, *TABLE_LAWS)]


def table_targets() -> dict[tuple[str, str], tuple[float, float]]:
    """The printed (E_τ, L2) per (law, disturbance)."""
    return dict(seed000.TABLES_6_8)


def bag_target(bag: Path | str, design_file: str | None = None, config: Path | None = None,
               through: str = DIRECT) -> BagTarget:
    """A recorded run as a target: its law and disturbance from the bag's labels, its design file
    from ``design_file`` or the bag's ``custom_data``, the node parameters from the params files;
    rerun ``through`` the ROS-free experiment or the nodes.

    Raises
    ------
    BagError
        The bag cannot be read, is not labelled with its law and disturbance, or names no design
        file where its law needs one.
    """
    custom: dict[str, Any] = read_custom_data(bag)
    law, disturbance = custom.get("controller"), custom.get("disturbance")
    if not law or not disturbance:
        raise BagError(f"{bag}: custom_data must name its controller and disturbance (recorder parameters "
                       f"controller:=, disturbance:=); it has {custom}")
    design = design_file or custom.get(DESIGN_FILE_KEY, "")
    if law != COMPUTED_TORQUE and not design:
        raise BagError(f"{bag}: law {law} needs its design file: pass --design-file (the bag names none)")
    if design and not Path(design).is_file():
        raise BagError(f"{bag}: design file {design} does not exist")
    run = experiment_window(load_run(bag))
    score = score_run(run)
    return BagTarget(str(bag), _case(law, disturbance, design, config, through), run.position, run.effort,
                     indexes=(score.E_tau, score.L2_deg))
