"""``metadata.yaml`` of a split rosbag2 bag (version 9), written atomically.

The layout is rosbag2's own multi-file one: ``relative_file_paths`` lists the storage files
in order and ``files`` gives each one's time span and message count, so ``ros2 bag`` and
rosbags read the bag as one.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2.metadata import dump_qos_v9

from ..atomic import atomic_write_text
from .topics import TopicSpec

BAG_VERSION = 9
METADATA_FILE = "metadata.yaml"
_NO_TIME = QosTime(0, 0)


def offered_qos(spec: TopicSpec) -> Qos:
    """The QoS the contract's publisher of ``spec`` offers (reliable; transient local if latched)."""
    return Qos(history=QosHistory.KEEP_LAST, depth=1 if spec.latched else 10,
               reliability=QosReliability.RELIABLE,
               durability=QosDurability.TRANSIENT_LOCAL if spec.latched else QosDurability.VOLATILE,
               deadline=_NO_TIME, lifespan=_NO_TIME, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=_NO_TIME, avoid_ros_namespace_conventions=False)


@dataclass
class SplitFile:
    """One closed storage file of the bag.

    Attributes
    ----------
    name
        File name relative to the bag directory (``<bag>_<index>.db3`` / ``.mcap``).
    start_ns, end_ns
        Earliest and latest message timestamp in the file.
    counts
        Messages per topic name.
    """

    name: str
    start_ns: int
    end_ns: int
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def message_count(self) -> int:
        """Messages in the file."""
        return sum(self.counts.values())


def bag_metadata(storage: str, topics: Sequence[TopicSpec], hashes: Mapping[str, str],
                 files: Sequence[SplitFile], custom_data: Mapping[str, str]) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` document for ``files``.

    Parameters
    ----------
    storage
        ``sqlite3`` or ``mcap``.
    topics
        Every recorded topic (listed even with no message yet).
    hashes
        RIHS01 type hash per message type.
    files
        The closed storage files, in order.
    custom_data
        String key/value pairs (``controller``, ``disturbance``, ...).

    Returns
    -------
    dict
        Ready for :func:`write_metadata`.
    """
    total = sum(f.message_count for f in files)
    nonempty = [f for f in files if f.message_count]
    start = min((f.start_ns for f in nonempty), default=0)
    end = max((f.end_ns for f in nonempty), default=0)
    information = {
        "version": BAG_VERSION,
        "storage_identifier": storage,
        "relative_file_paths": [f.name for f in files],
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": total,
        "topics_with_message_count": [
            {"topic_metadata": {"name": spec.name, "type": spec.msgtype, "serialization_format": "cdr",
                                "offered_qos_profiles": dump_qos_v9([offered_qos(spec)]),
                                "type_description_hash": hashes[spec.msgtype]},
             "message_count": sum(f.counts.get(spec.name, 0) for f in files)}
            for spec in topics],
        "compression_format": "",
        "compression_mode": "",
        "files": [{"path": f.name, "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                   "duration": {"nanoseconds": f.end_ns - f.start_ns}, "message_count": f.message_count}
                  for f in files],
        "custom_data": {str(k): str(v) for k, v in custom_data.items()},
        "ros_distro": "jazzy",
    }
    return {"rosbag2_bagfile_information": information}


def write_metadata(bag: Path, metadata: Mapping[str, Any], *, fsync: bool = True) -> None:
    """Replace ``bag/metadata.yaml`` atomically (a crash leaves the old or the new one)."""
    atomic_write_text(bag / METADATA_FILE, yaml.safe_dump(dict(metadata), sort_keys=False), fsync=fsync)


def read_custom_data(bag: Path | str) -> dict[str, str]:
    """``custom_data`` of a bag directory's ``metadata.yaml`` (empty if it has none).

    Raises
    ------
    FileNotFoundError
        No ``metadata.yaml``.
    ValueError
        Not a rosbag2 metadata document.
    """
    path = Path(bag) / METADATA_FILE
    document = yaml.safe_load(path.read_text(encoding="utf-8"))
    try:
        custom = document["rosbag2_bagfile_information"].get("custom_data") or {}
    except (TypeError, KeyError, AttributeError):
        raise ValueError(f"{path} is not rosbag2 metadata") from None
    return {str(k): str(v) for k, v in custom.items()}
