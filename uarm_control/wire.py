"""Serialized (CDR) messages of the hot path, written and read with :mod:`struct` (no rclpy).

The lockstep exchange publishes five messages a period; building a Python message object and
having rclpy convert it costs more than the DDS hop itself (``docs/performance.md``). The nodes
therefore publish and take these types as serialized bytes (``Publisher.publish(bytes)``,
``create_subscription(..., raw=True)``):

- ``sensor_msgs/msg/JointState`` (``/joint_states``, ``/uarm/controller/reference``),
- ``std_msgs/msg/Float64MultiArray`` (``/effort_controller/commands``, ``/uarm/disturbance``;
  the answered plant stamp in ``layout.dim[0].label``, :func:`uarm_control.contract.array_stamp_label`),
- ``rosgraph_msgs/msg/Clock`` (``/clock``).

The bytes are ordinary ROS 2 messages: any client reads them as message objects and nothing
about the contract changes. Layout (OMG CDR, XCDR version 1, what ROS 2 Jazzy's rmw
implementations use): a 4-byte encapsulation header (``00 01 00 00`` little endian, ``00 00``
big endian) followed by the fields, each aligned to its own size (at most 8) relative to the end
of that header; a string is a ``uint32`` length that counts its terminating NUL, the bytes and
the NUL; a sequence is a ``uint32`` count and the elements. Padding is written as zeros.

Writers (:class:`JointStateWriter`, :class:`ArrayWriter`, :func:`clock_bytes`) pre-compile one
:class:`struct.Struct` for their fixed layout (names, lengths, label length), so a message is one
``pack`` call. Readers (:func:`read_joint_state`, :func:`read_float64_array`,
:func:`leading_time_ns`, :func:`multiarray_first_label`) parse any valid layout of these types
in either byte order (other name lengths, empty fields, no layout dimension, a ``frame_id``, the
trailing bytes rmw may append); anything else raises :class:`MalformedMessage` (never another
exception), and an encapsulation they do not read (e.g. XCDR2) :class:`UnsupportedEncoding`, on
which a node falls back to rclpy's own deserializer. Validation of the *content* (lengths against
the joints, finiteness, limits) stays with the nodes and :mod:`uarm_control.sim.lockstep`.
"""
from __future__ import annotations

import struct
from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

from .contract import ARRAY_STAMP_PREFIX, parse_array_stamp_label
from .errors import UarmError

__all__ = ["MalformedMessage", "UnsupportedEncoding", "JointStateData", "ArrayData",
           "JointStateWriter", "ArrayWriter", "clock_bytes", "read_joint_state", "read_float64_array",
           "leading_time", "leading_time_ns", "multiarray_first_label", "read_uint8"]

#: The encapsulation header of little-endian plain CDR, the one the writers produce.
CDR_LE = b"\x00\x01\x00\x00"
_HEADER = 4
_NS = 1_000_000_000
#: A longer string (frame_id, joint name, label) is taken as corruption, not data.
MAX_STRING = 1 << 16


class MalformedMessage(UarmError, ValueError):
    """The bytes are not a CDR message of the expected type."""


class UnsupportedEncoding(MalformedMessage):
    """A valid-looking encapsulation these readers do not parse (the caller may fall back)."""


class JointStateData(NamedTuple):
    """A ``sensor_msgs/JointState`` as read from bytes; the field names are the message's."""

    stamp_ns: int
    """``header.stamp`` as integer nanoseconds (``sec * 1e9 + nanosec``)."""
    frame_id: str
    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


class ArrayData(NamedTuple):
    """A ``std_msgs/Float64MultiArray`` as read from bytes."""

    dims: tuple[tuple[str, int, int], ...]
    """``layout.dim`` as ``(label, size, stride)`` triples."""
    data_offset: int
    data: tuple[float, ...]

    @property
    def stamp_ns(self) -> int | None:
        """The plant stamp the array answers (``stamp_ns=<ns>`` in ``dim[0].label``), else ``None``."""
        return parse_array_stamp_label(self.dims[0][0]) if self.dims else None


# -- writing ---------------------------------------------------------------------------------------
def _pad(offset: int, size: int) -> int:
    """Padding bytes before a field of alignment ``size`` at absolute ``offset``."""
    return -(offset - _HEADER) % size


def _cdr_string(text: str, offset: int) -> bytes:
    """A CDR string at absolute ``offset`` (4-aligned), with the padding that follows it to 4."""
    raw = text.encode("utf-8") + b"\x00"
    body = struct.pack("<I", len(raw)) + raw
    return body + b"\x00" * _pad(offset + len(body), 4)


class JointStateWriter:
    """Serialized ``sensor_msgs/JointState`` messages of fixed names and field lengths.

    Parameters
    ----------
    names
        ``name``, in order.
    frame_id
        ``header.frame_id``.
    lengths
        Lengths of ``position``, ``velocity``, ``effort`` (default: one per name each).

    Examples
    --------
    >>> writer = JointStateWriter(["joint1", "joint2"])
    >>> data = writer.pack(1_500_000, [0.1, 0.2], [0.0, 0.0], [1.0, -1.0])
    """

    def __init__(self, names: Sequence[str], frame_id: str = "",
                 lengths: tuple[int, int, int] | None = None) -> None:
        self.names = tuple(names)
        self.frame_id = frame_id
        self.lengths = tuple(lengths) if lengths is not None else (len(self.names),) * 3
        offset = _HEADER + 8                            # after the stamp
        middle = _cdr_string(frame_id, offset)
        offset += len(middle)
        middle += struct.pack("<I", len(self.names))
        offset += 4
        for name in self.names:
            piece = _cdr_string(name, offset)
            middle += piece
            offset += len(piece)
        fmt = [f"<4siI{len(middle)}s"]
        for count in self.lengths:
            offset += 4                                 # the count (4-aligned here)
            pad = _pad(offset, 8) if count else 0
            fmt.append(f"I{pad}x{count}d")
            offset += pad + 8 * count
        self._struct = struct.Struct("".join(fmt))
        self._middle = middle
        #: Size of every message this writer makes (bytes).
        self.size = self._struct.size

    def pack(self, stamp_ns: int, position: Sequence[float], velocity: Sequence[float],
             effort: Sequence[float]) -> bytes:
        """The serialized message; ``stamp_ns`` ≥ 0 (integer nanoseconds).

        Raises
        ------
        struct.error
            A field of another length than the writer's, or a stamp beyond ``int32`` seconds.
        """
        sec, nanosec = divmod(stamp_ns, _NS)
        np_, nv, ne = self.lengths
        if len(position) != np_ or len(velocity) != nv or len(effort) != ne:
            raise struct.error(f"field lengths {len(position)}, {len(velocity)}, {len(effort)} "
                               f"differ from the writer's {self.lengths}")
        return self._struct.pack(CDR_LE, sec, nanosec, self._middle, np_, *position, nv, *velocity, ne, *effort)


@lru_cache(maxsize=64)
def _array_struct(label_bytes: int, count: int) -> struct.Struct:
    """The layout of a one-dimension Float64MultiArray whose label has ``label_bytes`` bytes
    (NUL included, 0: no dimension) and ``count`` doubles."""
    if label_bytes:
        offset = _HEADER + 8 + label_bytes
        pad = _pad(offset, 4)
        offset += pad + 16                              # size, stride, data_offset, count
        head = f"<4sII{label_bytes}s{pad}xIIII"
    else:
        offset = _HEADER + 12                           # no dim, data_offset, count
        head = "<4sIII"
    pad = _pad(offset, 8) if count else 0
    return struct.Struct(f"{head}{pad}x{count}d")


class ArrayWriter:
    """Serialized ``std_msgs/Float64MultiArray`` messages of ``count`` values, stamped or not.

    A stamped array has one layout dimension whose label says which plant state it answers
    (:func:`uarm_control.contract.array_stamp_label`) and whose size and stride are ``count``;
    an unstamped one has no dimension. ``data_offset`` is 0.
    """

    def __init__(self, count: int) -> None:
        self.count = int(count)
        self._prefix = ARRAY_STAMP_PREFIX.encode("ascii")

    def pack(self, values: Sequence[float], stamp_ns: int | None = None) -> bytes:
        """The serialized message of ``values`` (``count`` of them), answering ``stamp_ns``.

        Raises
        ------
        struct.error
            ``values`` is not ``count`` long.
        """
        n = self.count
        if len(values) != n:
            raise struct.error(f"{len(values)} values for an array of {n}")
        if stamp_ns is None:
            return _array_struct(0, n).pack(CDR_LE, 0, 0, n, *values)
        label = self._prefix + b"%d\x00" % stamp_ns
        return _array_struct(len(label), n).pack(CDR_LE, 1, len(label), label, n, n, 0, n, *values)


_CLOCK = struct.Struct("<4siI")


def clock_bytes(stamp_ns: int) -> bytes:
    """A serialized ``rosgraph_msgs/Clock`` holding ``stamp_ns`` (integer nanoseconds ≥ 0)."""
    sec, nanosec = divmod(stamp_ns, _NS)
    return _CLOCK.pack(CDR_LE, sec, nanosec)


# -- reading ----------------------------------------------------------------------------------------
class _Order(NamedTuple):
    """The unpackers of one byte order."""

    little: bool
    u32: struct.Struct
    u32x2: struct.Struct
    time: struct.Struct


_ORDERS = {True: _Order(True, struct.Struct("<I"), struct.Struct("<II"), struct.Struct("<iI")),
           False: _Order(False, struct.Struct(">I"), struct.Struct(">II"), struct.Struct(">iI"))}


@lru_cache(maxsize=256)
def _doubles(count: int, little: bool) -> struct.Struct:
    return struct.Struct(f"{'<' if little else '>'}{count}d")


def _order(data: bytes | memoryview) -> _Order:
    """The byte order of plain CDR; raises for anything else."""
    if len(data) < _HEADER:
        raise MalformedMessage(f"{len(data)} bytes: shorter than the CDR encapsulation header")
    kind = data[1]
    if data[0] == 0 and kind in (0, 1):
        return _ORDERS[kind == 1]
    if data[0] == 0 and (kind in (2, 3) or 6 <= kind <= 11):  # parameter-list CDR, XCDR2: not read here
        raise UnsupportedEncoding(f"CDR encapsulation {bytes(data[:2]).hex()} is not plain CDR")
    raise MalformedMessage(f"unknown CDR encapsulation {bytes(data[:2]).hex()}")


# Field readers: each takes the position of the field (absolute, before its alignment) and
# returns the value and the position after it. A read past the end raises struct.error.
def _u32(data: bytes | memoryview, pos: int, order: _Order) -> tuple[int, int]:
    pos += -pos % 4  # the header is 4 bytes: 4-alignment relative to it is absolute
    return order.u32.unpack_from(data, pos)[0], pos + 4


def _string(data: bytes | memoryview, pos: int, order: _Order) -> tuple[str, int]:
    length, pos = _u32(data, pos, order)
    if length == 0:  # not what a ROS writer produces, but unambiguous
        return "", pos
    if length > MAX_STRING or pos + length > len(data):
        raise MalformedMessage(f"a string of {length} bytes at byte {pos} does not fit the message")
    raw = bytes(data[pos:pos + length])
    if raw[-1] != 0:
        raise MalformedMessage("string is not NUL-terminated")
    try:
        return raw[:-1].decode("utf-8"), pos + length
    except UnicodeDecodeError as error:
        raise MalformedMessage(f"string is not UTF-8: {error}") from None


def _doubles_at(data: bytes | memoryview, pos: int, order: _Order) -> tuple[tuple[float, ...], int]:
    count, pos = _u32(data, pos, order)
    if count == 0:  # an empty sequence is its count alone
        return (), pos
    pos += (_HEADER - pos) % 8
    if pos + 8 * count > len(data):
        raise MalformedMessage(f"{count} doubles at byte {pos} do not fit the message")
    return _doubles(count, order.little).unpack_from(data, pos), pos + 8 * count


def _guarded(read):
    """Turn the field readers' struct.error (truncated bytes) into MalformedMessage."""
    def reader(data):
        try:
            return read(data)
        except struct.error as error:
            raise MalformedMessage(f"message ends too early ({len(data)} bytes): {error}") from None
    reader.__name__, reader.__qualname__, reader.__doc__ = read.__name__, read.__qualname__, read.__doc__
    return reader


class _StateLayout(NamedTuple):
    """A JointState layout seen before: the bytes from ``frame_id`` to the first double field's
    count, and one unpacker of everything after them (three counts and the values)."""

    names_end: int
    names_bytes: bytes
    frame_id: str
    names: tuple[str, ...]
    tail: struct.Struct
    counts: tuple[int, int, int]


#: Layouts by (message length, byte order): a message of a known layout is one comparison and
#: one unpack. Bounded (cleared when full), so junk of many layouts cannot grow it.
_STATE_LAYOUTS: dict[tuple[int, bool], _StateLayout] = {}
_MAX_LAYOUTS = 32


@_guarded
def read_joint_state(data: bytes | memoryview) -> JointStateData:
    """Parse a serialized ``sensor_msgs/JointState`` (any valid layout, either byte order).

    Raises
    ------
    UnsupportedEncoding
        Not plain CDR (e.g. XCDR2): parse it another way.
    MalformedMessage
        Not a JointState: truncated, a length beyond the message, a string without NUL or
        not UTF-8. Trailing bytes after the last field are ignored (rmw may append some).
    """
    order = _order(data)
    sec, nanosec = order.time.unpack_from(data, _HEADER)
    key = (len(data), order.little)
    layout = _STATE_LAYOUTS.get(key)
    if layout is not None and data[12:layout.names_end] == layout.names_bytes:
        values = layout.tail.unpack_from(data, layout.names_end)
        np_, nv, ne = layout.counts
        if values[0] == np_ and values[np_ + 1] == nv and values[np_ + nv + 2] == ne:
            return JointStateData(sec * _NS + nanosec, layout.frame_id, layout.names, values[1:np_ + 1],
                                  values[np_ + 2:np_ + nv + 2], values[np_ + nv + 3:])
    frame_id, pos = _string(data, 12, order)
    count, pos = _u32(data, pos, order)
    if 4 * count > len(data) - pos:  # every string takes at least 4 bytes
        raise MalformedMessage(f"{count} names do not fit the message")
    names = []
    for _ in range(count):
        name, pos = _string(data, pos, order)
        names.append(name)
    names_end = pos + (-pos % 4)
    position, pos = _doubles_at(data, pos, order)
    velocity, pos = _doubles_at(data, pos, order)
    effort, pos = _doubles_at(data, pos, order)
    state = JointStateData(sec * _NS + nanosec, frame_id, tuple(names), position, velocity, effort)
    if len(_STATE_LAYOUTS) >= _MAX_LAYOUTS:
        _STATE_LAYOUTS.clear()
    _STATE_LAYOUTS[key] = _StateLayout(names_end, bytes(data[12:names_end]), frame_id, state.name,
                                       _state_tail(names_end, len(position), len(velocity), len(effort),
                                                   order.little), (len(position), len(velocity), len(effort)))
    return state


def _state_tail(offset: int, *counts_and_order) -> struct.Struct:
    """The unpacker of a JointState's three double sequences of ``counts`` from ``offset``."""
    *counts, little = counts_and_order
    fmt = ["<" if little else ">"]
    for count in counts:
        offset += 4
        pad = (_HEADER - offset) % 8 if count else 0
        fmt.append(f"I{pad}x{count}d")
        offset += pad + 8 * count
    return struct.Struct("".join(fmt))


@_guarded
def read_float64_array(data: bytes | memoryview) -> ArrayData:
    """Parse a serialized ``std_msgs/Float64MultiArray`` (any valid layout, either byte order).

    Raises
    ------
    UnsupportedEncoding, MalformedMessage
        As :func:`read_joint_state`.
    """
    order = _order(data)
    count, pos = _u32(data, _HEADER, order)
    if 12 * count > len(data) - pos:  # a dimension takes at least 12 bytes
        raise MalformedMessage(f"{count} layout dimensions do not fit the message")
    dims = []
    for _ in range(count):
        label, pos = _string(data, pos, order)
        pos += -pos % 4
        size, stride = order.u32x2.unpack_from(data, pos)
        dims.append((label, size, stride))
        pos += 8
    offset, pos = _u32(data, pos, order)
    values, _ = _doubles_at(data, pos, order)
    return ArrayData(tuple(dims), offset, values)


@_guarded
def leading_time(data: bytes | memoryview) -> tuple[int, int]:
    """``(sec, nanosec)`` of the ``builtin_interfaces/Time`` a message starts with: the header
    stamp of any message whose first field is a ``std_msgs/Header`` (``JointState``), or
    ``Clock``'s clock.

    Raises
    ------
    UnsupportedEncoding, MalformedMessage
        Not plain CDR, or too short.
    """
    return _order(data).time.unpack_from(data, _HEADER)


def leading_time_ns(data: bytes | memoryview) -> int:
    """:func:`leading_time` as integer nanoseconds (``sec * 1e9 + nanosec``)."""
    sec, nanosec = leading_time(data)
    return sec * _NS + nanosec


@_guarded
def multiarray_first_label(data: bytes | memoryview) -> str | None:
    """``layout.dim[0].label`` of a serialized ``std_msgs/*MultiArray``, ``None`` if it has no
    dimension (reads no further than that label).

    Raises
    ------
    UnsupportedEncoding, MalformedMessage
        Not plain CDR, or the bytes end inside the layout or the label is not a NUL-terminated
        UTF-8 string.
    """
    order = _order(data)
    count, pos = _u32(data, _HEADER, order)
    return _string(data, pos, order)[0] if count else None


@_guarded
def read_uint8(data: bytes | memoryview) -> int:
    """The value of a serialized ``std_msgs/UInt8`` (the controller's phase).

    Raises
    ------
    UnsupportedEncoding, MalformedMessage
        Not plain CDR, or no byte after the header.
    """
    _order(data)
    if len(data) <= _HEADER:
        raise MalformedMessage(f"{len(data)} bytes: no UInt8 after the CDR header")
    return int(data[_HEADER])
