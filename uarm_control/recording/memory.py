"""A recording kept in memory: what a bag of the same messages would hold, without the bag.

For an in-process harness that reads a run back as soon as it ends and keeps no file (the sweep's
runs through the nodes, their self-check): :class:`MemoryBagWriter` stands in for
:class:`~uarm_control.recording.writer.SplitBagWriter` under :class:`BagRecorder` (``storage=
"memory"``), so the messages are stamped by the same time base, counted and labelled the same way;
:func:`uarm_control.scoring.bagdata.load_run` reads the :class:`MemoryBag` as it reads a bag
(messages in timestamp order, as a bag reader returns them). Measured: a 5-s lockstep run through
the nodes spends ≈ 0.5 s of its writer thread on sqlite3 and ≈ 0.5 s reading the bag back
(docs/performance.md).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .topics import TopicSpec
from .writer import STATE_KEY, RecordingError

__all__ = ["MEMORY", "MemoryBag", "MemoryBagWriter"]

#: ``BagRecorder(storage=MEMORY)``: keep the messages in memory (no bag on disk). Not a ``recorder``
#: node parameter value: a node's memory is gone when it exits.
MEMORY = "memory"


@dataclass
class MemoryBag:
    """The messages of a recording, as a bag would hold them.

    Attributes
    ----------
    name
        A label (where a bag path would be), for messages.
    topics
        The recorded topics (name and type), as a bag's connections.
    messages
        ``(topic, timestamp ns, CDR bytes)`` in the order written.
    custom_data
        The ``custom_data`` pairs a bag's ``metadata.yaml`` would carry.
    """

    name: str
    topics: tuple[TopicSpec, ...]
    messages: list[tuple[str, int, bytes]] = field(default_factory=list)
    custom_data: dict[str, str] = field(default_factory=dict)

    def counts(self) -> dict[str, int]:
        """Messages per recorded topic."""
        out = {spec.name: 0 for spec in self.topics}
        for topic, _, _ in self.messages:
            out[topic] += 1
        return out

    def in_time_order(self) -> list[tuple[str, int, bytes]]:
        """The messages sorted by timestamp (stable: ties keep the order written)."""
        return sorted(self.messages, key=lambda m: m[1])


class MemoryBagWriter:
    """:class:`~uarm_control.recording.writer.SplitBagWriter`'s interface, into a :class:`MemoryBag`.

    Raises
    ------
    RecordingError
        No topics, or a write after :meth:`close` or to a topic not recorded.
    """

    def __init__(self, name: Path | str, topics: Sequence[TopicSpec], *,
                 custom_data: Mapping[str, str] | None = None) -> None:
        if not topics:
            raise RecordingError("no topics to record")
        self.path = Path(name)
        self.files: list = []  # no storage files
        self.bag = MemoryBag(str(name), tuple(topics),
                             custom_data={str(k): str(v) for k, v in (custom_data or {}).items()})
        self.bag.custom_data[STATE_KEY] = "recording"
        self._topic_names = frozenset(spec.name for spec in topics)
        self._closed = False

    @property
    def message_count(self) -> int:
        return len(self.bag.messages)

    @property
    def closed(self) -> bool:
        return self._closed

    def set_custom_data(self, key: str, value: str) -> None:
        self.bag.custom_data[str(key)] = str(value)

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        if self._closed:
            raise RecordingError(f"{self.path}: the recording is closed")
        if topic not in self._topic_names:
            raise RecordingError(f"topic {topic!r} is not recorded (recording {sorted(self._topic_names)})")
        self.bag.messages.append((topic, int(timestamp_ns), bytes(data)))

    def tick(self) -> bool:
        """Nothing to split: False."""
        return False

    def close(self) -> None:
        """Mark the recording ``complete`` (idempotent)."""
        self._closed = True
        self.bag.custom_data[STATE_KEY] = "complete"
