"""The hot path's CDR codec (uarm_control/wire.py) against two independent serializers.

Oracles: rosbags' pure-Python CDR serializer (zero padding, exact length), for byte-identical
output and big-endian input; rclpy's own ``serialize_message`` / ``deserialize_message`` (Fast
CDR through rmw), for what any ROS client reads from our bytes and writes for us to read.
rclpy's serializer cannot be compared byte for byte: it leaves alignment padding uninitialized
and returns its size estimate, so its bytes end in a few bytes of garbage too; the readers must
take exactly those bytes. Seeded random cases (odd name lengths, empty fields, every padding).
"""
from __future__ import annotations

import math
import random
import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from uarm_control.contract import ARRAY_STAMP_PREFIX, array_stamp_label
from uarm_control.nodes.common import array_from_bytes, joint_state_from_bytes, ns_from_stamp, stamp_from_ns
from uarm_control.wire import (
    ArrayWriter,
    JointStateWriter,
    MalformedMessage,
    UnsupportedEncoding,
    clock_bytes,
    leading_time_ns,
    multiarray_first_label,
    read_float64_array,
    read_joint_state,
)

STORE = get_typestore(Stores.ROS2_JAZZY)
JS_TYPE, ARRAY_TYPE, CLOCK_TYPE = ("sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray",
                                   "rosgraph_msgs/msg/Clock")
CASES = 300
ALPHABET = "abcxyz_019" + "é雪"  # multi-byte UTF-8 too: lengths are in bytes


def _text(rng: random.Random, longest: int = 9) -> str:
    return "".join(rng.choice(ALPHABET) for _ in range(rng.randint(0, longest)))


def _values(rng: random.Random, n: int) -> list[float]:
    special = [0.0, -0.0, 1e-310, -1e308, math.pi, 7.0]
    return [rng.choice(special) if rng.random() < 0.2 else rng.uniform(-1e3, 1e3) for _ in range(n)]


def _stamp(rng: random.Random) -> int:
    return rng.choice([0, 999_999_999, 1_000_000_000, rng.randrange(2**31 - 1) * 10**9 + rng.randrange(10**9),
                       rng.randrange(10**13)])


def _same_floats(a, b) -> bool:
    return struct.pack(f"<{len(a)}d", *a) == struct.pack(f"<{len(b)}d", *b)


def _rosbags_joint_state(stamp_ns, frame_id, names, position, velocity, effort, little=True) -> bytes:
    sec, nanosec = divmod(stamp_ns, 10**9)
    types = STORE.types
    msg = types[JS_TYPE](header=types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](
        sec=sec, nanosec=nanosec), frame_id=frame_id), name=list(names), position=np.array(position, dtype=float),
        velocity=np.array(velocity, dtype=float), effort=np.array(effort, dtype=float))
    return bytes(STORE.serialize_cdr(msg, JS_TYPE, little_endian=little))


def _rosbags_array(dims, data_offset, data, little=True) -> bytes:
    types = STORE.types
    dim = types["std_msgs/msg/MultiArrayDimension"]
    msg = types[ARRAY_TYPE](layout=types["std_msgs/msg/MultiArrayLayout"](
        dim=[dim(label=label, size=size, stride=stride) for label, size, stride in dims], data_offset=data_offset),
        data=np.array(data, dtype=float))
    return bytes(STORE.serialize_cdr(msg, ARRAY_TYPE, little_endian=little))


def _random_joint_state(rng: random.Random) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp_from_ns(_stamp(rng))
    msg.header.frame_id = _text(rng, 12)
    msg.name = [_text(rng) for _ in range(rng.randint(0, 5))]
    msg.position, msg.velocity, msg.effort = (_values(rng, rng.randint(0, 6)) for _ in range(3))
    return msg


def _random_array(rng: random.Random) -> Float64MultiArray:
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=_text(rng, 20), size=rng.randrange(2**32), stride=rng.randrange(2**32))
                      for _ in range(rng.randint(0, 3))]
    msg.layout.data_offset = rng.randrange(2**32)
    msg.data = _values(rng, rng.randint(0, 9))
    return msg


# -- writers: byte-identical to rosbags, read back by rclpy ----------------------------------------
def test_joint_state_writer_matches_both_serializers():
    rng = random.Random(11)
    for _ in range(CASES):
        names = [_text(rng) for _ in range(rng.randint(0, 5))]
        frame_id = _text(rng, 12) if rng.random() < 0.5 else ""
        lengths = tuple(rng.choice([len(names), 0, rng.randint(0, 6)]) for _ in range(3))
        writer = JointStateWriter(names, frame_id, lengths)
        for _ in range(3):  # the same writer, patched with new values
            stamp = _stamp(rng)
            fields = [_values(rng, n) for n in lengths]
            data = writer.pack(stamp, *fields)
            assert data == _rosbags_joint_state(stamp, frame_id, names, *fields)
            assert len(data) == writer.size
            msg = deserialize_message(data, JointState)
            assert ns_from_stamp(msg.header.stamp) == stamp and msg.header.frame_id == frame_id
            assert list(msg.name) == names
            for got, want in zip((msg.position, msg.velocity, msg.effort), fields):
                assert _same_floats(got, want)


def test_array_writer_matches_both_serializers_stamped_or_not():
    rng = random.Random(12)
    for _ in range(CASES):
        n = rng.randint(0, 9)
        writer = ArrayWriter(n)
        stamp = None if rng.random() < 0.3 else _stamp(rng)
        values = _values(rng, n)
        data = writer.pack(values, stamp)
        dims = [] if stamp is None else [(array_stamp_label(stamp), n, n)]
        assert data == _rosbags_array(dims, 0, values)
        msg = deserialize_message(data, Float64MultiArray)
        assert _same_floats(msg.data, values) and msg.layout.data_offset == 0
        assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == dims
    # every label length modulo 4 (the padding after it), with stamps of 1 to 19 digits
    for digits in range(1, 20):
        stamp = int("9" * digits)
        data = ArrayWriter(3).pack([1.0, 2.0, 3.0], stamp)
        assert data == _rosbags_array([(array_stamp_label(stamp), 3, 3)], 0, [1.0, 2.0, 3.0])


def test_clock_bytes_match_both_serializers():
    rng = random.Random(13)
    for _ in range(CASES):
        stamp = _stamp(rng)
        data = clock_bytes(stamp)
        sec, nanosec = divmod(stamp, 10**9)
        types = STORE.types
        want = types[CLOCK_TYPE](clock=types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec))
        assert data == bytes(STORE.serialize_cdr(want, CLOCK_TYPE))
        assert ns_from_stamp(deserialize_message(data, Clock).clock) == stamp
        assert leading_time_ns(data) == stamp


def test_a_writer_refuses_fields_of_another_length():
    with pytest.raises(struct.error):
        JointStateWriter(["a", "b"]).pack(0, [1.0], [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(struct.error):
        ArrayWriter(3).pack([1.0, 2.0], 5)


# -- readers: whatever rclpy and rosbags write, either byte order ----------------------------------
def test_joint_state_reader_reads_what_rclpy_and_rosbags_write():
    rng = random.Random(21)
    for _ in range(CASES):
        msg = _random_joint_state(rng)
        want = (ns_from_stamp(msg.header.stamp), msg.header.frame_id, tuple(msg.name))
        fields = (list(msg.position), list(msg.velocity), list(msg.effort))
        for data in (serialize_message(msg),  # garbage padding and tail
                     _rosbags_joint_state(*want[:2], msg.name, *fields, little=False)):
            got = read_joint_state(data)
            assert (got.stamp_ns, got.frame_id, got.name) == want
            assert all(_same_floats(g, w) for g, w in zip((got.position, got.velocity, got.effort), fields))
        assert leading_time_ns(serialize_message(msg)) == want[0]


def test_a_known_layout_read_again_gives_the_new_values():
    """The reader remembers layouts; a message of the same length and names but other lengths
    per field, or other names of the same size, is still read as what it is."""
    rng = random.Random(24)
    names = ["joint1", "joint2", "joint3"]
    for lengths in [(3, 3, 3), (3, 2, 4), (3, 4, 2), (2, 3, 4), (3, 3, 3)]:
        for other in (names, ["joint9", "joint2", "joint3"]):
            for _ in range(3):
                stamp, fields = _stamp(rng), [_values(rng, n) for n in lengths]
                got = read_joint_state(_rosbags_joint_state(stamp, "", other, *fields))
                assert got.stamp_ns == stamp and got.name == tuple(other) and got.frame_id == ""
                assert all(_same_floats(g, w) for g, w in zip((got.position, got.velocity, got.effort), fields))
    writer = JointStateWriter(names)
    for _ in range(50):  # the plant's own messages, one layout
        stamp, fields = _stamp(rng), [_values(rng, 3) for _ in range(3)]
        got = read_joint_state(writer.pack(stamp, *fields))
        assert got == (stamp, "", tuple(names), *map(tuple, fields))


def test_array_reader_reads_what_rclpy_and_rosbags_write():
    rng = random.Random(22)
    for _ in range(CASES):
        msg = _random_array(rng)
        dims = tuple((d.label, d.size, d.stride) for d in msg.layout.dim)
        for data in (serialize_message(msg),
                     _rosbags_array(dims, msg.layout.data_offset, list(msg.data), little=False)):
            got = read_float64_array(data)
            assert got.dims == dims and got.data_offset == msg.layout.data_offset
            assert _same_floats(got.data, msg.data)
            assert multiarray_first_label(data) == (dims[0][0] if dims else None)


def test_the_answered_stamp_is_read_from_the_first_label_only():
    def stamp_of(labels):
        msg = Float64MultiArray(data=[1.0])
        msg.layout.dim = [MultiArrayDimension(label=label, size=1, stride=1) for label in labels]
        return read_float64_array(serialize_message(msg)).stamp_ns
    assert stamp_of([array_stamp_label(12_345)]) == 12_345
    assert stamp_of([]) is None
    assert stamp_of(["x", array_stamp_label(5)]) is None
    assert stamp_of([ARRAY_STAMP_PREFIX + "abc"]) is None  # as the contract's label parser says


def test_every_truncation_and_corruption_raises_malformed_message_only():
    rng = random.Random(23)
    for _ in range(60):
        js, array = _random_joint_state(rng), _random_array(rng)
        exact = [(_rosbags_joint_state(ns_from_stamp(js.header.stamp), js.header.frame_id, js.name,
                                       js.position, js.velocity, js.effort), read_joint_state),
                 (_rosbags_array([(d.label, d.size, d.stride) for d in array.layout.dim], array.layout.data_offset,
                                 array.data), read_float64_array)]
        for data, read in exact:
            for cut in range(len(data)):  # every field is required: any shorter prefix is malformed
                with pytest.raises(MalformedMessage):
                    read(data[:cut])
            for _ in range(40):  # flipped bytes: a value, or MalformedMessage, never another error
                corrupt = bytearray(data)
                for _ in range(rng.randint(1, 4)):
                    corrupt[rng.randrange(len(corrupt))] = rng.randrange(256)
                try:
                    read(bytes(corrupt))
                except MalformedMessage:
                    pass
    with pytest.raises(MalformedMessage):
        read_joint_state(b"\x00\x01\x00\x00" + struct.pack("<iII", 0, 0, 1) + struct.pack("<I", 2**31))
    with pytest.raises(MalformedMessage):  # a string without its NUL
        read_joint_state(b"\x00\x01\x00\x00" + struct.pack("<iII", 0, 0, 2) + b"ab\x00\x00" + bytes(12))
    with pytest.raises(MalformedMessage):
        read_float64_array(b"\x01\x01\x00\x00" + bytes(12))


def test_other_encapsulations_fall_back_to_rclpy():
    # XCDR2, plain, little endian: what rclpy reads too (doubles aligned to 4 there)
    label = (ARRAY_STAMP_PREFIX + "42").encode() + b"\x00"
    label_padded = label + b"\x00" * (-len(label) % 4)
    array = (b"\x00\x07\x00\x00" + struct.pack("<II", 1, len(label)) + label_padded
             + struct.pack("<IIII", 2, 2, 0, 2) + struct.pack("<2d", 0.5, -1.5))
    with pytest.raises(UnsupportedEncoding):
        read_float64_array(array)
    got = array_from_bytes(array)
    assert got.data == (0.5, -1.5) and got.stamp_ns == 42 and got.dims == ((ARRAY_STAMP_PREFIX + "42", 2, 2),)
    state = (b"\x00\x07\x00\x00" + struct.pack("<iII", 3, 7, 1) + b"\x00\x00\x00\x00" + struct.pack("<II", 1, 2)
             + b"a\x00\x00\x00" + struct.pack("<I", 1) + struct.pack("<d", 0.25) + struct.pack("<II", 0, 0))
    got = joint_state_from_bytes(state)
    assert got.stamp_ns == 3 * 10**9 + 7 and got.name == ("a",) and got.position == (0.25,)
    assert got.velocity == () and got.effort == ()
    with pytest.raises(MalformedMessage):  # and what rclpy cannot read either is malformed
        joint_state_from_bytes(b"\x00\x07\x00\x00\xff\xff")
