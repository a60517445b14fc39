"""The topics the recorder knows: the contract's (``shared/INTERFACES.md``) and user-named ones.

Pure data, no rclpy: names and types come from :mod:`uarm_control.contract`.
"""
from __future__ import annotations

from dataclasses import dataclass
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
        Topic name, e.g. ``/joint_states``.
    msgtype
        ROS 2 type name, e.g. ``sensor_msgs/msg/JointState``.
    stamp
        Where its plant time comes from.
    latched
        Published transient-local (subscribe the same way to get the last value).
    plant_clock
        Its stamps *define* plant time (the plant's own topics): they advance the
        "latest plant time" that stamps headerless messages.
    """

    name: str
    msgtype: str
    stamp: StampSource = StampSource.LATEST
    latched: bool = False
    plant_clock: bool = False


def _contract_topic(name: str, stamp: StampSource = StampSource.LATEST, **flags: bool) -> TopicSpec:
    return TopicSpec(name, contract.TOPIC_TYPES[name], stamp, **flags)


JOINT_STATES = _contract_topic(contract.JOINT_STATES, StampSource.HEADER, plant_clock=True)
COMMANDS = _contract_topic(contract.COMMANDS)
DISTURBANCE = _contract_topic(contract.DISTURBANCE, StampSource.LABEL)
REFERENCE = _contract_topic(contract.REFERENCE, StampSource.HEADER)
PHASE = _contract_topic(contract.PHASE, latched=True)
CLOCK = _contract_topic(contract.CLOCK, StampSource.HEADER, plant_clock=True)

#: Every topic of the contract, in the order the recorder subscribes them.
CONTRACT_TOPICS: tuple[TopicSpec, ...] = (JOINT_STATES, COMMANDS, DISTURBANCE, REFERENCE, PHASE, CLOCK)
CONTRACT_BY_NAME: dict[str, TopicSpec] = {spec.name: spec for spec in CONTRACT_TOPICS}

def parse_topic(entry: str) -> TopicSpec:
    """A :class:`TopicSpec` from a ``topics`` parameter entry.

    Parameters
    ----------
    entry
        A contract topic name (``/joint_states``), or ``/name:pkg/msg/Type`` for any other
        topic (recorded stamped with the latest plant time, or with the header stamp if the
        type's first field is a Header: say so with ``/name:pkg/msg/Type:header``).

    Returns
    -------
    TopicSpec

    Raises
    ------
    ValueError
        Unknown topic without a type, or a malformed entry.
    """
    parts = entry.strip().split(":")
    name = parts[0].strip()
    if not name.startswith("/") or len(name) < 2:
        raise ValueError(f"topic {entry!r}: a topic name must be absolute, e.g. {contract.JOINT_STATES}")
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
        return TopicSpec(name, msgtype)
    if len(parts) == 3 and parts[2].strip() == "header":
        return TopicSpec(name, msgtype, StampSource.HEADER)
    raise ValueError(f"topic {entry!r}: expected /name, /name:pkg/msg/Type or /name:pkg/msg/Type:header")


def parse_topics(entries: list[str] | tuple[str, ...]) -> tuple[TopicSpec, ...]:
    """:func:`parse_topic` for each entry; an empty list means every contract topic.

    Raises
    ------
    ValueError
        A malformed entry, or a topic named twice.
    """
    if not entries:
        return CONTRACT_TOPICS
    specs = tuple(parse_topic(entry) for entry in entries)
    names = [spec.name for spec in specs]
    duplicated = sorted({name for name in names if names.count(name) > 1})
    if duplicated:
        raise ValueError(f"topics named more than once: {duplicated}")
    return specs
