"""The plant node ``uarm_plant`` in-process: lockstep, realtime, services, bad input."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from reference_dynamics import uarm2_reference
from ros_helpers import LockstepProbe, RosoutWatcher, stamp_seconds
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from uarm_control.contract import (
    CLOCK,
    COMMANDS,
    DISTURBANCE,
    JOINT_STATES,
    RESET_SERVICE,
    brake_service,
    motor_service,
)
from uarm_control.nodes.common import RELIABLE_QOS, ns_from_stamp, stamped_array
from uarm_control.nodes.plant import PlantNode
from uarm_control.sim.config import RigConfig
from uarm_control.sim.lockstep import StampGate
from uarm_control.sim.rig import RigSimulator

RNG = np.random.default_rng(3)


def make_plant(harness, **parameters) -> PlantNode:
    overrides = [Parameter(name, value=value) for name, value in parameters.items()]
    return harness.add(PlantNode(context=harness.context, parameter_overrides=overrides))


def reference_rk4(ref, q, qd, tau, period, substeps=4):
    """One period of the independent reference model, classical RK4 with fine steps."""
    h = period / substeps
    for _ in range(substeps):
        def f(x):
            return np.r_[x[3:], ref.acceleration(x[:3], x[3:], tau)]
        x = np.r_[q, qd]
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        q, qd = x[:3], x[3:]
    return q, qd


def test_lockstep_accelerations_match_independent_model(harness):
    make_plant(harness, ideal=True, configuration="AAA", initial_positions=[0.3, -0.6, 0.9])
    commands = {}

    def policy(state):
        k = len(commands)
        tau = [0.3 * math.sin(0.05 * k) + 0.1, -0.2 * math.cos(0.07 * k), 0.05 * math.sin(0.11 * k)]
        commands[stamp_seconds(state)] = tau
        return tau if k < 400 else None

    probe = harness.add(LockstepProbe(harness.context, policy))
    assert harness.spin_until(lambda: len(probe.states) >= 401, 30)
    ref = uarm2_reference()
    states = probe.states
    assert [round(stamp_seconds(s), 9) for s in states[:3]] == [0.0, 0.001, 0.002]
    checked = 0
    for k in range(0, 400, 20):  # the reference is slow: every 20th period
        s0, s1 = states[k], states[k + 1]
        q, qd = np.array(s0.position), np.array(s0.velocity)
        tau = commands[stamp_seconds(s0)]
        assert list(s1.effort) == pytest.approx(tau, abs=0)  # ideal: applied = commanded
        _, qd_ref = reference_rk4(ref, q, qd, np.array(tau), 1e-3)
        a_node = (np.array(s1.velocity) - qd) / 1e-3
        a_ref = (qd_ref - qd) / 1e-3
        assert np.allclose(a_node, a_ref, rtol=1e-6, atol=1e-6), (k, a_node, a_ref)
        checked += 1
    assert checked == 20 and np.abs(states[-1].velocity).max() > 0.5  # it really moved


def test_passive_joint_commands_ignored_and_reset(harness):
    make_plant(harness, initial_positions=[0.0, 0.3, 0.0])  # APA, non-ideal
    runs: list[list[JointState]] = []
    junk = {"value": 0.0}

    def policy(state):
        if stamp_seconds(probe.states[0]) != 0.0:
            # a state re-published before the reset took effect, arriving after it: not this run's
            probe.states.clear()
            return None
        k = len(probe.states)
        if k > 300:
            return None
        return [0.2 * math.sin(0.02 * k), junk["value"], -0.05]

    probe = harness.add(LockstepProbe(harness.context, policy))
    reset = probe.create_client(Trigger, RESET_SERVICE)
    for value in (0.0, 1e6, math.nan):
        probe.states.clear()
        probe.gate.forget()
        junk["value"] = value
        response = harness.call(reset, Trigger.Request())
        assert response.success, response.message
        assert harness.spin_until(lambda: len(probe.states) > 300, 30)
        runs.append(list(probe.states))
    first = runs[0]
    assert stamp_seconds(first[0]) == 0.0 and list(first[0].position) == pytest.approx([0.0, 0.3, 0.0], abs=2e-4)
    for run in runs[1:]:
        for a, b in zip(first, run):
            assert stamp_seconds(a) == stamp_seconds(b)
            assert list(a.position) == list(b.position) and list(a.velocity) == list(b.velocity)
            assert b.effort[1] == 0.0
    assert abs(first[-1].position[1] - 0.3) > 1e-3  # the passive joint moved through the coupling


def test_braked_joint_holds_while_others_are_driven(harness):
    plant = make_plant(harness, brakes_engaged="joint2", configuration="AAA", initial_positions=[0.1, 0.4, -0.2])
    probe = harness.add(LockstepProbe(harness.context,
                                      lambda s: [0.5, 1.5, -0.1] if len(probe.states) < 500 else None))
    assert harness.spin_until(lambda: len(probe.states) >= 500, 30)
    held = probe.states[0].position[1]
    assert all(s.position[1] == held and s.velocity[1] == 0.0 for s in probe.states)
    assert plant.sim.q[1] == 0.4 and plant.sim.qd[1] == 0.0
    assert abs(probe.states[-1].position[0] - 0.1) > 0.05
    assert probe.states[-1].effort[1] == 1.5  # the motor still pushes against the brake


def test_brake_service_answers_after_engagement(harness):
    plant = make_plant(harness, configuration="AAA")  # non-ideal: 15 ms engage, 10 ms release
    probe = harness.add(LockstepProbe(harness.context, lambda s: [0.0, 0.8, 0.0]))
    assert harness.spin_until(lambda: len(probe.states) > 50, 10)
    brake = probe.create_client(SetBool, brake_service("joint2"))
    assert brake.wait_for_service(timeout_sec=5)
    t_request = plant.sim.time
    future = brake.call_async(SetBool.Request(data=True))
    assert harness.spin_until(future.done, 10)
    response = future.result()
    assert response.success, response.message
    t_engaged = float(response.message.split("t=")[1].split(" ")[0])
    assert t_engaged >= t_request + 0.015 - 1e-9
    assert plant.sim.brake_state(1)
    engaged_at = len(probe.states)
    assert harness.spin_until(lambda: len(probe.states) > engaged_at + 100, 10)
    after = [s.position[1] for s in probe.states if stamp_seconds(s) > t_engaged]
    assert len(set(after)) == 1  # held
    before = [s.position[1] for s in probe.states if stamp_seconds(s) <= t_request]
    assert before[-1] != before[0]  # it was moving before
    release = harness.call(brake, SetBool.Request(data=False))
    assert release.success and not plant.sim.brake_state(1)
    n0 = len(probe.states)
    assert harness.spin_until(lambda: len(probe.states) > n0 + 50, 10)
    assert probe.states[-1].position[1] != after[0]  # moving again


def test_motor_service_disables_and_enables(harness):
    make_plant(harness, configuration="AAA")
    probe = harness.add(LockstepProbe(harness.context, lambda s: [0.5, 0.5, 0.5]))
    motor = probe.create_client(SetBool, motor_service("joint1"))
    assert harness.spin_until(lambda: len(probe.states) > 5, 10)
    off = harness.call(motor, SetBool.Request(data=False))
    assert off.success and "disabled" in off.message
    n0 = len(probe.states)
    assert harness.spin_until(lambda: len(probe.states) > n0 + 5, 10)
    assert list(probe.states[-1].effort) == [0.0, 0.5, 0.5]
    assert harness.call(motor, SetBool.Request(data=True)).success
    n0 = len(probe.states)
    assert harness.spin_until(lambda: len(probe.states) > n0 + 5, 10)
    assert list(probe.states[-1].effort) == [0.5, 0.5, 0.5]


def test_malformed_commands_rejected_with_logged_error(harness):
    watcher = harness.add(RosoutWatcher(harness.context))
    plant = make_plant(harness)
    sender = harness.add(Node("sender", context=harness.context))
    pub = sender.create_publisher(Float64MultiArray, COMMANDS, RELIABLE_QOS)
    states = []
    sender.create_subscription(JointState, JOINT_STATES, states.append, RELIABLE_QOS)
    assert harness.spin_until(lambda: pub.get_subscription_count() > 0 and states, 10)
    for count, bad in enumerate(([0.1, 0.2], [0.1, 0.2, 0.3, 0.4], [math.nan, 0.0, 0.0], [0.0, 0.0, math.inf]), 1):
        pub.publish(Float64MultiArray(data=bad))  # one at a time: commands keep only the newest (depth 1)
        assert harness.spin_until(lambda count=count: plant.rejected_messages == count, 10)
    assert harness.spin_until(lambda: watcher.errors_from("uarm_plant"), 10)
    assert "rejected message on /effort_controller/commands" in watcher.errors_from("uarm_plant")[0]
    assert plant.steps_taken == 0 and plant.sim.step_index == 0
    pub.publish(Float64MultiArray(data=[0.1, math.nan, 0.1]))  # NaN on the passive joint is ignored
    assert harness.spin_until(lambda: plant.steps_taken == 1, 10)
    pub.publish(Float64MultiArray(data=[0.1, 0.0, 0.1]))
    assert harness.spin_until(lambda: plant.steps_taken == 2, 10)
    assert plant.rejected_messages == 4


def test_lockstep_republishes_waiting_state_with_same_stamp_and_clock(harness):
    make_plant(harness)
    listener = harness.add(Node("listener", context=harness.context))
    states, clocks = [], []
    listener.create_subscription(JointState, JOINT_STATES, states.append, RELIABLE_QOS)
    listener.create_subscription(Clock, CLOCK, clocks.append, RELIABLE_QOS)
    assert harness.spin_until(lambda: len(states) >= 3 and clocks, 5)
    stamps = {(s.header.stamp.sec, s.header.stamp.nanosec) for s in states}
    assert stamps == {(0, 0)}  # it never advanced without a command
    assert (clocks[-1].clock.sec, clocks[-1].clock.nanosec) == (0, 0)


class LateDisturbance(Node):
    """Answers each new state with a stamped disturbance, 5 ms of wall time later."""

    def __init__(self, context, formula):
        super().__init__("late_disturbance", context=context)
        self.formula, self.gate, self.pending, self.sent = formula, StampGate(), [], {}
        self.publisher = self.create_publisher(Float64MultiArray, DISTURBANCE, RELIABLE_QOS)
        self.create_subscription(JointState, JOINT_STATES, self._on_state, RELIABLE_QOS)
        self.create_timer(0.001, self._flush)

    def _on_state(self, msg):
        stamp = ns_from_stamp(msg.header.stamp)
        if self.gate.first_time(stamp):
            value = self.formula(stamp * 1e-9)
            self.sent[stamp] = value
            self.pending.append((time.monotonic() + 0.005, stamped_array(value, stamp)))

    def _flush(self):
        while self.pending and self.pending[0][0] <= time.monotonic():
            self.publisher.publish(self.pending.pop(0)[1])


def test_lockstep_applies_each_steps_disturbance_exactly(harness):
    """The disturbance answer to state k arrives late; the plant waits for it and applies it to step k."""
    plant = make_plant(harness, configuration="APA", brakes_engaged="joint3")
    commands = {}

    def command(state):
        if len(commands) >= 200:
            return None
        k = len(commands)
        commands[ns_from_stamp(state.header.stamp)] = [0.1 * math.sin(0.03 * k), 0.0, 0.0]
        return commands[ns_from_stamp(state.header.stamp)]

    disturbance = harness.add(LateDisturbance(harness.context, lambda t: [0.4 * math.cos(20 * t), 0.0, 0.0]))
    assert harness.spin_until(lambda: plant.rules.stamped_disturbance_seen, 10)  # it answered state 0
    probe = harness.add(LockstepProbe(harness.context, command))
    assert harness.spin_until(lambda: len(probe.states) > 200, 60)
    # Replay the same inputs on a bare simulator: identical states only if step k used disturbance k.
    sim = RigSimulator(RigConfig(), configuration="APA", brakes_engaged=["joint3"])
    for k in range(200):
        stamp = ns_from_stamp(probe.states[k].header.stamp)
        m = sim.step(commands[stamp], disturbance.sent[stamp])
        assert list(probe.states[k + 1].position) == m.position.tolist(), k
    assert disturbance.sent[0] == [0.4, 0.0, 0.0]


def test_realtime_mode_steps_on_the_wall_clock_with_watchdog(harness):
    plant = make_plant(harness, mode="realtime", rate_hz=200.0, configuration="AAA", watchdog_timeout=0.1)
    sending = {"on": True}
    probe = harness.add(LockstepProbe(harness.context, lambda s: [0.3, 0.0, 0.0] if sending["on"] else None))
    assert harness.spin_until(lambda: len(probe.states) > 5, 10)
    first, wall = len(probe.states), time.monotonic()
    harness.spin_for(1.0)
    wall = time.monotonic() - wall
    n = len(probe.states) - first
    stamps = [ns_from_stamp(s.header.stamp) for s in probe.states]
    spacing = np.diff(stamps)
    assert np.all(spacing > 0) and np.all(spacing % 5_000_000 == 0)  # whole periods of plant time
    # plant time follows the wall clock: never ahead of it; behind it by at most the delivery delay
    # of the newest state (0.5 s allowed: a loaded 2-core machine)
    plant_span = (stamps[-1] - stamps[first - 1]) * 1e-9
    assert wall - 0.5 <= plant_span <= wall + 0.05, (plant_span, wall)
    # at most one state per period (200 Hz); at least a tenth of them delivered under load
    assert 0.1 * 200 * wall <= n <= plant_span / 0.005 + 1, (n, plant_span)
    assert probe.states[-1].effort[0] == 0.3
    sending["on"] = False
    stopped = time.monotonic()
    # watchdog: zero torque once 0.1 s of the plant's clock passed without a command
    assert harness.spin_until(lambda: probe.states[-1].effort[0] == 0.0, 10)
    assert time.monotonic() - stopped >= 0.1
    # every period of plant time is a tick of the stepping thread or a counted miss (under load a
    # tick steps several periods; a threshold on ticks alone failed here beside six busy processes)
    accounted = plant.realtime_stats.ticks + plant.realtime_stats.missed_periods
    assert accounted >= round(plant_span / 0.005) and plant.realtime_stats.ticks > 0
