"""Every name of the external contract (``shared/INTERFACES.md``), defined once.

Topics, their message types, services, node names, the controller's phase values, the laws and
disturbance profiles, the stamp label of a stamped disturbance and the lockstep/realtime modes.
Pure data, no rclpy: the nodes, the recorder, scoring, the harness and the tests import these
names from here (``test/test_contract.py`` fails if a name is spelled as a literal elsewhere in
the package). Names marked *ours* are additions to the contract, documented in ``README.md``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

# -- topics -----------------------------------------------------------------------------------------
# Relative names: they resolve in the node's namespace (``/joint_states`` in the root namespace,
# ``/rig2/joint_states`` under ``-r __ns:=/rig2``). ``/clock`` and ``/diagnostics`` are global, as in ROS.
JOINT_STATES = "joint_states"
COMMANDS = "effort_controller/commands"
DISTURBANCE = "uarm/disturbance"
REFERENCE = "uarm/controller/reference"
PHASE = "uarm/controller/phase"
CLOCK = "/clock"
#: *Ours*: actuator status of the plant (brake / pending / motor per joint), transient local; its
#: ``header.frame_id`` is ``"resets=<n>"``, the number of ``/uarm/reset`` calls so far.
ACTUATORS = "uarm/actuators"
ACTUATORS_RESETS_PREFIX = "resets="
#: *Ours*: ``header.frame_id`` of a ``/uarm/controller/reference`` message, ``"phase=<n>"``: the phase
#: the controller was in when it answered that state. The reference is stamped with the state it
#: answers, so a bag's experiment window (start .. phase 3) is exact in every mode, where the
#: unstamped phase topic's arrival order against the states is not.
REFERENCE_PHASE_PREFIX = "phase="
#: Health of the plant (rejected messages, emergency stop, overruns, watchdog trips).
DIAGNOSTICS = "/diagnostics"


def resolve(name: str, namespace: str = "/") -> str:
    """The fully qualified name of a topic or service ``name`` in ``namespace``, as rcl resolves it.

    >>> resolve(JOINT_STATES), resolve(JOINT_STATES, "/rig2"), resolve(CLOCK, "/rig2")
    ('/joint_states', '/rig2/joint_states', '/clock')
    """
    if name.startswith("/"):
        return name
    if not namespace.startswith("/"):
        raise ValueError(f"a namespace is absolute (starts with /), got {namespace!r}")
    return f"{namespace.rstrip('/')}/{name}"


#: ROS 2 type of each topic (``pkg/msg/Type``).
TOPIC_TYPES: dict[str, str] = {
    JOINT_STATES: "sensor_msgs/msg/JointState",
    COMMANDS: "std_msgs/msg/Float64MultiArray",
    DISTURBANCE: "std_msgs/msg/Float64MultiArray",
    REFERENCE: "sensor_msgs/msg/JointState",
    PHASE: "std_msgs/msg/UInt8",
    CLOCK: "rosgraph_msgs/msg/Clock",
    ACTUATORS: "sensor_msgs/msg/JointState",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
}

# -- services (relative, like the topics) ---------------------------------------------------------
RESET_SERVICE = "uarm/reset"
#: *Ours*: starts the experiment of a controller run with ``autostart:=false`` (std_srvs/Trigger).
START_SERVICE = "uarm/controller/start"


def brake_service(joint: str) -> str:
    """``/uarm/<joint>/brake`` (std_srvs/SetBool): ``true`` engages, ``false`` releases."""
    return f"uarm/{joint}/brake"


def motor_service(joint: str) -> str:
    """``/uarm/<joint>/motor`` (std_srvs/SetBool): enables / disables that joint's motor."""
    return f"uarm/{joint}/motor"


# -- nodes ------------------------------------------------------------------------------------------
PLANT_NODE = "uarm_plant"
#: *Ours*: the plant's companion node that serves its brake / motor / reset services.
PLANT_SERVICES_NODE = "uarm_plant_services"
#: *Ours*: the realtime plant's input node: its command and disturbance subscriptions are taken by
#: the stepping thread once per period (never spun by an executor).
PLANT_INPUTS_NODE = "uarm_plant_inputs"
CONTROLLER_NODE = "uarm_controller"
DISTURBANCE_NODE = "uarm_disturbance"
RECORDER_NODE = "uarm_recorder"

#: Executable (console script) of each node.
EXECUTABLES: dict[str, str] = {PLANT_NODE: "plant_sim", CONTROLLER_NODE: "controller",
                               DISTURBANCE_NODE: "disturbance", RECORDER_NODE: "recorder"}

# -- values -----------------------------------------------------------------------------------------
#: The plant's ``model`` values: seed 000's arm, seed 001's two-link arm, seed 004's flexible joint.
UARM2 = "uarm2"
CHEN2LINK = "chen2link"
FLEXIBLE_JOINT = "flexible_joint"
MODELS: tuple[str, ...] = (UARM2, CHEN2LINK, FLEXIBLE_JOINT)

#: Joints of the UArm II, base to tip; seed 001's arm and seed 004's joint (their config files list them).
UARM_JOINTS: tuple[str, str, str] = ("joint1", "joint2", "joint3")
CHEN2LINK_JOINTS: tuple[str, str] = UARM_JOINTS[:2]
FLEXIBLE_JOINT_JOINTS: tuple[str, str] = ("arm", "motor")

#: Plant modes.
LOCKSTEP = "lockstep"
REALTIME = "realtime"
PLANT_MODES: tuple[str, ...] = (LOCKSTEP, REALTIME)

#: The ``law`` values of the controller: computed torque alone, then the seed-000 robust laws.
COMPUTED_TORQUE = "ct"
H2, HINF, H2HINF, MU = "h2", "hinf", "h2hinf", "mu"
ROBUST_LAWS: tuple[str, ...] = (H2, HINF, H2HINF, MU)
#: Seed 001's nonlinear H∞ tracking law (Chen, Lee & Feng), for fully actuated models.
CHEN_HINF = "chen_hinf"
#: The seed-000 laws of the APA experiment.
APA_LAWS: tuple[str, ...] = (COMPUTED_TORQUE, *ROBUST_LAWS)
LAWS: tuple[str, ...] = (*APA_LAWS, CHEN_HINF)

#: The seeds whose experiments ``design`` / ``study --seed`` run.
SEED000, SEED001, SEED004 = "000", "001", "004"
SEEDS: tuple[str, ...] = (SEED000, SEED001, SEED004)

#: The ``profile`` values of the disturbance node: seed 000's eqs. 26–27, seed 001's square waves.
NO_DISTURBANCE = "none"
SQUARE = "square"
STEPS_CHIRPS = "steps_chirps"
SEED000_DISTURBANCE_PROFILES: tuple[str, ...] = (NO_DISTURBANCE, "td1", "td2")
DISTURBANCE_PROFILES: tuple[str, ...] = (*SEED000_DISTURBANCE_PROFILES, SQUARE, STEPS_CHIRPS)

#: Label prefix of a stamped ``Float64MultiArray`` (a disturbance, or a command of our controller):
#: ``layout.dim[0].label = "stamp_ns=<stamp in ns of the plant state it answers>"``.
ARRAY_STAMP_PREFIX = "stamp_ns="


def array_stamp_label(stamp_ns: int) -> str:
    """The ``layout.dim[0].label`` of an array that answers the state stamped ``stamp_ns``."""
    return f"{ARRAY_STAMP_PREFIX}{int(stamp_ns)}"


def parse_prefixed_int(label: str, prefix: str) -> int | None:
    """The integer in ``"<prefix><n>"``, ``None`` if ``label`` is not of that form."""
    if not label.startswith(prefix):
        return None
    try:
        return int(label[len(prefix):])
    except ValueError:
        return None


def parse_array_stamp_label(label: str) -> int | None:
    """The plant stamp (ns) in an array's label, ``None`` if the label carries none."""
    return parse_prefixed_int(label, ARRAY_STAMP_PREFIX)


class Phase(IntEnum):
    """Values of ``/uarm/controller/phase`` (std_msgs/UInt8)."""

    IDLE = 0
    PHASE1 = 1
    PHASE2 = 2
    DONE = 3
    FAULT = 255


# -- parameters -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ParameterSpec:
    """One ROS parameter of a node: name, default (its type fixes the parameter type), description.

    The node shells declare these; the ROS-free experiment reads the same specs, so both take the
    same defaults.
    """

    name: str
    default: Any
    description: str


def params_file_key(node: str) -> str:
    """The key of ``node``'s section in a params file that applies in any namespace: ``/**/<node>``."""
    return f"/**/{node}"


def _key_pattern(key: str) -> re.Pattern[str]:
    """rcl's reading of a params file's node key, as a regex on a fully qualified node name: a
    relative key is absolute, ``**`` is any number of namespace levels (none too), ``*`` within a
    name any characters but ``/`` (``test/test_ros_files.py`` checks it against rcl itself)."""
    parts = ("" if key.startswith("/") else "/") + key
    regex = ""
    for token in parts.split("/")[1:]:
        regex += r"(/[^/]+)*" if token == "**" else "/" + re.escape(token).replace(r"\*", "[^/]+")
    return re.compile(f"^{regex}$")


def params_for(data: Any, node: str, namespace: str = "/") -> dict[str, Any]:
    """The ``ros__parameters`` a params file (its YAML ``data``) gives node ``node`` in ``namespace``,
    as ROS applies them: every section whose key matches (``/**``, ``/**/<node>``, ``<node>``, ...),
    in file order, later ones overriding.

    Raises
    ------
    ValueError
        No section applies to the node, or a matching section has no ``ros__parameters`` mapping.
    """
    name = resolve(node, namespace)
    found: dict[str, Any] = {}
    matched = False
    for key, section in (data.items() if isinstance(data, dict) else ()):
        if not _key_pattern(str(key)).fullmatch(name):
            continue
        values = section.get("ros__parameters") if isinstance(section, dict) else None
        if not isinstance(values, dict):
            raise ValueError(f"section {key!r} has no ros__parameters mapping")
        found.update(values)
        matched = True
    if not matched:
        raise ValueError(f"no section applies to node {name} (keys: {', '.join(map(str, data or {}))}); "
                         f"key it {params_file_key(node)!r}")
    return found


def parameter_defaults(specs: list[ParameterSpec] | tuple[ParameterSpec, ...]) -> dict[str, Any]:
    """``{name: default}`` of ``specs``."""
    return {spec.name: spec.default for spec in specs}


#: The rates a node accepts (Hz): below 1 Hz the arm is not under control; above 10 kHz neither the
#: realtime loop (≈ 40 µs a period here) nor the wire (≈ 20–80 µs a lockstep round trip) keeps up,
#: and a state stamp in whole ns would carry the period's rounding. Plant and controller share it.
RATE_RANGE_HZ = (1.0, 10_000.0)


def check_rate(value: Any, name: str = "rate_hz") -> float:
    """``value`` as a rate in :data:`RATE_RANGE_HZ`, else ``ValueError`` naming ``name``."""
    low, high = RATE_RANGE_HZ
    rate = float(value)
    if not low <= rate <= high:
        raise ValueError(f"{name} must be within {low:g}..{high:g} Hz, got {value!r}")
    return rate


def split_names(text: str) -> list[str]:
    """``"joint1, joint3"`` → ``["joint1", "joint3"]`` (empty entries dropped)."""
    return [part.strip() for part in text.split(",") if part.strip()]

# -- seed 004's synthesis methods (design --seed 004) ----------------------------------------------
#: ``K`` of problem (14) with the robust-stability LMI (14d), and ``K̂`` without it.
LMI_HINF, LMI_HINF_NOMINAL = "lmi_hinf", "lmi_hinf_nominal"
SEED004_METHODS: tuple[str, ...] = (LMI_HINF, LMI_HINF_NOMINAL)
#: Every ``law`` of the controller: seed 000's, seed 001's, seed 004's (its two LMI controllers).
ALL_LAWS: tuple[str, ...] = (*LAWS, *SEED004_METHODS)
