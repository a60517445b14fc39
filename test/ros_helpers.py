"""Helpers for in-process ROS tests: one executor per test, probes that play lockstep client."""
from __future__ import annotations

import time
from collections.abc import Callable

from rcl_interfaces.msg import Log
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from uarm_control.contract import COMMANDS, DISTURBANCE, JOINT_STATES
from uarm_control.nodes.common import RELIABLE_QOS, make_executor, ns_from_stamp
from uarm_control.nodes.controller import GRAPH_CHECK_PERIOD
from uarm_control.sim.lockstep import StampGate


def _participant_lease_s() -> float:
    """The shipped Fast DDS profile's participant lease (s), read from the profile itself."""
    import xml.etree.ElementTree as ET
    from importlib.resources import files

    root = ET.fromstring(files("uarm_control").joinpath("fastdds_localhost.xml").read_text())
    lease = next(e for e in root.iter() if e.tag.endswith("leaseDuration"))
    sec = next(e for e in lease if e.tag.endswith("sec"))
    nanosec = next(e for e in lease if e.tag.endswith("nanosec"))
    return int(sec.text or 0) + int(nanosec.text or 0) * 1e-9


#: How soon a killed plant's absence faults the controller, wall time: the profile's participant
#: lease (2 s), the controller's graph check (``GRAPH_CHECK_PERIOD``, 0.1 s), and a margin for a
#: loaded 2-core machine. Quiet, the chain takes 2.0–2.5 s; in a CI clone with both suite workers
#: running node processes it once took 3.27 s (2026-12-24), 1.2 s beyond lease and check, so the
#: margin is twice that.
DEAD_PLANT_BOUND_S = _participant_lease_s() + GRAPH_CHECK_PERIOD + 2.4


class Harness:
    """Nodes spun by one executor; ``close`` destroys them all."""

    def __init__(self, context) -> None:
        self.context = context
        self.executor = make_executor(context)
        self.nodes: list[Node] = []

    def add(self, node: Node) -> Node:
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def call(self, client, request, timeout: float = 10.0):
        assert client.wait_for_service(timeout_sec=timeout), f"service {client.srv_name} not available"
        future = client.call_async(request)
        assert self.spin_until(future.done, timeout), f"no answer from {client.srv_name}"
        return future.result()

    def close(self) -> None:
        for node in reversed(self.nodes):
            node.destroy_node()
        self.executor.shutdown()


def stamp_seconds(msg: JointState) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


class LockstepProbe(Node):
    """Records each new plant state and answers it with ``policy(state)`` (``None``: no answer).

    A state that comes before the plant's command subscription has matched ours is left for its
    re-publication (lockstep plants send a waiting state again): an answer published then would be
    lost, and the plant would wait for it for ever."""

    def __init__(self, context, policy: Callable[[JointState], list[float] | None], name: str = "probe",
                 topic: str = COMMANDS) -> None:
        super().__init__(name, context=context)
        self.policy = policy
        self.gate = StampGate()
        self.states: list[JointState] = []
        self.all_messages = 0
        self.publisher = self.create_publisher(Float64MultiArray, topic, RELIABLE_QOS)
        self.create_subscription(JointState, JOINT_STATES, self._on_state, RELIABLE_QOS)

    def _on_state(self, msg: JointState) -> None:
        self.all_messages += 1
        if self.publisher.get_subscription_count() == 0:
            return  # the plant does not hear us yet: answer this stamp when it is re-published
        if not self.gate.first_time(ns_from_stamp(msg.header.stamp)):
            return
        self.states.append(msg)
        command = self.policy(msg)
        if command is not None:
            self.publisher.publish(Float64MultiArray(data=list(command)))


class RosoutWatcher(Node):
    """Collects /rosout records (level, node name, message)."""

    def __init__(self, context) -> None:
        super().__init__("rosout_watcher", context=context)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.records: list[tuple[int, str, str]] = []
        self.create_subscription(Log, "/rosout", lambda m: self.records.append((m.level, m.name, m.msg)), qos)

    def errors_from(self, node_name: str) -> list[str]:
        return [msg for level, name, msg in self.records if level >= Log.ERROR and name == node_name]


__all__ = ["Harness", "LockstepProbe", "RosoutWatcher", "stamp_seconds", "DISTURBANCE"]
