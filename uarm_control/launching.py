"""What ``launch/experiment.launch.py`` and ``launch/rig.launch.py`` start, as plain data (no ROS).

The launch files declare :data:`EXPERIMENT_ARGUMENTS` / :data:`RIG_ARGUMENTS`
(:func:`argument_actions`) and turn each :class:`NodeLaunch` of :func:`experiment_nodes` /
:func:`rig_nodes` into a ``launch_ros`` Node (:func:`node_actions`), its parameters written to a
params file of its own (:func:`write_params_file`); they pass in the ``launch`` classes, which this
module never imports. Kept here, not in the
launch files, so that it is typed, linted and tested without ``launch`` installed.

Two choices follow from how ROS resolves names:

- Our nodes get no ``name=``: launch_ros renames a node with the process-wide remap ``__node:=``,
  which would give the plant's companion nodes (its services and inputs) the plant's name too. Every
  executable names its node as the contract says (``contract.EXECUTABLES``).
- A params file keyed by the bare node name (``uarm_plant:``, as older rig files and the shipped
  ones before issue 1 are) is read by rcl as ``/uarm_plant``: under ``-r __ns:=/rig2`` it would not
  apply. So the node's section is read here (keys ``uarm_plant``, ``/**/uarm_plant``, ``/**``,
  ``/rig2/uarm_plant``, … matched as rcl matches them, tested against rcl) and written again keyed
  ``/**/<node>``, which applies in any namespace.
"""
from __future__ import annotations

import re
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .contract import (
    APA_LAWS,
    CLOCK,
    COMPUTED_TORQUE,
    CONTROLLER_NODE,
    DISTURBANCE_NODE,
    EXECUTABLES,
    LOCKSTEP,
    PLANT_MODES,
    PLANT_NODE,
    RECORDER_NODE,
    SEED000_DISTURBANCE_PROFILES,
    params_for,
)

PACKAGE = "uarm_control"
#: Installed files (below ``share/uarm_control``) the launch files read.
CONFIG_DIR = "config"
URDF_FILE = "urdf/uarm2.urdf"
RVIZ_FILE = "rviz/uarm2.rviz"
NODE_FILES = {PLANT_NODE: "plant.yaml", CONTROLLER_NODE: "controller.yaml", DISTURBANCE_NODE: "disturbance.yaml"}
#: ``rig:=`` names, as ``study --rig`` takes them (equal to ``harness.config.RIG_FILES``, tested);
#: anything else is a plant params file. ``ideal`` is the default file with ``ideal: true``.
RIG_FILES = {"default": "plant.yaml", "calibrated": "plant_calibrated.yaml"}
IDEAL = "ideal"
#: The rig of ``study`` unless told otherwise (``harness.config.DEFAULT_RIG``): fitted to seed 000.
DEFAULT_RIG = "calibrated"
#: ``use_sim_time:=auto``: true in lockstep (the plant publishes ``/clock``), false in realtime.
AUTO = "auto"
SIM_TIME_CHOICES = (AUTO, "true", "false")
STORAGES = ("sqlite3", "mcap")
BOOLEANS = ("true", "false")
ROBOT_STATE_PUBLISHER = "robot_state_publisher"
RVIZ = "rviz2"
#: TF is global in ROS; a rig in a namespace gets its own (``/rig2/tf``), as multi-robot setups do.
TF_REMAPPINGS = (("/tf", "tf"), ("/tf_static", "tf_static"))
#: The RViz config reads ``/robot_description``; in a namespace it is ``/rig2/robot_description``.
DESCRIPTION_REMAPPING = ("/robot_description", "robot_description")


@dataclass(frozen=True)
class Argument:
    """One launch argument: ``name:=value`` on the ``ros2 launch`` command line."""

    name: str
    default: str
    description: str
    choices: tuple[str, ...] | None = None


_NAMESPACE = Argument("namespace", "", "ROS namespace of every node, e.g. rig2 ('' = the root namespace)")
_RIG = Argument("rig", DEFAULT_RIG, f"plant params: {', '.join([*RIG_FILES, IDEAL])} (share/{PACKAGE}/{CONFIG_DIR}/"
                                    f"{{{', '.join(RIG_FILES.values())}}}) or a plant params file path")
_MODE = Argument("mode", LOCKSTEP, "plant mode", PLANT_MODES)
_SIM_TIME = Argument("use_sim_time", AUTO, "use_sim_time of every node but the plant (the clock's source); "
                                           f"auto: true in lockstep, where the plant publishes {CLOCK}",
                     SIM_TIME_CHOICES)

EXPERIMENT_ARGUMENTS: tuple[Argument, ...] = (
    Argument("law", COMPUTED_TORQUE, "controller law", APA_LAWS),
    Argument("design_file", "", "design file of the robust laws (design --json PATH); not used by ct"),
    Argument("profile", SEED000_DISTURBANCE_PROFILES[0], "disturbance profile (seed 000, eqs. 26-27)",
             SEED000_DISTURBANCE_PROFILES),
    _RIG, _MODE, _NAMESPACE, _SIM_TIME,
    Argument("output", "", "bag directory the recorder creates ('' = uarm_<date-time> in the working directory)"),
    Argument("storage", STORAGES[0], "bag storage", STORAGES),
)
RIG_ARGUMENTS: tuple[Argument, ...] = (_RIG, _MODE, _NAMESPACE, _SIM_TIME,
                                       Argument("rviz", "true", "start RViz", BOOLEANS))


@dataclass(frozen=True)
class NodeLaunch:
    """One node to start: what a launch_ros ``Node`` is given. ``parameters`` go to a params file
    keyed ``/**/<node>`` (our nodes; ``node`` the contract's name) or ``/**`` (others)."""

    package: str
    executable: str
    namespace: str
    parameters: dict[str, Any]
    node: str = ""
    arguments: tuple[str, ...] = ()
    remappings: tuple[tuple[str, str], ...] = field(default=())


def _choice(values: Mapping[str, str], argument: Argument) -> str:
    value = str(values.get(argument.name, argument.default))
    if argument.choices is not None and value not in argument.choices:
        raise ValueError(f"{argument.name} must be one of {', '.join(argument.choices)}, got {value!r}")
    return value


_NAME_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def namespace_of(text: str) -> str:
    """``"rig2"`` or ``"/rig2"`` → ``"/rig2"``; ``""`` or ``"/"`` → ``""`` (the root namespace).

    Raises
    ------
    ValueError
        Not a valid ROS namespace.
    """
    stripped = text.strip().strip("/")
    tokens = stripped.split("/") if stripped else []
    bad = [t for t in tokens if not _NAME_TOKEN.match(t)]
    if bad:
        raise ValueError(f"namespace {text!r} is not a ROS namespace (bad part {bad[0]!r})")
    return "/" + "/".join(tokens) if tokens else ""


def use_sim_time_of(text: str, mode: str) -> bool:
    """``use_sim_time:=`` (``auto``, ``true``, ``false``) for ``mode``."""
    if text not in SIM_TIME_CHOICES:
        raise ValueError(f"use_sim_time must be one of {', '.join(SIM_TIME_CHOICES)}, got {text!r}")
    return mode == LOCKSTEP if text == AUTO else text == "true"


def node_section(path: Path, node: str, namespace: str = "") -> dict[str, Any]:
    """The ``ros__parameters`` that the params file ``path`` gives node ``node`` in ``namespace``
    (:func:`~uarm_control.contract.params_for`: sections in file order, later ones win, as rcl
    applies them).

    Raises
    ------
    ValueError
        No section of the file applies to that node.
    """
    try:
        return params_for(yaml.safe_load(Path(path).read_text()), node, namespace or "/")
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


def rig_file(rig: str, share: Path) -> Path:
    """The plant params file of ``rig:=`` (a name of :data:`RIG_FILES`, ``ideal``, or a path).

    Raises
    ------
    FileNotFoundError
        ``rig`` is neither a name nor an existing file.
    """
    if rig in RIG_FILES or rig == IDEAL:
        return share / CONFIG_DIR / RIG_FILES.get(rig, RIG_FILES["default"])
    path = Path(rig).expanduser()
    if not path.is_file():
        raise FileNotFoundError(f"rig {rig!r} is not one of {', '.join([*RIG_FILES, IDEAL])} nor a params file")
    return path.resolve()


def _plant(values: Mapping[str, str], share: Path, namespace: str, mode: str) -> NodeLaunch:
    rig = _choice(values, _RIG)
    parameters = {**node_section(rig_file(rig, share), PLANT_NODE, namespace), "mode": mode}
    if rig == IDEAL:
        parameters["ideal"] = True
    return NodeLaunch(PACKAGE, EXECUTABLES[PLANT_NODE], namespace, parameters, PLANT_NODE)


def experiment_nodes(values: Mapping[str, str], share: Path) -> list[NodeLaunch]:
    """Plant, disturbance, controller and recorder of one seed-000 run, as ``launch_ros`` starts them
    together (no start order): the controller starts the experiment only once the recorder and the
    disturbance node listen to its reference (``start_after_subscribers: 2``), and the disturbance is
    timed from the first reference (``time_origin: experiment``), so a late node misses nothing. In
    lockstep the controller stops answering at T_f (the plant's last state is t = T_f), as the
    harness's runs in separate processes do.

    Raises
    ------
    ValueError, FileNotFoundError
        A bad argument: a value outside its choices, a robust law without ``design_file``, a rig file
        without a section for the plant.
    """
    law, profile = _choice(values, EXPERIMENT_ARGUMENTS[0]), _choice(values, EXPERIMENT_ARGUMENTS[2])
    mode, namespace = _choice(values, _MODE), namespace_of(_choice(values, _NAMESPACE))
    design_file = str(values.get("design_file", ""))
    if law != COMPUTED_TORQUE and not design_file:
        raise ValueError(f"law {law} needs design_file:=PATH (write one with 'design --json PATH')")
    sim_time = use_sim_time_of(_choice(values, _SIM_TIME), mode)
    config = share / CONFIG_DIR

    def ours(node: str, parameters: dict[str, Any]) -> NodeLaunch:
        return NodeLaunch(PACKAGE, EXECUTABLES[node], namespace, {**parameters, "use_sim_time": sim_time}, node)

    controller = {**node_section(config / NODE_FILES[CONTROLLER_NODE], CONTROLLER_NODE, namespace),
                  "law": law, "design_file": design_file if law != COMPUTED_TORQUE else "",
                  "start_after_subscribers": 2}
    if mode == LOCKSTEP:
        controller["hold_after_done"] = False
    disturbance = {**node_section(config / NODE_FILES[DISTURBANCE_NODE], DISTURBANCE_NODE, namespace),
                   "profile": profile, "time_origin": "experiment"}
    recorder = {"output": str(values.get("output", "")), "storage": _choice(values, EXPERIMENT_ARGUMENTS[-1]),
                "controller": law, "disturbance": profile}
    return [_plant(values, share, namespace, mode), ours(DISTURBANCE_NODE, disturbance),
            ours(CONTROLLER_NODE, controller), ours(RECORDER_NODE, recorder)]


def rig_nodes(values: Mapping[str, str], share: Path) -> list[NodeLaunch]:
    """The plant, robot_state_publisher (``robot_description`` = ``share/uarm_control/urdf/uarm2.urdf``)
    and, unless ``rviz:=false``, RViz with ``share/uarm_control/rviz/uarm2.rviz``; TF and the
    description in the rig's namespace.

    Raises
    ------
    ValueError, FileNotFoundError
        A bad argument (see :func:`experiment_nodes`).
    """
    mode, namespace = _choice(values, _MODE), namespace_of(_choice(values, _NAMESPACE))
    sim_time = use_sim_time_of(_choice(values, _SIM_TIME), mode)
    publisher = NodeLaunch(ROBOT_STATE_PUBLISHER, ROBOT_STATE_PUBLISHER, namespace,
                           {"robot_description": (share / URDF_FILE).read_text(), "use_sim_time": sim_time},
                           remappings=TF_REMAPPINGS)
    nodes = [_plant(values, share, namespace, mode), publisher]
    if _choice(values, RIG_ARGUMENTS[-1]) == "true":
        nodes.append(NodeLaunch(RVIZ, RVIZ, namespace, {"use_sim_time": sim_time},
                                arguments=("-d", str(share / RVIZ_FILE)),
                                remappings=(*TF_REMAPPINGS, DESCRIPTION_REMAPPING)))
    return nodes


def params_document(launch: NodeLaunch) -> dict[str, Any]:
    """The params file of ``launch``: its parameters keyed ``/**/<node>`` (``/**`` without a node)."""
    key = f"/**/{launch.node}" if launch.node else "/**"
    return {key: {"ros__parameters": dict(launch.parameters)}}


def write_params_file(directory: Path, launch: NodeLaunch) -> Path:
    """Write :func:`params_document` of ``launch`` to ``directory`` and return its path."""
    path = Path(directory) / f"{launch.executable}.yaml"
    path.write_text(yaml.safe_dump(params_document(launch), sort_keys=False))
    return path


def argument_actions(arguments: Sequence[Argument], declare: Callable[..., Any]) -> list[Any]:
    """``declare(name, default_value=…, description=…, choices=…)`` (``launch.actions.DeclareLaunchArgument``)
    of each of ``arguments``."""
    return [declare(argument.name, default_value=argument.default, description=argument.description,
                    **({"choices": list(argument.choices)} if argument.choices else {}))
            for argument in arguments]


def node_actions(nodes: Sequence[NodeLaunch], node: Callable[..., Any]) -> list[Any]:
    """``node(package=…, executable=…, …)`` (``launch_ros.actions.Node``) of each of ``nodes``, its
    parameters in a params file of its own (in a new temporary directory), its output on the screen."""
    directory = Path(tempfile.mkdtemp(prefix="uarm_launch_"))
    return [node(package=launch.package, executable=launch.executable, output="screen",
                 parameters=[str(write_params_file(directory, launch))], arguments=list(launch.arguments),
                 remappings=list(launch.remappings), **({"namespace": launch.namespace} if launch.namespace else {}))
            for launch in nodes]
