"""Synthetic bags for the scoring tests: CDR messages built with rosbags' Jazzy typestore,
written with the recorder's own split writer (no ROS needed)."""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

from uarm_control.recording import CONTRACT_TOPICS, SplitBagWriter, TopicSpec
from uarm_control.recording.synthetic import (  # noqa: F401
    TYPESTORE,
    clock,
    float_array,
    joint_state,
    phase,
    serialize,
)


class FakeClock:
    """A monotonic clock the test advances by hand (splits without waiting)."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def write_bag(path: Path, entries: Iterable[tuple[str, int, bytes]], *, storage: str = "sqlite3",
              custom_data: dict[str, str] | None = None, topics: Sequence[TopicSpec] = CONTRACT_TOPICS,
              messages_per_split: int = 4000) -> Path:
    """Write ``(topic, bag timestamp, data)`` entries; a new split every ``messages_per_split``."""
    fake = FakeClock()
    writer = SplitBagWriter(path, topics, storage=storage, custom_data=custom_data, split_seconds=1.0,
                            fsync=False, clock=fake)
    for k, (topic, timestamp, data) in enumerate(entries):
        if k and k % messages_per_split == 0:
            fake.now += 1.0
        writer.write(topic, timestamp, data)
    writer.close()
    return path
