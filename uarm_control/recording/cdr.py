"""The few fields the recorder stamps messages by, read straight from their CDR bytes.

The CDR layout itself is :mod:`uarm_control.wire`'s; this module adds what the recorder
insists on: a leading stamp must be a valid time (``sec`` ≥ 0, ``nanosec`` < 1e9), and a label
that starts with the stamp prefix must carry a non-negative integer (otherwise the message is
stamped with the latest plant time and counted, ``docs/recording.md``).
"""
from __future__ import annotations

from .. import contract
from ..wire import MalformedMessage, leading_time, multiarray_first_label, read_uint8

__all__ = ["MalformedMessage", "leading_time_ns", "multiarray_first_label", "label_stamp_ns", "MARKED_TOPICS",
           "message_mark"]


def leading_time_ns(data: bytes | memoryview) -> int:
    """Nanoseconds of the ``builtin_interfaces/Time`` a message starts with (the header stamp of a
    ``sensor_msgs/JointState``, the clock of ``rosgraph_msgs/Clock``).

    Raises
    ------
    MalformedMessage
        Too short, unknown encapsulation, negative time or ``nanosec`` ≥ 1e9.
    """
    sec, nanosec = leading_time(data)
    if sec < 0 or nanosec >= 1_000_000_000:
        raise MalformedMessage(f"invalid time stamp sec={sec} nanosec={nanosec}")
    return sec * 1_000_000_000 + nanosec


def label_stamp_ns(data: bytes | memoryview, prefix: str) -> int | None:
    """The stamp in a MultiArray's ``layout.dim[0].label = "<prefix><ns>"``, else ``None``.

    Raises
    ------
    MalformedMessage
        The label has the prefix but no non-negative integer after it, or the bytes are
        not a MultiArray.
    """
    label = multiarray_first_label(data)
    if label is None or not label.startswith(prefix):
        return None
    text = label[len(prefix):]
    if not (text.isascii() and text.isdigit()):
        raise MalformedMessage(f"stamp label {label!r} has no non-negative integer after {prefix!r}")
    return int(text)


#: The contract topics whose messages :func:`message_mark` identifies.
MARKED_TOPICS = frozenset({contract.JOINT_STATES, contract.CLOCK, contract.REFERENCE, contract.COMMANDS,
                           contract.DISTURBANCE, contract.PHASE})


def message_mark(topic: str, data: bytes | memoryview) -> int | None:
    """What tells a run's last message on ``topic`` from the ones before it: the plant stamp it
    carries (states, clock, references) or answers (the stamp label of commands and disturbances),
    the phase value (``/uarm/controller/phase``); ``None`` for another topic or an unreadable message.

    A publisher that remembers the mark of what it sent last lets a harness wait until a recorder
    has taken exactly that (``harness.inprocess``), whatever the delivery's latency.
    """
    try:
        if topic in (contract.JOINT_STATES, contract.CLOCK, contract.REFERENCE):
            return leading_time_ns(data)
        if topic in (contract.COMMANDS, contract.DISTURBANCE):
            return label_stamp_ns(data, contract.ARRAY_STAMP_PREFIX)
        if topic == contract.PHASE:
            return read_uint8(data)
    except MalformedMessage:
        return None
    return None
