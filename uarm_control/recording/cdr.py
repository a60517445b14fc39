"""The few fields the recorder stamps messages by, read straight from their CDR bytes.

The CDR layout itself is :mod:`uarm_control.wire`'s; this module adds what the recorder
insists on: a leading stamp must be a valid time (``sec`` ≥ 0, ``nanosec`` < 1e9), and a label
that starts with the stamp prefix must carry a non-negative integer (otherwise the message is
stamped with the latest plant time and counted, ``docs/recording.md``).
"""
from __future__ import annotations

from ..wire import MalformedMessage, leading_time, multiarray_first_label

__all__ = ["MalformedMessage", "leading_time_ns", "multiarray_first_label", "label_stamp_ns"]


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
