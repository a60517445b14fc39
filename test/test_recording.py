"""The recording core without ROS: CDR stamp readers, the split bag writer, the stamping policy.

Bags are read back message for message with rosbags (directory and single files), with plain
sqlite3, and with a minimal independent MCAP parser.
"""
from __future__ import annotations

import sqlite3
import struct
from pathlib import Path

import numpy as np
import pytest
import yaml
from bag_factory import FakeClock, clock, float_array, joint_state, phase
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader

from uarm_control import contract
from uarm_control.recording import (
    CONTRACT_TOPICS,
    STATE_KEY,
    WORK_DIR,
    BackgroundRecorder,
    BagRecorder,
    MalformedMessage,
    RecordingError,
    SplitBagWriter,
    TopicSpec,
    parse_topics,
)
from uarm_control.recording.cdr import (
    label_stamp_ns,
    leading_time_ns,
    multiarray_first_label,
)
from uarm_control.recording.memory import MEMORY
from uarm_control.recording.metadata import read_custom_data
from uarm_control.recording.recorder import RUN_STATE_KEY
from uarm_control.recording.topics import DEFAULT_TOPICS, contract_name

NAMES = ["joint1", "joint2", "joint3"]


def test_recorded_topics_are_the_contract_topics_with_their_types():
    # named as in the root namespace, as INTERFACES.md's table lists them
    assert [s.name for s in CONTRACT_TOPICS] == ["/joint_states", "/effort_controller/commands", "/uarm/disturbance",
                                                 "/uarm/controller/reference", "/uarm/controller/phase",
                                                 "/uarm/actuators", "/diagnostics", "/clock"]
    assert all(s.msgtype == contract.TOPIC_TYPES[contract_name(s.name)] for s in CONTRACT_TOPICS)
    # by default every one but /clock (ros2 bag play --clock publishes its own)
    assert [s.name for s in DEFAULT_TOPICS] == [s.name for s in CONTRACT_TOPICS][:-1]
    # the types are ROS's own: each imports as an rclpy message class of that name
    for spec in CONTRACT_TOPICS:
        package, _, name = spec.msgtype.split("/")
        assert getattr(__import__(f"{package}.msg", fromlist=[name]), name).__name__ == name


def test_topic_entries():
    assert parse_topics([]) == DEFAULT_TOPICS
    assert parse_topics(["/clock"])[0].plant_clock
    assert parse_topics(["/x:std_msgs/msg/String"]) == (TopicSpec("/x", "std_msgs/msg/String"),)
    # a contract topic by its relative or its root name; a relative user topic resolves in the namespace
    assert parse_topics(["joint_states"]) == parse_topics(["/joint_states"])
    assert parse_topics(["x:std_msgs/msg/String"])[0].in_namespace("/rig2").name == "/rig2/x"
    assert parse_topics(["/x:std_msgs/msg/String"])[0].in_namespace("/rig2").name == "/x"
    for bad in (["/nope"], ["nope"], ["/x:String"], ["/clock", "/clock"], ["joint_states", "/joint_states"],
                ["/joint_states:std_msgs/msg/UInt8"], ["/"], ["//x:std_msgs/msg/String"]):
        with pytest.raises(ValueError):
            parse_topics(bad)


# -- CDR readers -----------------------------------------------------------------------------------
def test_stamps_read_from_cdr_bytes_of_rclpy_messages():
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from uarm_control.nodes.common import stamped_array

    state = JointState()
    state.header.stamp.sec, state.header.stamp.nanosec = 12, 345_678_901
    state.name = NAMES
    assert leading_time_ns(serialize_message(state)) == 12_345_678_901
    tick = Clock()
    tick.clock.sec, tick.clock.nanosec = 3, 7
    assert leading_time_ns(serialize_message(tick)) == 3_000_000_007
    message = stamped_array([0.5, 0.0, 0.0], 1_234_000_000)
    assert label_stamp_ns(serialize_message(message), contract.ARRAY_STAMP_PREFIX) == 1_234_000_000
    assert multiarray_first_label(serialize_message(stamped_array([0.0]))) is None


def test_big_endian_cdr_is_read_too():
    data = b"\x00\x00\x00\x00" + struct.pack(">iI", 5, 6) + b"\x00" * 8
    assert leading_time_ns(data) == 5_000_000_006


@pytest.mark.parametrize("data", [b"", b"\x00\x01", b"\x07\x01\x00\x00" + b"\x00" * 12,
                                  b"\x00\x01\x00\x00\x01\x00",
                                  b"\x00\x01\x00\x00" + struct.pack("<iI", -1, 0) + b"\x00" * 4,
                                  b"\x00\x01\x00\x00" + struct.pack("<iI", 1, 1_000_000_000) + b"\x00" * 4])
def test_malformed_stamps_raise(data):
    with pytest.raises(MalformedMessage):
        leading_time_ns(data)


@pytest.mark.parametrize("data", [
    float_array([1.0], contract.ARRAY_STAMP_PREFIX + "12x"), float_array([1.0], contract.ARRAY_STAMP_PREFIX + "-5"),
    b"\x00\x01\x00\x00" + struct.pack("<II", 1, 500) + b"abc",  # label longer than the message
    b"\x00\x01\x00\x00" + struct.pack("<II", 1, 3) + b"abc",  # no NUL terminator
])
def test_malformed_labels_raise(data):
    with pytest.raises(MalformedMessage):
        label_stamp_ns(data, contract.ARRAY_STAMP_PREFIX)


# -- independent readers -----------------------------------------------------------------------------
def read_mcap_plainly(path: Path) -> list[tuple[str, int, bytes]]:
    """(topic, log time, data) of every message, parsing the MCAP records by hand (no rosbags)."""
    blob = path.read_bytes()
    magic = b"\x89MCAP0\r\n"
    assert blob[:8] == magic and blob[-8:] == magic, f"{path} is not a complete MCAP file"
    channels: dict[int, str] = {}
    messages: list[tuple[str, int, bytes]] = []

    def string(buf: bytes, at: int) -> tuple[str, int]:
        (n,) = struct.unpack_from("<I", buf, at)
        return buf[at + 4:at + 4 + n].decode(), at + 4 + n

    def records(buf: bytes) -> None:
        at = 0
        while at < len(buf):
            opcode, length = struct.unpack_from("<BQ", buf, at)
            body = buf[at + 9:at + 9 + length]
            at += 9 + length
            if opcode == 0x04:  # Channel: id u16, schema u16, topic
                (channel,) = struct.unpack_from("<H", body, 0)
                channels[channel] = string(body, 4)[0]
            elif opcode == 0x05:  # Message: channel u16, sequence u32, log time u64, publish time u64, data
                channel, _, log_time, _ = struct.unpack_from("<HIQQ", body, 0)
                messages.append((channels[channel], log_time, bytes(body[22:])))
            elif opcode == 0x06:  # Chunk: start, end, size u64, crc u32, compression, records
                compression, pos = string(body, 28)
                assert compression == "", f"unexpected chunk compression {compression!r}"
                (size,) = struct.unpack_from("<Q", body, pos)
                records(body[pos + 8:pos + 8 + size])
            elif opcode == 0x0F:  # DataEnd: the summary section follows
                return

    records(blob[8:-8])
    return messages


def read_sqlite_plainly(path: Path) -> list[tuple[str, int, bytes]]:
    """(topic, timestamp, data) in insertion order, with Python's sqlite3 (no rosbags)."""
    with sqlite3.connect(f"file:{path}?mode=ro", uri=True) as db:
        return [(topic, ts, bytes(data)) for topic, ts, data in db.execute(
            "SELECT topics.name, messages.timestamp, messages.data FROM messages "
            "JOIN topics ON messages.topic_id = topics.id ORDER BY messages.id")]


def read_storage_file_plainly(path: Path) -> list[tuple[str, int, bytes]]:
    return read_mcap_plainly(path) if path.suffix == ".mcap" else read_sqlite_plainly(path)


def sample_messages(count: int) -> list[tuple[str, int, bytes]]:
    """A lockstep-like stream: per step a clock, a state, a command, a reference."""
    out = []
    for k in range(count):
        stamp = k * 1_000_000
        out += [("/clock", stamp, clock(stamp)),
                ("/joint_states", stamp, joint_state(stamp, NAMES, [k * 1e-3, 0.0, -k * 1e-3], None, [0.1, 0, 0])),
                ("/effort_controller/commands", stamp, float_array([0.1 * k, 0.0, 0.0])),
                ("/uarm/controller/reference", stamp, joint_state(stamp, ["joint2"], [0.2]))]
    return out


def metadata(bag: Path) -> dict:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_split_bag_reads_back_message_for_message(tmp_path, storage):
    fake = FakeClock()
    bag = tmp_path / "run"
    writer = SplitBagWriter(bag, CONTRACT_TOPICS, storage=storage, custom_data={"controller": "h2"},
                            split_seconds=1.0, fsync=False, clock=fake)
    written = sample_messages(1500)
    for k, (topic, stamp, data) in enumerate(written):
        if k and k % 1000 == 0:
            fake.now += 0.6  # a split closes every second write burst
        writer.write(topic, stamp, data)
    writer.write("/uarm/controller/phase", 1_499_000_000, phase(3))
    written.append(("/uarm/controller/phase", 1_499_000_000, phase(3)))
    writer.close()

    info = metadata(bag)
    suffix = ".db3" if storage == "sqlite3" else ".mcap"
    assert info["relative_file_paths"] == [f"run_{i}{suffix}" for i in range(3)]
    assert info["message_count"] == len(written) and info["version"] == 9
    assert info["custom_data"]["controller"] == "h2" and info["custom_data"][STATE_KEY] == "complete"
    assert sorted(p.name for p in bag.iterdir()) == sorted(info["relative_file_paths"] + ["metadata.yaml"])

    with Reader(bag) as reader:  # rosbags, the bag directory as one
        assert [(c.topic, t, bytes(d)) for c, t, d in reader.messages()] == sorted_per_file(written, info)
        assert reader.message_count == len(written)
    with AnyReader([bag]) as reader:  # message definitions stored in the bag suffice to decode
        decoded = [reader.deserialize(d, c.msgtype) for c, _, d in reader.messages()
                   if c.topic == "/joint_states"]
        assert [m.position[0] for m in decoded] == pytest.approx([k * 1e-3 for k in range(1500)])
    plain = [m for name in info["relative_file_paths"] for m in read_storage_file_plainly(bag / name)]
    assert plain == written  # every storage file on its own, in write order, bytes unchanged
    for name in info["relative_file_paths"]:  # and each opens alone with rosbags too
        with Reader(bag / name) as reader:
            assert reader.message_count == sum(1 for _ in reader.messages())


def sorted_per_file(written: list[tuple[str, int, bytes]], info: dict) -> list[tuple[str, int, bytes]]:
    """rosbags yields file by file, each file ordered by timestamp (stable)."""
    out, at = [], 0
    for entry in info["files"]:
        chunk = written[at:at + entry["message_count"]]
        out += sorted(chunk, key=lambda m: m[1])
        at += entry["message_count"]
    return out


def test_open_split_is_not_listed_until_closed(tmp_path):
    fake = FakeClock()
    bag = tmp_path / "live"
    writer = SplitBagWriter(bag, CONTRACT_TOPICS, split_seconds=1.0, fsync=False, clock=fake)
    assert metadata(bag)["relative_file_paths"] == [] and metadata(bag)["custom_data"][STATE_KEY] == "recording"
    with Reader(bag) as reader:
        assert reader.message_count == 0
    writer.write("/clock", 0, clock(0))
    assert (bag / WORK_DIR / "live_0").is_dir() and metadata(bag)["relative_file_paths"] == []
    assert not writer.tick()
    fake.now = 1.0
    assert writer.tick()
    assert metadata(bag)["relative_file_paths"] == ["live_0.db3"] and not (bag / WORK_DIR / "live_0").exists()
    writer.write("/clock", 1, clock(1))  # the writer is abandoned here, as by a SIGKILL
    with Reader(bag) as reader:
        assert [t for _, t, _ in reader.messages()] == [0]
    assert metadata(bag)["custom_data"][STATE_KEY] == "recording"


def test_writer_errors(tmp_path):
    (tmp_path / "exists").mkdir()
    with pytest.raises(RecordingError, match="exists already"):
        SplitBagWriter(tmp_path / "exists", CONTRACT_TOPICS)
    with pytest.raises(RecordingError, match="storage must be one of"):
        SplitBagWriter(tmp_path / "a", CONTRACT_TOPICS, storage="rosbag1")
    with pytest.raises(RecordingError, match="unknown to the rosbags"):
        SplitBagWriter(tmp_path / "b", [TopicSpec("/x", "nope_msgs/msg/Nope")])
    writer = SplitBagWriter(tmp_path / "c", CONTRACT_TOPICS, fsync=False)
    with pytest.raises(RecordingError, match="not recorded"):
        writer.write("/tf", 0, b"")
    with pytest.raises(RecordingError, match="negative timestamp"):
        writer.write("/clock", -1, clock(0))
    writer.close()
    writer.close()  # idempotent
    with pytest.raises(RecordingError, match="closed"):
        writer.write("/clock", 0, clock(0))
    assert not any(p.name.startswith(".") for p in (tmp_path / "c").iterdir())


# -- stamping policy -------------------------------------------------------------------------------
def entries_of(bag: Path) -> list[tuple[str, int, bytes]]:
    with Reader(bag) as reader:
        return [(c.topic, t, bytes(d)) for c, t, d in reader.messages()]


def test_plant_time_base(tmp_path):
    recorder = BagRecorder(tmp_path / "plant", CONTRACT_TOPICS, custom_data={"disturbance": "td1"}, fsync=False)
    latched = phase(0)
    assert recorder.record("/uarm/controller/phase", latched) is None  # no plant time yet: held
    assert recorder.record("/joint_states", joint_state(5_000_000, NAMES, [0.0] * 3, None, [0.0] * 3)) == 5_000_000
    assert recorder.record("/effort_controller/commands", float_array([0.1, 0, 0])) == 5_000_000
    assert recorder.record(contract.resolve(contract.DISTURBANCE),
                           float_array([0.5, 0, 0], contract.ARRAY_STAMP_PREFIX + "5000000")) == 5_000_000
    unstamped = float_array([0.5, 0, 0])
    assert recorder.record(contract.resolve(contract.DISTURBANCE), unstamped) == 5_000_000  # unstamped: the latest
    assert recorder.record("/clock", clock(6_000_000)) == 6_000_000
    assert recorder.record("/uarm/controller/reference", joint_state(4_000_000, ["joint2"], [0.1])) == 4_000_000
    # malformed content never raises: the latest plant time, counted
    assert recorder.record(contract.resolve(contract.DISTURBANCE),
                           float_array([0.5, 0, 0], contract.ARRAY_STAMP_PREFIX + "later")) == 6_000_000
    assert recorder.record("/joint_states", b"\x00\x01\x00\x00") == 6_000_000
    summary = recorder.close()
    assert summary.stamp_fallbacks == 2 and summary.message_count == 9
    entries = entries_of(tmp_path / "plant")
    assert ("/uarm/controller/phase", 5_000_000, latched) in entries
    custom = metadata(tmp_path / "plant")["custom_data"]
    assert custom["time_base"] == "plant" and custom["stamp_fallbacks"] == "2" and custom["disturbance"] == "td1"


def test_held_messages_without_any_plant_time_are_written_at_zero(tmp_path):
    recorder = BagRecorder(tmp_path / "noplant", fsync=False)
    recorder.record("/uarm/controller/phase", phase(1))
    assert recorder.pending == 1
    assert recorder.close().stamp_fallbacks == 1
    assert entries_of(tmp_path / "noplant") == [("/uarm/controller/phase", 0, phase(1))]


def test_receive_time_base(tmp_path):
    recorder = BagRecorder(tmp_path / "rx", CONTRACT_TOPICS, time_base="receive", fsync=False)
    assert recorder.record("/joint_states", joint_state(5, NAMES, [0.0] * 3), receive_ns=777) == 777
    recorder.close()
    assert metadata(tmp_path / "rx")["custom_data"]["time_base"] == "receive"


def test_the_background_recorder_writes_what_the_recorder_writes_in_order(tmp_path):
    """The node's writer thread: the same entries (plain sqlite3 read) as recording directly,
    splits included, errors reported instead of raised, everything queued written by close."""
    stream = [(topic, data) for topic, _, data in sample_messages(400)] + [("/uarm/controller/phase", phase(3))]
    direct = BagRecorder(tmp_path / "direct", CONTRACT_TOPICS, fsync=False, split_seconds=3600)
    for topic, data in stream:
        direct.record(topic, data)
    direct.close()
    errors = []
    background = BackgroundRecorder(BagRecorder(tmp_path / "thread", CONTRACT_TOPICS, fsync=False, split_seconds=3600),
                                    on_error=lambda what, error: errors.append((what, type(error))))
    for k, (topic, data) in enumerate(stream):
        background.record(topic, data)
        if k == 700:
            background.tick()
            assert background.flush(10.0)
            assert background.recorder.counts["/clock"] == 176  # written by then
    background.record("/not/recorded", b"")
    summary = background.close()
    assert background.close() is summary  # idempotent
    assert errors == [("/not/recorded", RecordingError)]
    assert summary.message_count == len(stream) and summary.stamp_fallbacks == 0
    assert (read_sqlite_plainly(tmp_path / "thread" / summary.files[0])
            == read_sqlite_plainly(tmp_path / "direct" / "direct_0.db3"))


def test_a_recording_kept_in_memory_holds_what_its_bag_holds_and_reads_back_as_the_bag(tmp_path):
    """``storage="memory"`` (the sweep's runs through the nodes): the same entries as the sqlite3 bag
    read with plain sqlite3, the same custom_data, and ``load_run`` of it equal to ``load_run`` of the
    bag field by field; a reference stamped before a later state (written out of time order) is
    where a bag reader puts it."""
    stream = [(topic, data) for topic, _, data in sample_messages(300)]
    stream += [("/uarm/disturbance", float_array([0.5, 0.0, 0.0], f"{contract.ARRAY_STAMP_PREFIX}{k * 1_000_000}"))
               for k in range(0, 300, 7)]
    stream.insert(40, ("/uarm/controller/phase", phase(1)))
    stream.insert(805, ("/uarm/controller/reference", joint_state(150_000_000, ["joint2"], [0.2])))
    stream.append(("/uarm/controller/phase", phase(3)))
    labels = {"controller": "h2", "disturbance": "td1"}
    on_disk = BagRecorder(tmp_path / "bag", CONTRACT_TOPICS, fsync=False, split_seconds=3600, custom_data=labels)
    in_memory = BagRecorder("<memory>", CONTRACT_TOPICS, storage=MEMORY, split_seconds=3600, custom_data=labels)
    for topic, data in stream:
        on_disk.record(topic, data)
        in_memory.record(topic, data)
    disk_summary, summary = on_disk.close(), in_memory.close()
    assert disk_summary.memory is None and summary.memory is not None and not summary.files
    assert not Path("<memory>").exists()
    assert summary.memory.messages == read_sqlite_plainly(tmp_path / "bag" / disk_summary.files[0])
    assert summary.counts == disk_summary.counts
    assert summary.memory.custom_data == read_custom_data(tmp_path / "bag")
    from uarm_control.scoring.bagdata import load_run
    a, b = load_run(tmp_path / "bag", need_phase=True), load_run(summary.memory, need_phase=True)
    for name in ("joint_names", "phases", "custom_data", "unmatched_references", "reference_phases",
                 "clock_messages"):
        assert getattr(a, name) == getattr(b, name), name
    for name in ("stamps_ns", "position", "effort", "reference", "velocity", "disturbance_torque", "command"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert b.bag == "<memory>" and b.complete
    with pytest.raises(RecordingError, match="closed"):
        in_memory.writer.write("/clock", 0, b"")


def test_plant_time_base_needs_a_plant_clock_topic(tmp_path):
    only_commands = parse_topics(["/effort_controller/commands"])
    with pytest.raises(RecordingError, match="neither /joint_states nor /clock"):
        BagRecorder(tmp_path / "x", only_commands)
    assert not (tmp_path / "x").exists()
    BagRecorder(tmp_path / "y", only_commands, time_base="receive", fsync=False).close()
    with pytest.raises(ValueError, match="time_base"):
        BagRecorder(tmp_path / "z", time_base="wall")


def test_recording_and_scoring_do_not_import_rclpy():
    import subprocess
    import sys

    code = ("import sys, uarm_control.recording, uarm_control.scoring, uarm_control.scoring.plots, "
            "uarm_control.cli.score; print(sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy'))")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout == "[]\n"


@pytest.mark.parametrize("phases, state", [((), "not started"), ((1, 2), "running"), ((1, 2, 3), "done"),
                                            ((1, 255), "faulted")])
def test_the_bag_says_how_far_its_run_got(tmp_path, phases, state):
    """issue 19: four bags cut short said recording_state: complete and nothing else. custom_data
    ``run_state`` follows the recorded /uarm/controller/phase (written with every closed split too)."""
    recorder = BagRecorder(tmp_path / "bag", fsync=False)
    recorder.record("/joint_states", joint_state(0, ["joint1"], [0.0]))
    for value in phases:
        recorder.record("/uarm/controller/phase", phase(value))
    recorder.record("/uarm/controller/phase", b"\x00\x01")  # malformed: stored, says nothing
    recorder.close()
    assert read_custom_data(tmp_path / "bag")[RUN_STATE_KEY] == state


def test_a_re_published_state_is_recorded_once_and_a_run_is_one_file(tmp_path):
    """issue 22: a lockstep plant re-publishes its waiting state (same bytes, same stamp); the bag
    holds one /joint_states per step, and unless asked one storage file however long the run."""
    now = [0.0]
    recorder = BagRecorder(tmp_path / "bag", CONTRACT_TOPICS, fsync=False, clock=lambda: now[0])
    for k in range(50):
        state = joint_state(k * 1_000_000, NAMES, [k * 1e-3, 0.0, 0.0], None, [0.0] * 3)
        for _ in range(1 + k % 3):  # re-published 0, 1 or 2 times
            recorder.record("/joint_states", state)
            recorder.record("/clock", clock(k * 1_000_000))
            now[0] += 0.4  # wall seconds pass: 60 s in all
            recorder.tick()
    # the same stamp with other content is not a re-publication: kept (scoring then refuses the bag)
    assert recorder.record("/joint_states", joint_state(49_000_000, NAMES, [9.0, 0, 0], None, [0.0] * 3)) == 49_000_000
    summary = recorder.close()
    assert summary.counts["/joint_states"] == 51 and summary.counts["/clock"] == 50
    assert summary.republished == 2 * sum(k % 3 for k in range(50))  # states and clock, each repeat
    assert len(summary.files) == 1
    stamps = [t for topic, t, _ in entries_of(tmp_path / "bag") if topic == "/joint_states"]
    assert stamps == [k * 1_000_000 for k in range(50)] + [49_000_000]
