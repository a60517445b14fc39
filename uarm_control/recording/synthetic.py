"""CDR messages of the contract's types built with rosbags' Jazzy typestore (no ROS needed).

For synthetic bags (tests, benchmarks). Not ``rclpy.serialization.serialize_message``: measured
here, it returns a buffer 4 bytes longer than the wire message, with uninitialized padding,
which rosbags rejects ("CDR message size mismatch"); messages taken from a subscription are exact.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from rosbags.typesys import Stores, get_typestore

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_T = TYPESTORE.types


def _time(stamp_ns: int):
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return _T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def serialize(msg: object, msgtype: str) -> bytes:
    return bytes(TYPESTORE.serialize_cdr(msg, msgtype))


def joint_state(stamp_ns: int, names: Sequence[str], position: Sequence[float],
                velocity: Sequence[float] | None = None, effort: Sequence[float] | None = None,
                frame_id: str = "") -> bytes:
    n = len(position)
    msg = _T["sensor_msgs/msg/JointState"](
        header=_T["std_msgs/msg/Header"](stamp=_time(stamp_ns), frame_id=frame_id), name=list(names),
        position=np.asarray(position, dtype=float),
        velocity=np.asarray(velocity if velocity is not None else [0.0] * n, dtype=float),
        effort=np.asarray(effort if effort is not None else [], dtype=float))
    return serialize(msg, "sensor_msgs/msg/JointState")


def phase(value: int) -> bytes:
    return serialize(_T["std_msgs/msg/UInt8"](data=value), "std_msgs/msg/UInt8")


def float_array(values: Sequence[float], label: str | None = None) -> bytes:
    dims = [] if label is None else [_T["std_msgs/msg/MultiArrayDimension"](label=label, size=len(values),
                                                                          stride=len(values))]
    msg = _T["std_msgs/msg/Float64MultiArray"](layout=_T["std_msgs/msg/MultiArrayLayout"](dim=dims, data_offset=0),
                                               data=np.asarray(values, dtype=float))
    return serialize(msg, "std_msgs/msg/Float64MultiArray")


def clock(stamp_ns: int) -> bytes:
    return serialize(_T["rosgraph_msgs/msg/Clock"](clock=_time(stamp_ns)), "rosgraph_msgs/msg/Clock")
