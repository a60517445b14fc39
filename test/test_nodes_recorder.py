"""The ``recorder`` node: in-process, and as its own process stopped by SIGTERM or killed by SIGKILL."""
from __future__ import annotations

import math
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from ros_helpers import Harness
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, UInt8
from test_nodes_plant_process import console_script, stop
from test_recording import read_storage_file_plainly

from uarm_control.contract import (
    ARRAY_STAMP_PREFIX,
    CLOCK,
    COMMANDS,
    DISTURBANCE,
    JOINT_STATES,
    PHASE,
    REFERENCE,
    TOPIC_TYPES,
    resolve,
)
from uarm_control.nodes.common import LATCHED_QOS, stamp_from_ns, stamped_array
from uarm_control.nodes.recorder import RecorderNode, drain
from uarm_control.recording import STATE_KEY, WORK_DIR, RecordingError

NAMES = ["joint1", "joint2", "joint3"]
#: The topics as recorded in the root namespace (the bag's names).
JOINT_STATES, COMMANDS, DISTURBANCE, PHASE, REFERENCE = (resolve(name) for name in (
    JOINT_STATES, COMMANDS, DISTURBANCE, PHASE, REFERENCE))
#: Every contract topic, /clock included (recorded only when asked).
EVERY_TOPIC = list(TOPIC_TYPES)
#: Test publishers keep everything until acknowledged, so nothing is lost before the recorder.
DEEP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def state(k: int) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp_from_ns(k * 1_000_000)
    msg.name = NAMES
    msg.position = [k * 1e-3, 0.5, -k * 1e-3]
    msg.velocity = [0.0, 0.0, 0.0]
    msg.effort = [0.1, 0.0, 0.2]
    return msg


def reference(k: int) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp_from_ns(k * 1_000_000)
    msg.name = ["joint2"]
    msg.position = [0.35]
    return msg


def bag_entries(bag: Path) -> list[tuple[str, int, bytes]]:
    with Reader(bag) as reader:
        return [(c.topic, t, bytes(d)) for c, t, d in reader.messages()]


def custom_data(bag: Path) -> dict[str, str]:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]


class Publishers(Node):
    def __init__(self, context, *, witness: bool = False) -> None:
        super().__init__("recorder_test_publisher", context=context)
        self.states = self.create_publisher(JointState, JOINT_STATES, DEEP_QOS)
        self.commands = self.create_publisher(Float64MultiArray, COMMANDS, DEEP_QOS)
        self.disturbances = self.create_publisher(Float64MultiArray, DISTURBANCE, DEEP_QOS)
        self.references = self.create_publisher(JointState, REFERENCE, DEEP_QOS)
        self.clock = self.create_publisher(Clock, CLOCK, DEEP_QOS)
        self.phase = self.create_publisher(UInt8, PHASE, LATCHED_QOS)
        self.all = [self.states, self.commands, self.disturbances, self.references, self.clock, self.phase]
        #: Raw bytes as any subscriber receives them (rclpy's serialize_message leaves padding bytes
        #: uninitialized, so the recorder's pass-through is compared with what DDS delivers).
        self.witnessed: dict[str, list[bytes]] = {}
        self._own = int(witness)
        for publisher, cls in zip(self.all, [JointState, Float64MultiArray, Float64MultiArray, JointState, Clock,
                                             UInt8]):
            topic = publisher.topic_name
            qos = LATCHED_QOS if topic == PHASE else DEEP_QOS
            self.witnessed[topic] = []
            if witness:
                self.create_subscription(cls, topic, self.witnessed[topic].append, qos, raw=True)

    def matched(self, clock: bool = False) -> bool:
        """The recorder (besides our own witnesses) subscribes every topic (/clock if asked)."""
        return all(p.get_subscription_count() > self._own for p in self.all if clock or p is not self.clock)


@pytest.fixture
def harness(ros_context):
    h = Harness(ros_context)
    yield h
    h.close()


def test_in_process_recorder_stamps_and_passes_bytes_through(harness, tmp_path):
    pubs = harness.add(Publishers(harness.context, witness=True))
    pubs.phase.publish(UInt8(data=1))  # latched before the recorder exists
    bag = tmp_path / "inproc"
    recorder = harness.add(RecorderNode(context=harness.context, parameter_overrides=[
        Parameter("output", value=str(bag)), Parameter("controller", value="hinf"),
        Parameter("disturbance", value="td2"), Parameter("metadata", value=["design_file=d.json"]),
        Parameter("topics", value=EVERY_TOPIC)]))
    assert harness.spin_until(lambda: pubs.matched(clock=True), 20), "recorder subscriptions not matched"
    assert harness.spin_until(lambda: recorder.received >= 1, 10), "latched phase not received"
    expected = [("/uarm/controller/phase", 0, UInt8(data=1))]
    for k in range(30):  # one lockstep step at a time, so cross-topic order is known
        stamp = k * 1_000_000
        step = [(pubs.clock, Clock(clock=stamp_from_ns(stamp)), "/clock"), (pubs.states, state(k), JOINT_STATES),
                (pubs.references, reference(k), REFERENCE),
                (pubs.commands, Float64MultiArray(data=[0.1, 0.0, 0.2]), COMMANDS),
                (pubs.disturbances, stamped_array([0.3, 0.0, 0.0], stamp), DISTURBANCE)]
        for publisher, msg, topic in step:
            target = recorder.received + 1
            publisher.publish(msg)
            expected.append((topic, stamp, msg))
            assert harness.spin_until(lambda target=target: recorder.received >= target, 10), (
                f"{topic} #{k} not received")
    bad = Float64MultiArray(data=[0.3, 0.0, 0.0])
    bad.layout.dim = [MultiArrayDimension(label=ARRAY_STAMP_PREFIX + "soon", size=3, stride=3)]
    target = recorder.received + 1
    pubs.disturbances.publish(bad)  # an unreadable stamp: recorded at the latest plant time, node lives
    assert harness.spin_until(lambda: recorder.received >= target, 10)
    expected.append((DISTURBANCE, 29_000_000, bad))
    summary = recorder.close()
    assert summary.stamp_fallbacks == 1 and recorder.errors == 0
    got = bag_entries(bag)
    assert harness.spin_until(lambda: sum(map(len, pubs.witnessed.values())) >= len(expected), 10)
    for topic, received in pubs.witnessed.items():  # the very bytes DDS delivered
        assert sorted(d for t, _, d in got if t == topic) == sorted(received), topic
    classes = {JOINT_STATES: JointState, REFERENCE: JointState, COMMANDS: Float64MultiArray,
               DISTURBANCE: Float64MultiArray, CLOCK: Clock, PHASE: UInt8}
    decoded = sorted((t, s, repr(deserialize_message(d, classes[t]))) for t, s, d in got)
    assert decoded == sorted((t, s, repr(m)) for t, s, m in expected)
    # the phase arrived before any plant time and was written with the first one (stamp 0)
    assert custom_data(bag)["controller"] == "hinf" and custom_data(bag)["design_file"] == "d.json"
    with AnyReader([bag]) as reader:
        for connection, _, data in reader.messages():
            reader.deserialize(data, connection.msgtype)  # rclpy's CDR decodes with the Jazzy typestore


def test_a_lockstep_plant_run_recorded_and_scored(harness, tmp_path):
    """Plant, a lockstep client publishing commands, references and the phase, and the recorder on
    one executor: the bag's scores equal those computed from the states the client itself saw."""
    from ros_helpers import LockstepProbe

    from uarm_control.nodes.plant import PlantNode
    from uarm_control.scoring import load_run, score_run

    plant = harness.add(PlantNode(context=harness.context))
    enabled = [False]
    published_refs: dict[int, float] = {}

    def policy(msg: JointState):
        if not enabled[0]:
            return None
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        ref = JointState(name=["joint1"], position=[0.2])
        ref.header.stamp = msg.header.stamp
        reference_pub.publish(ref)
        published_refs[stamp] = 0.2
        return [0.3 * math.sin(stamp * 1e-9 * 6.0), 5.0, -0.1]  # joint 2 is passive: its 5.0 is ignored

    probe = harness.add(LockstepProbe(harness.context, policy))
    reference_pub = probe.create_publisher(JointState, REFERENCE, DEEP_QOS)
    phase_pub = probe.create_publisher(UInt8, PHASE, LATCHED_QOS)
    bag = tmp_path / "lockstep"
    recorder = harness.add(RecorderNode(context=harness.context, parameter_overrides=[
        Parameter("output", value=str(bag)), Parameter("controller", value="ct"),
        Parameter("disturbance", value="none")]))
    assert harness.spin_until(lambda: plant.count_subscribers(JOINT_STATES) >= 2 and
                              reference_pub.get_subscription_count() >= 1 and
                              phase_pub.get_subscription_count() >= 1, 20)
    phase_pub.publish(UInt8(data=1))
    enabled[0] = True
    probe.gate.forget()  # answer the waiting state when the plant re-publishes it
    assert harness.spin_until(lambda: plant.steps_taken >= 1000, 60), "lockstep run did not advance"
    enabled[0] = False
    harness.spin_for(0.2)
    recorder.close()
    states = probe.states
    stamps = sorted({m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in states})
    by_stamp = {m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec: m for m in states}
    e_tau = sum(sum(abs(x) for x in by_stamp[b].effort) * (b - a) * 1e-9 for a, b in zip(stamps, stamps[1:]))
    sq = sum((published_refs[b] - by_stamp[b].position[0]) ** 2 * (b - a) * 1e-9
             for a, b in zip(stamps, stamps[1:]) if b in published_refs)
    run = load_run(bag, need_phase=True)
    score = score_run(run)
    assert run.stamps_ns.tolist() == stamps  # every state the client saw, none twice
    assert score.E_tau == pytest.approx(e_tau, rel=1e-12) and score.E_tau > 0.1
    assert score.L2_deg == pytest.approx(math.degrees(math.sqrt(sq / ((stamps[-1] - stamps[0]) * 1e-9))), rel=1e-12)
    assert score.missing_periods == 0 and run.phases[0][1] == 1
    assert all(row[1] == 0.0 for row in run.effort)  # the passive joint's effort


def test_drain_takes_what_is_queued_at_stop(harness, tmp_path):
    """What DDS has acknowledged but the executor has not yet taken is written before closing."""
    pubs = harness.add(Publishers(harness.context))
    recorder = harness.add(RecorderNode(context=harness.context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "drain"))]))
    assert harness.spin_until(pubs.matched, 20)
    for k in range(2000):
        pubs.states.publish(state(k))
    assert pubs.states.wait_for_all_acked(rclpy_duration(30.0))
    assert recorder.received == 0  # all queued, none taken: the executor has not spun
    drain(harness.executor, recorder)
    assert recorder.close().counts[JOINT_STATES] == 2000


def test_bad_parameters_are_refused(ros_context, tmp_path):
    (tmp_path / "taken").mkdir()
    cases = [({"output": str(tmp_path / "taken")}, RecordingError, "exists already"),
             ({"output": str(tmp_path / "a"), "storage": "bag1"}, RecordingError, "storage"),
             # in memory is for an in-process harness (in_memory=True): a node's memory is gone when it exits
             ({"output": str(tmp_path / "m"), "storage": "memory"}, RecordingError, "one of mcap, sqlite3"),
             ({"output": str(tmp_path / "b"), "topics": ["/tf"]}, ValueError, "not a contract topic"),
             ({"output": str(tmp_path / "c"), "time_base": "wall"}, ValueError, "time_base"),
             ({"output": str(tmp_path / "d"), "metadata": ["novalue"]}, ValueError, "key=value")]
    for values, error, text in cases:
        with pytest.raises(error, match=text):
            RecorderNode(context=ros_context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


# -- as its own process -------------------------------------------------------------------------------
def start_recorder(domain_id: int, *params: str) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    args = [str(console_script("recorder")), "--ros-args"]
    for param in params:
        args += ["-p", param]
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def terminate(process: subprocess.Popen, sig: int) -> tuple[int, str]:
    """Send ``sig`` once and wait for the exit (``stop`` only cleans up if it hangs)."""
    process.send_signal(sig)
    try:
        process.wait(timeout=20)
    finally:
        code, output = stop(process)
    return code, output


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_sigterm_loses_nothing(domain_id, harness, tmp_path, storage):
    bag = tmp_path / "term"
    process = start_recorder(domain_id, f"output:={bag}", f"storage:={storage}", "controller:=h2",
                             "split_seconds:=0.5")
    try:
        pubs = harness.add(Publishers(harness.context))
        assert harness.spin_until(pubs.matched, 30), "the recorder process did not subscribe"
        n = 3000
        sent = []
        for k in range(n):  # as fast as Python publishes: a burst the recorder must queue, not drop
            msg = state(k)
            pubs.states.publish(msg)
            sent.append(repr(msg))
        pubs.phase.publish(UInt8(data=2))
        pubs.commands.publish(Float64MultiArray(data=[1.0, 2.0, 3.0]))
        for publisher in pubs.all:
            assert publisher.wait_for_all_acked(rclpy_duration(30.0)), "messages not acknowledged"
    finally:
        code, output = terminate(process, signal.SIGTERM)
    assert code == 0, output
    entries = bag_entries(bag)
    states = [repr(deserialize_message(d, JointState)) for topic, _, d in entries if topic == JOINT_STATES]
    assert states == sent, f"{len(states)} of {n} states back; {output}"
    assert [t for topic, t, _ in entries if topic == JOINT_STATES] == [k * 1_000_000 for k in range(n)]
    assert sum(1 for topic, _, _ in entries if topic in (PHASE, COMMANDS)) == 2
    assert custom_data(bag)[STATE_KEY] == "complete" and not (bag / WORK_DIR).exists()
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    plain = [m for name in info["relative_file_paths"] for m in read_storage_file_plainly(bag / name)]
    assert sorted(plain) == sorted(entries)
    assert "closed" in output


def rclpy_duration(seconds: float):
    from rclpy.duration import Duration

    return Duration(seconds=seconds)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_sigkill_loses_at_most_the_last_two_seconds(domain_id, harness, tmp_path, storage):
    bag = tmp_path / "kill"
    process = start_recorder(domain_id, f"output:={bag}", f"storage:={storage}", "split_seconds:=1.0")
    try:
        pubs = harness.add(Publishers(harness.context))
        assert harness.spin_until(pubs.matched, 30), "the recorder process did not subscribe"
        sent_at: list[float] = []
        start = time.monotonic()
        k = 0
        while time.monotonic() - start < 3.5:  # ~500 states/s for 3.5 s, then SIGKILL mid-stream
            pubs.states.publish(state(k))
            sent_at.append(time.monotonic())
            k += 1
            time.sleep(0.002)
        killed_at = time.monotonic()
        terminate(process, signal.SIGKILL)
    finally:
        stop(process)
    with Reader(bag) as reader:  # what is listed is readable
        stamps = [leading_stamp(d) for c, _, d in reader.messages() if c.topic == JOINT_STATES]
    assert stamps == list(range(len(stamps))), "not an unbroken prefix of what was published"
    old_enough = sum(1 for t in sent_at if t <= killed_at - 2.0)
    assert len(stamps) >= old_enough, f"lost messages older than 2 s: kept {len(stamps)}, needed {old_enough}"
    assert custom_data(bag)[STATE_KEY] == "recording" and (bag / WORK_DIR).exists()
    print(f"SIGKILL ({storage}): published {k}, kept {len(stamps)}, lost the last "
          f"{killed_at - sent_at[len(stamps) - 1] if stamps else float('nan'):.2f} s")


def leading_stamp(data: bytes) -> int:
    from uarm_control.recording.cdr import leading_time_ns

    return leading_time_ns(data) // 1_000_000


def test_process_refuses_an_existing_output(domain_id, tmp_path):
    (tmp_path / "taken").mkdir()
    process = start_recorder(domain_id, f"output:={tmp_path / 'taken'}")
    try:
        process.wait(timeout=30)  # exits by itself
    finally:
        code, output = stop(process)
    assert code == 2 and "exists already" in output, output
