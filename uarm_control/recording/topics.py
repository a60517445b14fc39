"""The topics the recorder knows: the contract's (``shared/INTERFACES.md``) and user-named ones.

Pure data, no rclpy: names and types come from :mod:`uarm_control.contract`.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
from enum import Enum

from .. import contract


class StampSource(Enum):
    """Where a message's plant time comes from (see :mod:`uarm_control.recording.timebase`)."""

    #: ``builtin_interfaces/Time`` first in the message: std_msgs/Header (JointState) or Clock.
    HEADER = "header"
    #: ``Float64MultiArray`` whose ``layout.dim[0].label`` is ``stamp_ns=<ns>`` (disturbances).
    LABEL = "label"
    #: no stamp in the message: the latest plant time seen.
    LATEST = "latest"


@dataclass(frozen=True)
class TopicSpec:
    """One recorded topic.

    Attributes
    ----------
    name
        Topic name as in the root namespace, e.g. ``/joint_states``.
    msgtype
        ROS 2 type name, e.g. ``sensor_msgs/msg/JointState``.
    stamp
        Where its plant time comes from.
    latched
        Published transient-local (subscribe the same way to get the last value).
    plant_clock
        Its stamps *define* plant time (the plant's own topics): they advance the
        "latest plant time" that stamps headerless messages.
    namespaced
        The name resolves in the recorder's namespace (:meth:`in_namespace`): the contract's
        relative names, and a user's topic given without a leading ``/``.
    run_phase
        The controller's phase (``uarm/controller/phase``): the bag's run state follows it.
    """

    name: str
    msgtype: str
    stamp: StampSource = StampSource.LATEST
    latched: bool = False
    plant_clock: bool = False
    namespaced: bool = False
    run_phase: bool = False

    def in_namespace(self, namespace: str) -> TopicSpec:
        """This topic as a node in ``namespace`` names it (``/rig2/joint_states``); itself if global."""
        if not self.namespaced or namespace.rstrip("/") == "":
            return self
        return replace(self, name=contract.resolve(self.name.lstrip("/"), namespace))


def _contract_topic(name: str, stamp: StampSource = StampSource.LATEST, **flags: bool) -> TopicSpec:
    return TopicSpec(contract.resolve(name), contract.TOPIC_TYPES[name], stamp,
                     namespaced=not name.startswith("/"), **flags)


JOINT_STATES = _contract_topic(contract.JOINT_STATES, StampSource.HEADER, plant_clock=True)
COMMANDS = _contract_topic(contract.COMMANDS)
DISTURBANCE = _contract_topic(contract.DISTURBANCE, StampSource.LABEL)
REFERENCE = _contract_topic(contract.REFERENCE, StampSource.HEADER)
PHASE = _contract_topic(contract.PHASE, latched=True, run_phase=True)
CLOCK = _contract_topic(contract.CLOCK, StampSource.HEADER, plant_clock=True)
#: The plant's actuator status (brakes, motors; stamped with plant time, published on change).
ACTUATORS = _contract_topic(contract.ACTUATORS, StampSource.HEADER, latched=True)
#: The plant's health, stamped with plant time.
DIAGNOSTICS = _contract_topic(contract.DIAGNOSTICS, StampSource.HEADER)

#: Every topic of the contract, in the order the recorder subscribes them.
CONTRACT_TOPICS: tuple[TopicSpec, ...] = (JOINT_STATES, COMMANDS, DISTURBANCE, REFERENCE, PHASE, ACTUATORS,
                                          DIAGNOSTICS, CLOCK)
#: What the recorder records unless told: every contract topic but ``/clock`` (``ros2 bag play
#: --clock`` publishes its own; a bag's plant time is in the states' stamps).
DEFAULT_TOPICS: tuple[TopicSpec, ...] = tuple(spec for spec in CONTRACT_TOPICS if spec is not CLOCK)
CONTRACT_BY_NAME: dict[str, TopicSpec] = {spec.name: spec for spec in CONTRACT_TOPICS}


def contract_name(topic: str, namespace: str = "/") -> str | None:
    """The contract's name (:mod:`uarm_control.contract`) of ``topic`` as a node in ``namespace``
    resolves it (``/rig2/joint_states`` → ``joint_states``), ``None`` for another topic."""
    for name in contract.TOPIC_TYPES:
        if contract.resolve(name, namespace) == topic:
            return name
    return None


def bag_namespace(topics: Iterable[str]) -> str:
    """The namespace of the rig whose contract topics a bag holds (``/`` or e.g. ``/rig2``), found
    from its ``joint_states`` topic (else its reference).

    Raises
    ------
    ValueError
        The bag holds the topics of more than one namespace.
    """
    names = list(topics)
    for spec in (JOINT_STATES, REFERENCE):
        suffix = spec.name
        found = sorted({name[:-len(suffix)] or "/" for name in names if name.endswith(suffix)})
        if len(found) > 1:
            raise ValueError(f"the bag holds {spec.name.lstrip('/')} of several namespaces: {', '.join(found)}")
        if found:
            return found[0]
    return "/"


def root_name(topic: str, namespace: str) -> str:
    """``topic`` of a bag recorded in ``namespace`` renamed as in the root namespace, if it is a
    contract topic (``/rig2/joint_states`` → ``/joint_states``); other topics unchanged."""
    name = contract_name(topic, namespace)
    return topic if name is None else contract.resolve(name)

def parse_topic(entry: str) -> TopicSpec:
    """A :class:`TopicSpec` from a ``topics`` parameter entry.

    Parameters
    ----------
    entry
        A contract topic name (``joint_states``, or as in the root namespace ``/joint_states``:
        either is recorded in the recorder's namespace), or ``/name:pkg/msg/Type`` for any other
        topic (recorded stamped with the latest plant time, or with the header stamp if the
        type's first field is a Header: say so with ``/name:pkg/msg/Type:header``); a name
        without a leading ``/`` resolves in the recorder's namespace.

    Returns
    -------
    TopicSpec

    Raises
    ------
    ValueError
        Unknown topic without a type, or a malformed entry.
    """
    parts = entry.strip().split(":")
    given = parts[0].strip()
    relative = not given.startswith("/")
    name = "/" + given.lstrip("/")
    if len(name) < 2 or "//" in given or name.endswith("/"):
        raise ValueError(f"topic {entry!r}: not a topic name, e.g. {contract.JOINT_STATES} or {JOINT_STATES.name}")
    if len(parts) == 1:
        if name not in CONTRACT_BY_NAME:
            raise ValueError(f"topic {name!r} is not a contract topic ({', '.join(CONTRACT_BY_NAME)}); "
                             f"name its type as '{name}:pkg/msg/Type'")
        return CONTRACT_BY_NAME[name]
    msgtype = parts[1].strip()
    if msgtype.count("/") != 2 or "/msg/" not in msgtype:
        raise ValueError(f"topic {entry!r}: type must look like pkg/msg/Type, got {msgtype!r}")
    if name in CONTRACT_BY_NAME:
        if CONTRACT_BY_NAME[name].msgtype != msgtype:
            raise ValueError(f"topic {name!r} has type {CONTRACT_BY_NAME[name].msgtype} in the contract, "
                             f"not {msgtype}")
        return CONTRACT_BY_NAME[name]
    if len(parts) == 2:
        return TopicSpec(name, msgtype, namespaced=relative)
    if len(parts) == 3 and parts[2].strip() == "header":
        return TopicSpec(name, msgtype, StampSource.HEADER, namespaced=relative)
    raise ValueError(f"topic {entry!r}: expected /name, /name:pkg/msg/Type or /name:pkg/msg/Type:header")


def parse_topics(entries: list[str] | tuple[str, ...]) -> tuple[TopicSpec, ...]:
    """:func:`parse_topic` for each entry; an empty list means :data:`DEFAULT_TOPICS`.

    Raises
    ------
    ValueError
        A malformed entry, or a topic named twice.
    """
    if not entries:
        return DEFAULT_TOPICS
    specs = tuple(parse_topic(entry) for entry in entries)
    names = [spec.name for spec in specs]
    duplicated = sorted({name for name in names if names.count(name) > 1})
    if duplicated:
        raise ValueError(f"topics named more than once: {duplicated}")
    return specs
