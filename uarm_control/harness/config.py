"""The shipped parameter files (``config/*.yaml``), found wherever the package is installed, and
the experiment parameters they give."""
from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from ..contract import (
    CHEN2LINK,
    COMPUTED_TORQUE,
    CONTROLLER_NODE,
    DISTURBANCE_NODE,
    FLEXIBLE_JOINT,
    PLANT_NODE,
    params_for,
)
from ..experiment import ExperimentParameters

PACKAGE = "uarm_control"
#: params file of each node (``config/<file>``) and the node name it configures
NODE_FILES = {PLANT_NODE: "plant.yaml", CONTROLLER_NODE: "controller.yaml", DISTURBANCE_NODE: "disturbance.yaml"}
#: The plant's params file of each model other than the UArm II.
MODEL_PLANT_FILES = {CHEN2LINK: "plant_chen2link.yaml", FLEXIBLE_JOINT: "plant_flexible_joint.yaml"}


def config_dir() -> Path:
    """``share/uarm_control/config`` of an installed package, else the source tree's ``config/``."""
    share_directory: Callable[[str], str] | None
    try:
        from ament_index_python.packages import PackageNotFoundError
        from ament_index_python.packages import get_package_share_directory as share_directory
    except ImportError:  # optional: present on a ROS install and with the PyPI wheels
        share_directory = None
    if share_directory is not None:
        try:
            shared = Path(share_directory(PACKAGE)) / "config"
            if shared.is_dir():
                return shared
        except (PackageNotFoundError, OSError):  # not installed by colcon / AMENT_PREFIX_PATH unset
            pass
    candidates = [Path(__file__).resolve().parents[2] / "config",    # source tree / editable install
                  Path(sys.prefix) / "share" / PACKAGE / "config"]     # pip install . (data files)
    for candidate in candidates:
        if (candidate / NODE_FILES[PLANT_NODE]).is_file():
            return candidate
    raise FileNotFoundError(f"cannot find the {PACKAGE} config directory (ament index, {candidates})")


def node_parameters(node: str, directory: Path | None = None, file: str | None = None) -> dict[str, Any]:
    """The ``ros__parameters`` of ``node`` in its shipped params file (``file``: another file of
    the config folder, e.g. ``plant_chen2link.yaml``), as ROS gives them to the node in the root
    namespace (:func:`~uarm_control.contract.params_for`: ``/**/<node>``, ``/**`` or ``<node>``).

    Raises
    ------
    ValueError
        No section of the file applies to ``node``.
    """
    path = (directory or config_dir()) / (file or NODE_FILES[node])
    try:
        return params_for(yaml.safe_load(path.read_text()), node)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


#: ``--rig`` names: the shipped params file of each (``ideal``: the default file with ``ideal: true``).
RIG_FILES = {"default": "plant.yaml", "calibrated": "plant_calibrated.yaml"}
RIGS = ("default", "ideal", "calibrated")
#: The rig a study runs on unless told otherwise: fitted to the seed's measured tables.
DEFAULT_RIG = "calibrated"


def rig_plant_parameters(rig: str = "default", directory: Path | None = None) -> dict[str, Any]:
    """The plant parameters of ``rig``: ``default``, ``ideal``, ``calibrated`` or a params file path.

    Raises
    ------
    FileNotFoundError
        ``rig`` is neither a name nor an existing file.
    """
    if rig == "ideal":
        return {**node_parameters(PLANT_NODE, directory), "ideal": True}
    if rig in RIG_FILES:
        return node_parameters(PLANT_NODE, directory, RIG_FILES[rig])
    path = Path(rig)
    if not path.is_file():
        raise FileNotFoundError(f"rig {rig!r} is not one of {', '.join(RIGS)} nor a params file")
    return node_parameters(PLANT_NODE, path.parent, path.name)


def rig_params_arguments(rig: str = "default", directory: Path | None = None) -> list[str]:
    """The ``plant_sim`` ROS arguments of ``rig`` (a node process: params file, and ``ideal``)."""
    if rig == "ideal":
        return ["--params-file", str((directory or config_dir()) / RIG_FILES["default"]), "-p", "ideal:=true"]
    if rig in RIG_FILES:
        return ["--params-file", str((directory or config_dir()) / RIG_FILES[rig])]
    rig_plant_parameters(rig, directory)  # the same checks
    return ["--params-file", str(Path(rig).resolve())]


def experiment_parameters(law: str, disturbance: str, design_file: str = "", directory: Path | None = None,
                          rig: str = "default") -> ExperimentParameters:
    """The parameters of one seed-000 run: the params files of ``directory`` (default: the shipped
    ones), the plant of ``rig`` (:func:`rig_plant_parameters`), with ``law``, ``disturbance`` and
    ``design_file`` (not used by ``ct``, which then takes Table 2's gains)."""
    return ExperimentParameters(
        plant=rig_plant_parameters(rig, directory),
        controller={**node_parameters(CONTROLLER_NODE, directory), "law": law,
                    "design_file": "" if law == COMPUTED_TORQUE else str(design_file)},
        disturbance={**node_parameters(DISTURBANCE_NODE, directory), "profile": disturbance})
