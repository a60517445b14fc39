"""Recording without ROS: a crash-safe split rosbag2 writer and the recorder's stamping policy.

- :class:`BagRecorder` — received CDR bytes in, bag out; :class:`BackgroundRecorder` runs one
  on its own thread (what the ``recorder`` node does);
- :class:`SplitBagWriter` — the split bag itself (also for writing synthetic bags);
- :data:`CONTRACT_TOPICS`, :class:`TopicSpec`, :func:`parse_topics` — what can be recorded.

Nothing here imports rclpy. Layout, time base and crash safety: ``docs/recording.md``.
"""
from .background import BackgroundRecorder
from .cdr import MalformedMessage
from .metadata import read_custom_data
from .recorder import BagRecorder, RecordingSummary
from .timebase import TIME_BASES
from .topics import (
           CONTRACT_BY_NAME,
           CONTRACT_TOPICS,
           StampSource,
           TopicSpec,
           parse_topic,
           parse_topics,
)
from .writer import STATE_KEY, STORAGES, WORK_DIR, RecordingError, SplitBagWriter

__all__ = ["BackgroundRecorder", "BagRecorder", "CONTRACT_BY_NAME", "CONTRACT_TOPICS", "MalformedMessage",
           "RecordingError", "RecordingSummary", "STATE_KEY", "STORAGES", "SplitBagWriter", "StampSource", "TIME_BASES",
           "TopicSpec", "WORK_DIR", "parse_topic", "parse_topics", "read_custom_data"]
