"""``recorder``: node ``uarm_recorder``, writes topics to a crash-safe rosbag2 bag (rosbags).

A thin shell over :class:`uarm_control.recording.BagRecorder`, run on its own writer thread
(:class:`~uarm_control.recording.BackgroundRecorder`: opening and closing sqlite3 splits takes
≈ 0.2 s of disk syncs, which must not stall the executor): one raw subscription per topic (CDR
bytes passed through, never re-serialized) whose callback only queues the bytes, a steady-clock
timer that closes a split every ``split_seconds`` if asked (default: one file per bag), and a
``main`` that on SIGINT / SIGTERM first takes what is still queued, then closes the bag. The
contract's topics are recorded in the node's namespace (``/rig2/joint_states`` under
``-r __ns:=/rig2``), under the names they have there. Bag layout, time base and crash safety: ``docs/recording.md``.
"""
from __future__ import annotations

import importlib
import time
from collections.abc import Sequence
from datetime import datetime
from functools import partial
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..contract import CLOCK, RECORDER_NODE, TOPIC_TYPES, ParameterSpec
from ..recording import (
    STORAGES,
    BackgroundRecorder,
    BagRecorder,
    RecordingError,
    RecordingSummary,
    TopicSpec,
    parse_topics,
)
from ..recording.cdr import MARKED_TOPICS, message_mark
from ..recording.memory import MEMORY
from ..recording.topics import contract_name
from .common import ContractNode, declare_parameters, refuse_undeclared_overrides, run_node

NODE_NAME = RECORDER_NODE

RECORDER_PARAMETERS = [
    ParameterSpec("output", "", "bag directory to create (must not exist); '' = uarm_<date-time> here"),
    ParameterSpec("storage", "sqlite3", "sqlite3 or mcap"),
    ParameterSpec("topics", [name for name in TOPIC_TYPES if name != CLOCK],
                  f"topics to record: contract names (in this node's namespace; add {CLOCK} to record it), "
                  "or '/name:pkg/msg/Type' for any other"),
    ParameterSpec("controller", "", "label written to custom_data (score's 'controller'), e.g. h2"),
    ParameterSpec("disturbance", "", "label written to custom_data (score's 'disturbance'): none, td1, td2"),
    ParameterSpec("time_base", "plant", "bag timestamps: plant (message stamp / latest plant time) or receive"),
    ParameterSpec("split_seconds", 0.0,
                  "0: one storage file per bag; else close a file at least this often (wall s): a SIGKILL "
                  "loses at most this"),
    ParameterSpec("queue_depth", 5000, "subscription history depth per topic (Fast DDS caps a reader at 5000 samples)"),
    ParameterSpec("fsync", True, "flush each closed file to disk (power-loss safety)"),
]


def message_class(msgtype: str) -> type:
    """The rclpy message class of ``pkg/msg/Type``.

    Raises
    ------
    ValueError
        The package or type cannot be imported.
    """
    package, _, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError) as error:
        raise ValueError(f"message type {msgtype} is not available: {error}") from None


def subscription_qos(spec: TopicSpec, depth: int) -> QoSProfile:
    """Reliable, deep history; transient local for latched topics (the phase)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.latched else DurabilityPolicy.VOLATILE)


def parse_metadata(entries: Sequence[str]) -> dict[str, str]:
    """``["key=value", ...]`` → dict (empty entries ignored).

    Raises
    ------
    ValueError
        An entry without ``=`` or with an empty key.
    """
    data: dict[str, str] = {}
    for entry in entries:
        if not entry.strip():
            continue
        key, sep, value = entry.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"metadata entry {entry!r} is not key=value")
        data[key.strip()] = value
    return data


def default_output() -> str:
    """``uarm_<YYYY_MM_DD-HH_MM_SS>`` (like ``ros2 bag record``'s default)."""
    return datetime.now().strftime("uarm_%Y_%m_%d-%H_%M_%S")


class RecorderNode(ContractNode):
    """Node ``uarm_recorder``. Call :meth:`close` (or :meth:`destroy_node`) to finish the bag.

    Raises
    ------
    ValueError, RecordingError
        A bad parameter, or the bag cannot be created (e.g. ``output`` exists).
    """

    def __init__(self, *, in_memory: bool = False, keep_in_memory: bool = False, **node_options: Any) -> None:
        """``node_options``: ``context``, ``parameter_overrides``, ``cli_args`` (:class:`ContractNode`).

        For an in-process harness only (not parameters): ``in_memory`` keeps the recording in memory
        instead of writing a bag (``output`` is then its label), ``keep_in_memory`` writes the bag
        and keeps a copy; :meth:`close` returns it in :attr:`RecordingSummary.memory
        <uarm_control.recording.RecordingSummary.memory>`.
        """
        super().__init__(NODE_NAME, **node_options)
        try:
            self._setup(in_memory, keep_in_memory)
        except Exception:
            if getattr(self, "recorder", None) is not None:  # the bag exists: leave it closed, not open
                self.recorder.close()
            super().destroy_node()
            raise

    def _setup(self, in_memory: bool, keep_in_memory: bool) -> None:
        p = declare_parameters(self, RECORDER_PARAMETERS)
        if p["storage"] not in STORAGES:
            raise RecordingError(f"storage must be one of {', '.join(sorted(STORAGES))}, got {p['storage']!r}")
        self.declare_parameter("metadata", Parameter.Type.STRING_ARRAY,
                               ParameterDescriptor(description="extra custom_data entries, key=value"))
        refuse_undeclared_overrides(self)
        try:
            extra = parse_metadata(self.get_parameter("metadata").value)
        except ParameterUninitializedException:
            extra = {}
        namespace = self.get_namespace()
        topics = tuple(spec.in_namespace(namespace) for spec in parse_topics([t for t in p["topics"] if t.strip()]))
        classes = {spec.name: message_class(spec.msgtype) for spec in topics}
        depth = int(p["queue_depth"])
        if depth < 1:
            raise ValueError(f"queue_depth must be at least 1, got {depth}")
        custom = {key: p[key] for key in ("controller", "disturbance") if p[key]}
        custom.update(extra)
        output = p["output"] or default_output()
        recorder = BagRecorder(output, topics, storage=MEMORY if in_memory else p["storage"], time_base=p["time_base"],
                               custom_data=custom, keep_in_memory=keep_in_memory,
                               split_seconds=float(p["split_seconds"]), fsync=bool(p["fsync"]))
        # kept in memory, a message costs a few µs, less than handing it to a thread: recorded here
        self.recorder: BagRecorder | BackgroundRecorder = (
            recorder if in_memory else BackgroundRecorder(recorder, on_error=self._write_failed))
        #: Messages received (all topics), and callbacks that failed (logged).
        self.received = 0
        self._last_data: dict[str, bytes] = {}
        #: The contract's name of each recorded contract topic (``joint_states``: what the nodes
        #: mark, :attr:`latest`), and the topics recorded by those names.
        self._contract = {spec.name: name for spec in topics if (name := contract_name(spec.name, namespace))}
        self.recorded = frozenset(self._contract.values())
        self.errors = 0
        self.summary: RecordingSummary | None = None
        for spec in topics:
            self.create_subscription(classes[spec.name], spec.name, partial(self._on_message, spec.name),
                                     subscription_qos(spec, depth), raw=True)
        split = float(p["split_seconds"])
        self.create_timer(min(0.1, split / 4.0) if split > 0 else 0.1, self._on_tick,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"recording {[s.name for s in topics]} to {self.recorder.path} ({MEMORY if in_memory else p['storage']}, "
            f"time base {p['time_base']}, " + (f"a file closed every {split:g} s)" if split > 0 else "one file)"))

    def _on_message(self, topic: str, data: bytes) -> None:
        self.received += 1
        self._last_data[topic] = data
        try:
            self.recorder.record(topic, data)  # the background recorder reports its own errors
        except RecordingError as error:  # in memory, recorded here: a node never dies on one message
            self._write_failed(topic, error)

    @property
    def latest(self) -> dict[str, int]:
        """Per recorded contract topic, the :func:`~uarm_control.recording.cdr.message_mark` of the last
        message received (read when asked: nothing per message): an in-process harness waits until it
        is the last one the nodes published."""
        marks: dict[str, int | None] = {}
        for topic, data in self._last_data.items():
            name = self._contract.get(topic)
            if name in MARKED_TOPICS:
                marks[name] = message_mark(name, data)
        return {topic: mark for topic, mark in marks.items() if mark is not None}

    def _write_failed(self, what: str, error: Exception) -> None:
        """On the writer thread: a message or a split could not be written (a node never dies on
        one message; say so loudly)."""
        self.errors += 1
        if what == "split":
            self.get_logger().error(f"could not close a split of {self.recorder.path}: {error}",
                                    throttle_duration_sec=1.0)
        else:
            self.get_logger().error(f"could not record a message on {what}: {error}", throttle_duration_sec=1.0)

    def _on_tick(self) -> None:
        self.recorder.tick()
        if self.recorder.time_base.last_error is not None:
            self.get_logger().warning(f"unreadable stamp, used the latest plant time instead: "
                                      f"{self.recorder.time_base.last_error}", throttle_duration_sec=5.0)
            self.recorder.time_base.last_error = None

    def close(self) -> RecordingSummary:
        """Finish the bag (idempotent) and log what it holds."""
        if self.summary is None:
            self.summary = self.recorder.close()
            counts = ", ".join(f"{topic} {n}" for topic, n in self.summary.counts.items())
            self.get_logger().info(f"closed {self.summary.path}: {self.summary.message_count} messages "
                                   f"in {len(self.summary.files)} files ({counts}); re-published states "
                                   f"not repeated {self.summary.republished}, "
                                   f"stamp fallbacks {self.summary.stamp_fallbacks}, errors {self.errors}")
        return self.summary

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def drain(executor: Any, node: RecorderNode, quiet: float = 0.1, limit: float = 1.0) -> None:
    """Spin until ``quiet`` s pass without a message (at most ``limit`` s): take what is queued."""
    deadline = time.monotonic() + limit
    count, since = node.received, time.monotonic()
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=quiet / 4.0)
        if node.received != count:
            count, since = node.received, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return


def main(args: list[str] | None = None) -> None:
    """Console script ``recorder`` (``ros2 run uarm_control recorder``).

    SIGINT and SIGTERM close the bag cleanly after taking the messages already queued;
    exit status 0, or 2 if the bag could not be created (one line on stderr).
    """
    run_node(RecorderNode, args, before_close=lambda executor, node: drain(executor, node))


if __name__ == "__main__":
    main()
