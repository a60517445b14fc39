"""Read one run from a bag: joint states, references and phase changes on the plant's time grid.

The grid is the deduplicated ``/joint_states`` stamps: a lockstep plant re-publishes a waiting
state with the same stamp (identical content), so repeated stamps collapse to one sample;
two *different* states with one stamp mean the bag holds more than one run (a ``/uarm/reset``
restarts the stamps) and are an error. A reference pairs with the joint state of the same
stamp. Phase changes are placed on the plant time of their bag entry.
"""
from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, cast

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from .. import wire
from ..contract import ARRAY_STAMP_PREFIX, REFERENCE_PHASE_PREFIX, RESET_SERVICE, Phase, parse_prefixed_int
from ..errors import UarmError
from ..recording.memory import MemoryBag
from ..recording.metadata import read_custom_data
from ..recording.topics import (
    CLOCK,
    COMMANDS,
    CONTRACT_BY_NAME,
    DISTURBANCE,
    JOINT_STATES,
    PHASE,
    REFERENCE,
    bag_namespace,
    root_name,
)
from ..recording.writer import STATE_KEY


class BagError(UarmError, ValueError):
    """A bag cannot be scored: missing topic, malformed or inconsistent data."""


@dataclass
class RunData:
    """One recorded run, on the joint-state time grid.

    Attributes
    ----------
    bag
        The bag path as given.
    joint_names
        ``/joint_states`` names, in model order.
    stamps_ns
        Sample stamps (plant time), strictly increasing, shape ``(N,)``.
    position, effort
        Measured position (rad) and applied motor torque (N·m), shape ``(N, n)``.
    reference
        Desired position (rad) where ``/uarm/controller/reference`` names the joint at that
        stamp, NaN elsewhere, shape ``(N, n)``.
    phases
        ``(plant time ns, phase)`` for every phase message, in time order.
    custom_data
        The bag's ``custom_data`` (``controller``, ``disturbance``, ...).
    unmatched_references
        Reference stamps with no joint state of the same stamp (ignored).
    velocity
        Measured velocity (rad/s), shape ``(N, n)`` (as the rig reports it).
    """

    bag: str
    joint_names: list[str]
    stamps_ns: np.ndarray
    position: np.ndarray
    effort: np.ndarray
    reference: np.ndarray
    phases: list[tuple[int, int]] = field(default_factory=list)
    custom_data: dict[str, str] = field(default_factory=dict)
    unmatched_references: int = 0
    velocity: np.ndarray | None = None
    clock_messages: int = 0
    """``/clock`` messages in the bag: a lockstep plant publishes them, a realtime one does not."""
    disturbance_torque: np.ndarray | None = None
    """The ``/uarm/disturbance`` answer (N·m per joint) for each sample's stamp, NaN where none
    was recorded, shape ``(N, n)``; ``None`` when the bag has no stamped disturbance messages."""
    command: np.ndarray | None = None
    """The ``/effort_controller/commands`` answer (N·m per joint) to each sample's state, likewise."""
    reference_phases: list[tuple[int, int]] = field(default_factory=list)
    """``(state stamp ns, phase)`` of every reference that says its phase (``frame_id`` ``phase=<n>``):
    exact in every mode, unlike the arrival of the unstamped phase messages."""

    @property
    def lockstep(self) -> bool:
        """Recorded from a lockstep plant (it has ``/clock``)."""
        return self.clock_messages > 0

    @property
    def controller(self) -> str | None:
        """``custom_data['controller']``, ``None`` if the bag has no label."""
        return self.custom_data.get("controller") or None

    @property
    def disturbance(self) -> str | None:
        """``custom_data['disturbance']``, ``None`` if the bag has no label."""
        return self.custom_data.get("disturbance") or None

    @property
    def recording_complete(self) -> bool:
        """False if the recorder was killed (the bag lacks its last split)."""
        return self.custom_data.get(STATE_KEY, "complete") == "complete"

    @property
    def run_finished(self) -> bool:
        """The bag shows the run reaching phase 3 (done) and never faulting (phase 255)."""
        seen = {phase for _, phase in self.phases} | {phase for _, phase in self.reference_phases}
        return Phase.DONE in seen and Phase.FAULT not in seen

    @property
    def complete(self) -> bool:
        """The recording was closed and the run finished: its scores are the whole experiment's."""
        return self.recording_complete and self.run_finished

    @property
    def time_s(self) -> np.ndarray:
        """Seconds since the first sample."""
        return (self.stamps_ns - self.stamps_ns[0]) * 1e-9


_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def _vector(values: Sequence[float], n: int, what: str, bag: str, stamp: int) -> np.ndarray:
    if len(values) != n:
        raise BagError(f"{bag}: {what} at stamp {stamp} ns has {len(values)} entries, expected {n}")
    if not all(map(math.isfinite, values)):  # on the floats, before any array is made (per sample)
        raise BagError(f"{bag}: {what} at stamp {stamp} ns has non-finite entries {[float(v) for v in values]}")
    return np.array(values, dtype=float)


def _optional_vector(values: Sequence[float], n: int, what: str, bag: str, stamp: int) -> np.ndarray:
    """:func:`_vector`, or NaNs where the message leaves the field empty (JointState allows it)."""
    return np.full(n, np.nan) if len(values) == 0 else _vector(values, n, what, bag, stamp)


#: The message types a run's bag holds, read by :mod:`uarm_control.wire`'s CDR readers (tested
#: against rosbags' deserializer, which reads plain CDR only as they do; load_run of a 50 000-step
#: seed-004 bag 7.0 → 3.4 s with the checks below, the same arrays to the bit):
#: ``(label of dim[0] or None, data)`` for the arrays, the value for UInt8.
_FAST_READERS = {
    "sensor_msgs/msg/JointState": wire.read_joint_state,
    "std_msgs/msg/Float64MultiArray": lambda data: _array(wire.read_float64_array(data)),
    "std_msgs/msg/UInt8": wire.read_uint8,
}


def _array(msg: wire.ArrayData) -> tuple[str | None, tuple[float, ...]]:
    return (msg.dims[0][0] if msg.dims else None), msg.data


def _check_types(bag: str, connections: Sequence[Any]) -> None:
    """Each topic read has the contract's type (else the readers would misread its bytes)."""
    for c in connections:
        if c.msgtype != CONTRACT_BY_NAME[c.topic].msgtype:
            raise BagError(f"{bag}: {c.topic} is recorded as {c.msgtype}, the contract's type is "
                           f"{CONTRACT_BY_NAME[c.topic].msgtype}")


def _deserialize(data: bytes, msgtype: str, bag: str, topic: str, timestamp: int) -> object:
    try:
        return _FAST_READERS[msgtype](data)
    except wire.MalformedMessage as error:  # truncated, or not plain CDR (which rosbags refuses too)
        raise BagError(f"{bag}: malformed {msgtype} on {topic} at bag time {timestamp} ns: {error}") from None


@dataclass(frozen=True)
class _Connection:
    """What :func:`load_run` reads of a bag reader's connection."""

    topic: str
    msgtype: str
    msgcount: int


class _MemoryReader:
    """A :class:`~uarm_control.recording.memory.MemoryBag` behind the part of rosbags' ``AnyReader``
    :func:`load_run` uses: its connections and its messages in timestamp order."""

    def __init__(self, bag: MemoryBag) -> None:
        counts = bag.counts()
        self._bag = bag
        self.connections = [_Connection(spec.name, spec.msgtype, counts[spec.name]) for spec in bag.topics]

    def messages(self, connections: Sequence[_Connection]) -> Iterator[tuple[_Connection, int, bytes]]:
        by_topic = {c.topic: c for c in connections}
        for topic, timestamp, data in self._bag.in_time_order():
            connection = by_topic.get(topic)
            if connection is not None:
                yield connection, timestamp, data

    def close(self) -> None:
        pass


class _RootNamedReader:
    """A rosbags reader of a bag recorded in a namespace (``/rig2/joint_states``, ...) whose contract
    topics :func:`load_run` sees by their root names (``/joint_states``)."""

    def __init__(self, reader: Any, namespace: str) -> None:
        self._reader = reader
        self.connections = [_Connection(root_name(c.topic, namespace), c.msgtype, c.msgcount)
                            for c in reader.connections]
        self._original = {id(new): old for new, old in zip(self.connections, reader.connections)}

    def messages(self, connections: Sequence[_Connection]) -> Iterator[tuple[_Connection, int, bytes]]:
        originals = [self._original[id(c)] for c in connections]
        renamed = {id(old): new for new, old in zip(connections, originals)}
        for connection, timestamp, data in self._reader.messages(connections=originals):
            yield renamed[id(connection)], timestamp, data

    def close(self) -> None:
        self._reader.close()


def _open_reader(bag: Path | str | MemoryBag) -> tuple[str, dict[str, str], Any]:
    """``(name, custom_data, reader)`` of a bag directory or a recording kept in memory; a bag
    recorded in a namespace is read by the root names of its contract topics."""
    if isinstance(bag, MemoryBag):
        return bag.name, dict(bag.custom_data), _MemoryReader(bag)
    path = Path(bag)
    try:
        custom = read_custom_data(path)
        reader = AnyReader([path], default_typestore=_TYPESTORE)
        reader.open()
    except Exception as error:
        raise BagError(f"{bag}: not a readable rosbag2 bag: {error}") from None
    try:
        namespace = bag_namespace(c.topic for c in reader.connections)
    except ValueError as error:
        reader.close()
        raise BagError(f"{bag}: {error}; score one rig per bag") from None
    return str(bag), custom, (reader if namespace == "/" else _RootNamedReader(reader, namespace))


def load_run(bag: Path | str | MemoryBag, *,
             need_phase: bool = False) -> RunData:  # ~80 lines: one pass over the bag, every check beside its field
    """Read the run recorded in ``bag`` (a rosbag2 directory, sqlite3 or mcap, or a recording kept in
    memory: :class:`~uarm_control.recording.memory.MemoryBag`, read the same way).

    Parameters
    ----------
    bag
        The bag directory, or a :class:`MemoryBag`.
    need_phase
        Also require ``/uarm/controller/phase`` (to mark the phase switch in plots).

    Returns
    -------
    RunData

    Raises
    ------
    BagError
        Unreadable bag, a needed topic missing or empty (named in the message), malformed
        messages, or more than one run in the bag.
    """
    needed = [JOINT_STATES.name, REFERENCE.name] + ([PHASE.name] if need_phase else [])
    name, custom, reader = _open_reader(bag)
    try:
        counts = {topic: sum(c.msgcount for c in reader.connections if c.topic == topic) for topic in needed}
        clock_messages = sum(c.msgcount for c in reader.connections if c.topic == CLOCK.name)
        missing = [topic for topic, count in counts.items() if count == 0]
        if missing:
            raise BagError(f"{name}: no messages on {', '.join(missing)} (needed to score"
                           f"{' and plot' if need_phase else ''}); recorded topics: "
                           f"{sorted({c.topic for c in reader.connections if c.msgcount})}")
        # phases (they mark the experiment window) and disturbances are read whenever the bag has them
        # stamped arrays: state stamp -> values
        answers: dict[str, dict[int, np.ndarray]] = {DISTURBANCE.name: {}, COMMANDS.name: {}}
        wanted = [c for c in reader.connections if c.topic in needed or c.topic == PHASE.name or c.topic in answers]
        _check_types(name, wanted)
        states: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        references: dict[int, tuple[list[str], np.ndarray]] = {}
        reference_phases: dict[int, int] = {}
        phases: list[tuple[int, int]] = []
        arrivals: list[tuple[int, int]] = []  # (bag timestamp, stamp) of every joint state
        joint_names: list[str] | None = None
        for connection, timestamp, data in reader.messages(connections=wanted):
            msg = _deserialize(data, connection.msgtype, name, connection.topic, timestamp)
            if connection.topic == JOINT_STATES.name:
                assert isinstance(msg, wire.JointStateData)  # the topic's type (_check_types)
                stamp = msg.stamp_ns
                names = list(msg.name)
                if joint_names is None:
                    joint_names = names
                elif names != joint_names:
                    raise BagError(f"{name}: {JOINT_STATES.name} names change at stamp {stamp} ns: "
                                   f"{joint_names} -> {names}")
                n = len(names)
                sample = (_vector(msg.position, n, f"{JOINT_STATES.name} position", name, stamp),
                          _vector(msg.effort, n, f"{JOINT_STATES.name} effort", name, stamp),
                          _optional_vector(msg.velocity, n, f"{JOINT_STATES.name} velocity", name, stamp))
                arrivals.append((timestamp, stamp))
                previous = states.setdefault(stamp, sample)
                if previous is not sample and not all(np.array_equal(a, b, equal_nan=True)
                                                      for a, b in zip(previous, sample)):
                    raise BagError(f"{name}: two different {JOINT_STATES.name} with stamp {stamp} ns: the bag holds "
                                   f"more than one run (a {RESET_SERVICE} restarts the stamps); record one bag per run")
            elif connection.topic == REFERENCE.name:
                assert isinstance(msg, wire.JointStateData)
                stamp = msg.stamp_ns
                names = list(msg.name)
                ref = (names, _vector(msg.position, len(names), f"{REFERENCE.name} position", name, stamp))
                said = parse_prefixed_int(msg.frame_id, REFERENCE_PHASE_PREFIX)
                if said is not None:
                    reference_phases[stamp] = said
                previous_ref = references.setdefault(stamp, ref)
                if previous_ref is not ref and (previous_ref[0] != ref[0] or
                                                not np.array_equal(previous_ref[1], ref[1])):
                    raise BagError(f"{name}: two different {REFERENCE.name} with stamp {stamp} ns")
            elif connection.topic in answers:
                label, values = cast("tuple[str | None, tuple[float, ...]]", msg)
                answered = parse_prefixed_int(label, ARRAY_STAMP_PREFIX) if label is not None else None
                if answered is not None:  # a sample without a stamp label answers no particular state
                    answers[connection.topic][answered] = np.asarray(values, dtype=float)
            else:
                phases.append((timestamp, int(msg)))  # type: ignore[call-overload]
    finally:
        reader.close()
    assert joint_names is not None
    if custom.get("time_base") == "receive":
        phases = receive_to_plant_time(phases, arrivals)
    run = _on_grid(name, joint_names, states, references, phases, custom)
    return replace(run, clock_messages=clock_messages,
                   disturbance_torque=_answers_on_grid(run, answers[DISTURBANCE.name]),
                   command=_answers_on_grid(run, answers[COMMANDS.name]),
                   reference_phases=sorted(reference_phases.items()))


def _answers_on_grid(run: RunData, answers: dict[int, np.ndarray]) -> np.ndarray | None:
    """Stamped answers (state stamp → one value per joint) on the sample grid, NaN elsewhere."""
    if not answers:
        return None
    grid = np.full_like(run.position, np.nan)
    index = {int(s): k for k, s in enumerate(run.stamps_ns)}
    n = len(run.joint_names)
    for stamp, values in answers.items():
        k = index.get(stamp)
        if k is not None and values.shape == (n,):
            grid[k] = values
    return grid


def receive_to_plant_time(events: list[tuple[int, int]],
                          arrivals: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Put events stamped with receive time on plant time.

    Parameters
    ----------
    events
        ``(receive time ns, value)``.
    arrivals
        ``(receive time ns, plant stamp ns)`` of the joint states.

    Returns
    -------
    list
        ``(plant time ns, value)``: the stamp of the latest joint state received at or before
        the event (the first one for earlier events).
    """
    order = sorted(arrivals)
    received = np.array([a for a, _ in order], dtype=np.int64)
    stamps = [s for _, s in order]
    placed = []
    for time_ns, value in events:
        k = int(np.searchsorted(received, time_ns, side="right")) - 1
        placed.append((stamps[max(k, 0)], value))
    return placed


def _on_grid(name: str, joint_names: list[str], states: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]],
             references: dict[int, tuple[list[str], np.ndarray]], phases: list[tuple[int, int]],
             custom: dict[str, str]) -> RunData:
    stamps = np.array(sorted(states), dtype=np.int64)
    if stamps.size < 2:
        raise BagError(f"{name}: only {stamps.size} distinct {JOINT_STATES.name} sample(s); a run needs at least 2")
    index = {int(s): k for k, s in enumerate(stamps)}
    position = np.array([states[int(s)][0] for s in stamps])
    effort = np.array([states[int(s)][1] for s in stamps])
    velocity = np.array([states[int(s)][2] for s in stamps])
    reference = np.full_like(position, np.nan)
    column = {joint: j for j, joint in enumerate(joint_names)}
    unmatched = 0
    for stamp, (names, values) in references.items():
        k = index.get(stamp)
        if k is None:
            unmatched += 1
            continue
        for joint, value in zip(names, values):
            if joint not in column:
                raise BagError(f"{name}: {REFERENCE.name} at stamp {stamp} ns names {joint!r}, "
                               f"not a joint of {JOINT_STATES.name} {joint_names}")
            reference[k, column[joint]] = value
    phases.sort(key=lambda item: item[0])
    return RunData(name, joint_names, stamps, position, effort, reference, phases, custom, unmatched, velocity)


def experiment_window(run: RunData) -> RunData:
    """``run`` cropped to the experiment: from the first sample that has a reference to the
    first sample at or after the experiment's phase 3 (done); the end when it never got there.

    Phase 3 is read from the references' ``phase=<n>`` (stamped with the state they answer, so
    exact in every mode), else from the first phase-3 message's bag time. A lockstep run recorded
    by the study already spans exactly that window; a realtime run also holds the idle time before
    the controller started, and a controller that holds after T_f (``hold_after_done``) goes on
    answering: either would dilute L2 (e = 0 where there is no reference) and lengthen T_f.
    """
    has_reference = np.flatnonzero(~np.all(np.isnan(run.reference), axis=1))
    if has_reference.size == 0:
        raise BagError(f"{run.bag}: no sample has a reference; nothing to crop to")
    start = int(has_reference[0])
    done = ([stamp for stamp, phase in run.reference_phases if phase == Phase.DONE] if run.reference_phases
            else [stamp for stamp, phase in run.phases if phase == Phase.DONE])
    stop = len(run.stamps_ns) - 1
    if done:
        later = np.flatnonzero(run.stamps_ns >= done[0])
        if later.size:
            stop = int(later[0])
    if stop <= start:
        raise BagError(f"{run.bag}: the experiment window is empty")
    window = slice(start, stop + 1)
    first, last = int(run.stamps_ns[start]), int(run.stamps_ns[stop])
    before = [(t, p) for t, p in run.phases if t < first]
    phases = ([(first, before[-1][1])] if before else []) + [(t, p) for t, p in run.phases if first <= t <= last]
    return replace(run, stamps_ns=run.stamps_ns[window], position=run.position[window],
                   effort=run.effort[window], reference=run.reference[window], phases=phases,
                   velocity=None if run.velocity is None else run.velocity[window],
                   disturbance_torque=None if run.disturbance_torque is None else run.disturbance_torque[window],
                   command=None if run.command is None else run.command[window])
