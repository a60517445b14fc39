"""A rosbag2 bag written as a sequence of short, closed storage files (crash-safe splits).

rosbags' :class:`~rosbags.rosbag2.Writer` keeps a whole bag open until ``close()``: sqlite3
commits one transaction, mcap writes its summary at the end, so a killed writer loses all.
:class:`SplitBagWriter` therefore writes each split with its own rosbags ``Writer`` in a
working directory, closes it after at most ``split_seconds`` (wall clock; ``0``: only at the end,
one file per bag), moves the finished file into the bag and atomically rewrites ``metadata.yaml``
to list it::

    <bag>/metadata.yaml             lists only closed files (rewritten by rename after each)
    <bag>/<bag>_0.db3 ...           closed storage files, each a complete sqlite3 / mcap file
    <bag>/.recording/<bag>_<k>/     the split being written (absent after a clean close)

A SIGKILL therefore loses only the open split (with ``split_seconds=0`` the whole recording;
the bag then lists no file and says ``recording_state: recording``); what is listed stays
readable. Not thread safe: call every method from one thread.
"""
from __future__ import annotations

import os
import shutil
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from rosbags.interfaces import Connection
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from ..atomic import fsync_directory
from ..errors import UarmError
from .metadata import SplitFile, bag_metadata, offered_qos, write_metadata
from .topics import TopicSpec

STORAGES: dict[str, tuple[StoragePlugin, str]] = {"sqlite3": (StoragePlugin.SQLITE3, ".db3"),
                                                  "mcap": (StoragePlugin.MCAP, ".mcap")}
#: Working directory of the open split, inside the bag directory.
WORK_DIR = ".recording"
#: ``custom_data`` key saying whether the bag was closed (``complete``) or is still / was left open.
STATE_KEY = "recording_state"


class RecordingError(UarmError, RuntimeError):
    """The bag cannot be created or written."""


class SplitBagWriter:
    """Writes CDR messages of fixed topics to a split rosbag2 bag (version 9, Jazzy types).

    Parameters
    ----------
    path
        Bag directory to create; it must not exist (parents are created).
    topics
        The topics that may be written; each becomes one connection in every split.
    storage
        ``sqlite3`` (default) or ``mcap``.
    custom_data
        String pairs for ``metadata.yaml``'s ``custom_data`` (more via :meth:`set_custom_data`).
    split_seconds
        Longest wall time a split stays open; a SIGKILL loses at most this much (plus one
        close). Splits are closed when due on :meth:`write` and :meth:`tick`. ``0``: one split,
        closed by :meth:`close`.
    fsync
        Flush each closed file and metadata to disk (power-loss safety; a process crash is
        covered without it).
    clock
        Monotonic seconds (injectable for tests).

    Raises
    ------
    RecordingError
        ``path`` exists, an unknown storage, or a message type the Jazzy typestore lacks.
    """

    def __init__(self, path: Path | str, topics: Sequence[TopicSpec], *, storage: str = "sqlite3",
                 custom_data: Mapping[str, str] | None = None, split_seconds: float = 0.0,
                 fsync: bool = True, clock: Callable[[], float] = time.monotonic) -> None:
        self.path = Path(path)
        if storage not in STORAGES:
            raise RecordingError(f"storage must be one of {sorted(STORAGES)}, got {storage!r}")
        if not split_seconds >= 0.0:
            raise RecordingError(f"split_seconds must be 0 (one file) or positive, got {split_seconds!r}")
        if not topics:
            raise RecordingError("no topics to record")
        self.storage = storage
        self.topics = tuple(topics)
        self._topic_names = frozenset(spec.name for spec in self.topics)
        self.split_seconds = float(split_seconds)
        self.fsync = fsync
        self._clock = clock
        self._plugin, self._suffix = STORAGES[storage]
        typestore = get_typestore(Stores.ROS2_JAZZY)
        self._types: dict[str, tuple[str, str]] = {}
        for spec in self.topics:
            if spec.msgtype not in typestore.types:
                raise RecordingError(f"message type {spec.msgtype} of {spec.name} is unknown to the rosbags "
                                     f"Jazzy typestore")
            if spec.msgtype not in self._types:
                msgdef, _ = typestore.generate_msgdef(spec.msgtype, ros_version=2)
                self._types[spec.msgtype] = (msgdef, typestore.hash_rihs01(spec.msgtype))
        self.custom_data: dict[str, str] = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.custom_data[STATE_KEY] = "recording"
        self.files: list[SplitFile] = []
        self._writer: Writer | None = None
        self._connections: dict[str, Connection] = {}
        self._split: SplitFile | None = None
        self._opened_at = 0.0
        self._closed = False
        try:
            self.path.mkdir(parents=True)
        except FileExistsError:
            raise RecordingError(f"output {self.path} exists already; the recorder never overwrites or "
                                 f"appends: choose a new bag directory") from None
        except OSError as error:
            raise RecordingError(f"cannot create bag directory {self.path}: {error}") from None
        self._write_metadata()

    # -- public API -----------------------------------------------------------------------------
    @property
    def message_count(self) -> int:
        """Messages written so far (closed files and the open split)."""
        open_count = self._split.message_count if self._split is not None else 0
        return sum(f.message_count for f in self.files) + open_count

    @property
    def closed(self) -> bool:
        """True after :meth:`close`."""
        return self._closed

    def set_custom_data(self, key: str, value: str) -> None:
        """Set a ``custom_data`` pair (written with the next closed split and at close)."""
        self.custom_data[str(key)] = str(value)

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write one serialized message, first closing the open split if it is due.

        Parameters
        ----------
        topic
            One of the writer's topics.
        timestamp_ns
            The bag entry's timestamp (non-negative ns).
        data
            The CDR bytes, stored as given.

        Raises
        ------
        RecordingError
            Closed writer, unknown topic, negative timestamp, or the storage failed.
        """
        if self._closed:
            raise RecordingError(f"bag {self.path} is closed")
        if timestamp_ns < 0:
            raise RecordingError(f"negative timestamp {timestamp_ns} on {topic}")
        if topic not in self._topic_names:
            raise RecordingError(f"topic {topic!r} is not recorded in {self.path}")
        if self._due():
            self.split()
        if self._split is None:
            self._open_split()
        connection = self._connections[topic]
        assert self._writer is not None and self._split is not None
        self._writer.write(connection, timestamp_ns, data)
        split = self._split
        split.counts[topic] += 1
        if timestamp_ns < split.start_ns:
            split.start_ns = timestamp_ns
        if timestamp_ns > split.end_ns:
            split.end_ns = timestamp_ns

    def tick(self) -> bool:
        """Close the open split if it has been open for ``split_seconds``; True if it did."""
        if self._due():
            self.split()
            return True
        return False

    def split(self) -> None:
        """Close the open split now (nothing happens if none is open), list it in the metadata."""
        if self._writer is None or self._split is None:
            return
        writer, split = self._writer, self._split
        self._writer, self._split = None, None
        self._connections = {}
        try:
            writer.close()
            produced = writer.path / f"{writer.path.name}{self._suffix}"
            if self.fsync:
                _fsync_file(produced)
            produced.replace(self.path / split.name)
            if self.fsync:
                fsync_directory(self.path)
            shutil.rmtree(writer.path)
        except OSError as error:
            raise RecordingError(f"could not close split {split.name} of {self.path}: {error}") from error
        self.files.append(split)
        self._write_metadata()

    def close(self) -> None:
        """Close the open split, mark the bag ``complete`` and remove the working directory.

        Idempotent.
        """
        if self._closed:
            return
        self.split()
        self._closed = True
        self.custom_data[STATE_KEY] = "complete"
        self._write_metadata()
        work = self.path / WORK_DIR
        if work.exists():
            shutil.rmtree(work)

    # -- internals ------------------------------------------------------------------------------
    def _due(self) -> bool:
        return (self._split is not None and self.split_seconds > 0.0
                and self._clock() - self._opened_at >= self.split_seconds)

    def _open_split(self) -> None:
        name = f"{self.path.name}_{len(self.files)}"
        writer = Writer(self.path / WORK_DIR / name, version=9, storage_plugin=self._plugin)
        try:
            writer.open()
            connections = {}
            for spec in self.topics:
                msgdef, rihs01 = self._types[spec.msgtype]
                connections[spec.name] = writer.add_connection(
                    spec.name, spec.msgtype, msgdef=msgdef, rihs01=rihs01,
                    offered_qos_profiles=[offered_qos(spec)])
        except Exception as error:
            raise RecordingError(f"could not open split {name} in {self.path}: {error}") from error
        self._writer = writer
        self._connections = connections
        self._split = SplitFile(name=f"{name}{self._suffix}", start_ns=2**63 - 1, end_ns=0,
                                counts={spec.name: 0 for spec in self.topics})
        self._opened_at = self._clock()

    def _write_metadata(self) -> None:
        hashes = {msgtype: rihs01 for msgtype, (_, rihs01) in self._types.items()}
        try:
            write_metadata(self.path, bag_metadata(self.storage, self.topics, hashes, self.files,
                                                   self.custom_data), fsync=self.fsync)
        except OSError as error:
            raise RecordingError(f"could not write {self.path}/metadata.yaml: {error}") from error


def _fsync_file(path: Path) -> None:
    with open(path, "rb") as handle:
        os.fsync(handle.fileno())
