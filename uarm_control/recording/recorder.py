"""The recorder without ROS: received CDR bytes in, a crash-safe split bag out.

:class:`BagRecorder` is what the ``recorder`` node (``uarm_control.nodes.recorder``) runs on
every message, and what an in-process study or a test uses directly::

    recorder = BagRecorder("out/h2_td1", storage="sqlite3",
                           custom_data={"controller": "h2", "disturbance": "td1"})
    recorder.record("/joint_states", raw_bytes)     # from a raw subscription (the topic as recorded)
    recorder.tick()                                 # now and then: closes a due split
    summary = recorder.close()
"""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from .. import contract
from ..wire import MalformedMessage, read_uint8
from .memory import MEMORY, MemoryBag, MemoryBagWriter
from .timebase import PlantTimeBase, make_time_base
from .topics import DEFAULT_TOPICS, StampSource, TopicSpec
from .writer import RecordingError, SplitBagWriter

#: Headerless messages held while no plant time is known yet (beyond: stamped 0).
PENDING_LIMIT = 10_000


@dataclass(frozen=True)
class RecordingSummary:
    """What a closed recording holds.

    Attributes
    ----------
    path
        The bag directory.
    counts
        Messages written per topic.
    files
        Storage files, in order.
    stamp_fallbacks
        Messages whose own stamp could not be read (stamped with the latest plant time),
        plus headerless ones written at stamp 0 because no plant time was ever seen.
    memory
        The recording itself when it was kept in memory (``storage="memory"``), else ``None``.
    republished
        Messages not written because they repeat the last one of their plant-time topic byte for
        byte: a lockstep plant re-publishes its state while it waits (same stamp), so a bag holds
        one ``/joint_states`` message per step.
    """

    path: Path
    counts: dict[str, int]
    files: tuple[str, ...]
    stamp_fallbacks: int
    memory: MemoryBag | None = None
    republished: int = 0

    @property
    def message_count(self) -> int:
        """All messages written."""
        return sum(self.counts.values())


def _package_version() -> str:
    try:
        return version("uarm_control")
    except PackageNotFoundError:  # running from a source tree
        return "source"


#: ``custom_data`` key: how far the recorded run got, from the last ``/uarm/controller/phase`` recorded
#: (written with every closed split, so a killed recorder's bag says it too).
RUN_STATE_KEY = "run_state"
_RUN_STATES = {contract.Phase.IDLE: "not started", contract.Phase.PHASE1: "running", contract.Phase.PHASE2: "running",
               contract.Phase.DONE: "done", contract.Phase.FAULT: "faulted"}


def run_state(phase: int | None) -> str:
    """``run_state`` of the last phase recorded (``None``: none yet): ``not started``, ``running``,
    ``done``, ``faulted`` (or ``phase <n>`` for a value the contract does not have)."""
    if phase is None:
        return _RUN_STATES[contract.Phase.IDLE]
    return _RUN_STATES.get(phase, f"phase {phase}")  # type: ignore[call-overload]


class BagRecorder:
    """Stamps received messages by the chosen time base and writes them to a split bag.

    Parameters
    ----------
    path
        Bag directory to create (must not exist).
    topics
        Topics to record, named as they are to be recorded (default:
        :data:`~uarm_control.recording.topics.DEFAULT_TOPICS`, every contract topic but ``/clock``).
    storage
        ``sqlite3`` or ``mcap``; or ``memory`` (:data:`~uarm_control.recording.memory.MEMORY`): no
        bag on disk, the messages kept for :attr:`RecordingSummary.memory` (``path`` is a label).
    time_base
        ``plant`` (default) or ``receive``; see :mod:`uarm_control.recording.timebase`.
    custom_data
        Extra ``custom_data`` pairs; ``controller`` and ``disturbance`` are what ``score``
        reads. ``time_base``, ``split_seconds`` and ``recorder`` are added.
    split_seconds, fsync, clock
        See :class:`~uarm_control.recording.writer.SplitBagWriter`.
    keep_in_memory
        Also keep every message written, for :attr:`RecordingSummary.memory` (an in-process
        harness that scores the run as soon as it ends reads it instead of reading the bag back).

    Raises
    ------
    RecordingError
        The bag cannot be created, or the plant time base has headerless topics but no topic
        that carries plant time (``/joint_states`` or ``/clock``).
    ValueError
        Unknown time base.
    """

    def __init__(self, path: Path | str, topics: Sequence[TopicSpec] = DEFAULT_TOPICS, *,
                 storage: str = "sqlite3", time_base: str = "plant",
                 custom_data: Mapping[str, str] | None = None, split_seconds: float = 0.0,
                 fsync: bool = True, clock: Callable[[], float] = time.monotonic,
                 keep_in_memory: bool = False) -> None:
        self.time_base = make_time_base(time_base)
        self.topics = {spec.name: spec for spec in topics}
        if isinstance(self.time_base, PlantTimeBase):
            headerless = [s.name for s in topics if s.stamp is not StampSource.HEADER]
            if headerless and not any(s.plant_clock for s in topics):
                raise RecordingError(f"time_base 'plant' stamps {headerless} with the latest plant time, but "
                                     f"neither {contract.resolve(contract.JOINT_STATES)} nor {contract.CLOCK} is "
                                     f"recorded: add one of them or use time_base 'receive'")
        data = {"time_base": self.time_base.name, "split_seconds": f"{split_seconds:g}",
                "recorder": f"uarm_control {_package_version()}"}
        data.update({str(k): str(v) for k, v in (custom_data or {}).items()})
        if any(spec.run_phase for spec in topics):
            data[RUN_STATE_KEY] = run_state(None)
        self.writer: SplitBagWriter | MemoryBagWriter = (
            MemoryBagWriter(path, tuple(topics), custom_data=data) if storage == MEMORY else
            SplitBagWriter(path, tuple(topics), storage=storage, custom_data=data, split_seconds=split_seconds,
                           fsync=fsync, clock=clock))
        #: The copy kept in memory (the writer itself with storage "memory"), else None.
        self.memory: MemoryBagWriter | None = (
            self.writer if isinstance(self.writer, MemoryBagWriter) else
            MemoryBagWriter(path, tuple(topics), custom_data=data) if keep_in_memory else None)
        self.counts = {name: 0 for name in self.topics}
        self._pending: list[tuple[str, bytes | memoryview]] = []
        self._late_zero = 0
        #: See :attr:`RecordingSummary.republished`.
        self.republished = 0
        self._last_plant: dict[str, bytes] = {}

    @property
    def path(self) -> Path:
        """The bag directory."""
        return self.writer.path

    @property
    def pending(self) -> int:
        """Messages held until the first plant time is seen."""
        return len(self._pending)

    @property
    def stamp_fallbacks(self) -> int:
        """See :attr:`RecordingSummary.stamp_fallbacks`."""
        return self.time_base.fallbacks + self._late_zero

    def record(self, topic: str, data: bytes | memoryview, receive_ns: int | None = None) -> int | None:
        """Stamp and write one message.

        Parameters
        ----------
        topic
            A recorded topic.
        data
            Its CDR bytes (stored unchanged).
        receive_ns
            Wall-clock receive time (``time.time_ns()`` if omitted); used by ``receive``.

        Returns
        -------
        int or None
            The bag timestamp, or ``None`` if the message waits for the first plant time or
            repeats the last one on its plant-time topic (not written, :attr:`republished`).

        Raises
        ------
        RecordingError
            Unknown topic, or the storage failed. Malformed message content never raises.
        """
        spec = self.topics.get(topic)
        if spec is None:
            raise RecordingError(f"topic {topic!r} is not recorded (recording {sorted(self.topics)})")
        if spec.plant_clock:
            if self._last_plant.get(topic) == data:
                self.republished += 1
                return None
            self._last_plant[topic] = bytes(data)
        stamp = self.time_base.stamp(spec, data, time.time_ns() if receive_ns is None else receive_ns)
        if stamp is None:
            if len(self._pending) < PENDING_LIMIT:
                self._pending.append((topic, data))
                return None
            self._late_zero += 1
            stamp = 0
        elif self._pending:
            self._flush_pending(stamp)
        self._write(topic, stamp, data)
        if spec.run_phase:
            try:
                self._set_custom_data(RUN_STATE_KEY, run_state(read_uint8(data)))
            except MalformedMessage:
                pass  # stored as received; a malformed phase says nothing about the run
        return stamp

    def tick(self) -> bool:
        """Close the open split if due (call a few times per ``split_seconds``)."""
        return self.writer.tick()

    def close(self) -> RecordingSummary:
        """Write what is pending (at stamp 0 if no plant time was ever seen), close the bag.

        Idempotent.
        """
        if not self.writer.closed:
            if self._pending:
                self._late_zero += len(self._pending)
                self._flush_pending(0)
            self._set_custom_data("stamp_fallbacks", str(self.stamp_fallbacks))
            self.writer.close()
            if self.memory is not None:
                self.memory.close()
        memory = self.memory.bag if self.memory is not None else None
        return RecordingSummary(self.path, dict(self.counts), tuple(f.name for f in self.writer.files),
                                self.stamp_fallbacks, memory, self.republished)

    def _flush_pending(self, stamp: int) -> None:
        pending, self._pending = self._pending, []
        for topic, data in pending:
            self._write(topic, stamp, data)

    def _write(self, topic: str, stamp: int, data: bytes | memoryview) -> None:
        self.writer.write(topic, stamp, data)
        if self.memory is not None and self.memory is not self.writer:
            self.memory.write(topic, stamp, data)
        self.counts[topic] += 1

    def _set_custom_data(self, key: str, value: str) -> None:
        self.writer.set_custom_data(key, value)
        if self.memory is not None and self.memory is not self.writer:
            self.memory.set_custom_data(key, value)
