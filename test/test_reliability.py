"""Faults, bad input and crashes (docs/reliability.md: every row names its test here)."""
from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import DEAD_PLANT_BOUND_S, Harness, LockstepProbe
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt8
from std_srvs.srv import SetBool, Trigger

from uarm_control.contract import (
    ACTUATORS,
    COMMANDS,
    DIAGNOSTICS,
    DISTURBANCE,
    JOINT_STATES,
    PHASE,
    RESET_SERVICE,
    Phase,
    brake_service,
    motor_service,
)
from uarm_control.experiment import ExperimentParameters
from uarm_control.harness.domain import LOCK_DIR, private_domain
from uarm_control.harness.inprocess import RunSpec, overrides, run_experiment
from uarm_control.harness.processes import NodeProcesses, stop_process
from uarm_control.nodes.common import (
    INPUT_QOS,
    LATCHED_QOS,
    RELIABLE_QOS,
    ns_from_stamp,
    stamped_array,
)
from uarm_control.nodes.controller import ControllerNode
from uarm_control.nodes.plant import PlantNode
from uarm_control.sim.config import RigConfig
from uarm_control.sim.lockstep import AnswerVerdict, LockstepRules, checked_command, checked_disturbance
from uarm_control.sim.rig import RigSimulator

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENT_PLANT = {"brakes_engaged": "joint3"}
RNG = np.random.default_rng(2026)


# -- the rig core ------------------------------------------------------------------------------------
@pytest.mark.parametrize("disturbance", [1e20, 1e308])
def test_a_runaway_stops_the_rig_instead_of_killing_it(disturbance):
    sim = RigSimulator(RigConfig(), configuration="APA", brakes_engaged=["joint3"])
    q_before = sim.q.tolist()
    sim.advance([0.0, 0.0, 0.0], [disturbance, 0.0, 0.0])
    assert sim.estop_cause  # the cause: an arithmetic error, a non-finite state or the speed limit
    assert sim.q.tolist() == q_before and np.all(sim.qd == 0.0) and np.all(sim.held)
    for _ in range(10):  # stopped: time goes on, nothing moves, no torque
        sim.advance([2.0, 0.0, 2.0], [0.5, 0.0, 0.0])
    assert sim.step_index == 11 and sim.q.tolist() == q_before and sim.measurement().effort.tolist() == [0.0] * 3
    sim.reset()
    assert sim.estop_cause is None and sim.step([0.1, 0.0, 0.0]).effort[0] == pytest.approx(0.1)


def test_malformed_and_oversized_inputs_are_refused_whole():
    mask, largest = [1.0, 0.0, 1.0], [20.0, 20.0, 20.0]
    assert checked_command([19.0, float("nan"), -19.0], mask, largest) == [19.0, 0.0, -19.0]
    for bad in ([21.0, 0.0, 0.0], [0.0, 0.0, -1e20], [0.0, 0.0], [float("inf"), 0.0, 0.0]):
        with pytest.raises(ValueError):
            checked_command(bad, mask, largest)
    assert checked_disturbance([99.0, 0.0, 0.0], 3, 100.0) == [99.0, 0.0, 0.0]
    for bad in ([1e20, 0, 0], [0, 0, 1e308], [float("nan"), 0, 0], [0, 0]):
        with pytest.raises(ValueError):
            checked_disturbance(bad, 3, 100.0)


def test_a_stale_command_is_ignored_by_the_lockstep_rules():
    rules = LockstepRules(RigSimulator(RigConfig(), configuration="APA"))
    rules.offer_command([0.1, 0.0, 0.0], 0)
    rules.advance_if_ready(0)
    assert rules.offer_command([0.5, 0.0, 0.0], 0) is AnswerVerdict.OTHER_STEP  # answers state 0 again
    assert rules.advance_if_ready(0) is None and rules.sim.step_index == 1


class Flooder(Node):
    """Publishes malformed messages on every input topic of the plant and the controller."""

    def __init__(self, context, counts: dict[str, int] | None = None, limit: int | None = None, on_done=None):
        super().__init__("flooder", context=context)
        self.counts = counts if counts is not None else {COMMANDS: 0, DISTURBANCE: 0, JOINT_STATES: 0, ACTUATORS: 0}
        self.running = True
        self.limit = limit  # stop once every topic had this many (None: until told), then call on_done
        self.on_done = on_done
        self.pubs = {COMMANDS: self.create_publisher(Float64MultiArray, COMMANDS, RELIABLE_QOS),
                     DISTURBANCE: self.create_publisher(Float64MultiArray, DISTURBANCE, RELIABLE_QOS),
                     JOINT_STATES: self.create_publisher(JointState, JOINT_STATES, RELIABLE_QOS),
                     ACTUATORS: self.create_publisher(JointState, ACTUATORS, RELIABLE_QOS)}
        self.create_timer(0.002, self._burst)

    def _burst(self):
        if self.running and self.limit is not None and min(self.counts.values()) >= self.limit:
            self.running = False
            if self.on_done is not None:
                self.on_done()
        if not self.running:
            return
        for _ in range(25):
            n = int(RNG.integers(0, 6))
            values = RNG.choice([np.nan, np.inf, -np.inf, 1e20, -1e308, 0.5], size=n).tolist()
            array = Float64MultiArray(data=values if n != 3 else [float("nan")] * 3)
            for topic in (COMMANDS, DISTURBANCE):
                self.pubs[topic].publish(array)
                self.counts[topic] += 1
            junk = JointState(name=["joint1", "joint2"] if n % 2 else ["x"] * n, position=values,
                              velocity=values[:1])
            junk.header.stamp.sec = int(RNG.integers(0, 1000))
            junk.header.frame_id = "resets=x"
            for topic in (JOINT_STATES, ACTUATORS):
                self.pubs[topic].publish(junk)
                self.counts[topic] += 1



#: A foreign process that sends N malformed messages on each input topic of the plant and the
#: controller (as :class:`Flooder`), as fast as it can once a subscriber is there, then exits.
FLOOD_SCRIPT = """
import sys, numpy as np, rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from uarm_control.contract import ACTUATORS, COMMANDS, DISTURBANCE, JOINT_STATES
from uarm_control.network import localhost_only
from uarm_control.nodes.common import RELIABLE_QOS
localhost_only()
rclpy.init()
node = rclpy.create_node("foreign_flooder")
arrays = [node.create_publisher(Float64MultiArray, t, RELIABLE_QOS) for t in (COMMANDS, DISTURBANCE)]
states = [node.create_publisher(JointState, t, RELIABLE_QOS) for t in (JOINT_STATES, ACTUATORS)]
rng = np.random.default_rng(1)
while min(p.get_subscription_count() for p in arrays + states[:1]) == 0:
    rclpy.spin_once(node, timeout_sec=0.05)
for k in range(int(sys.argv[1])):
    n = int(rng.integers(0, 6))
    values = rng.choice([np.nan, np.inf, -np.inf, 1e20, -1e308, 0.5], size=n).tolist()
    array = Float64MultiArray(data=values if n != 3 else [float("nan")] * 3)
    junk = JointState(name=["joint1", "joint2"] if n % 2 else ["x"] * n, position=values, velocity=values[:1])
    junk.header.stamp.sec = int(rng.integers(0, 1000))
    junk.header.frame_id = "resets=x"
    for p in arrays:
        p.publish(array)
    for p in states:
        p.publish(junk)
node.destroy_node()
rclpy.shutdown()
"""


# -- the plant node ------------------------------------------------------------------------------------
def _diagnostics(harness, timeout=5.0):
    """The next ``/diagnostics`` status of the plant: ``(status, {key: value})``."""
    got: list[DiagnosticArray] = []
    node = harness.add(Node(f"diag_{len(harness.nodes)}", context=harness.context))
    node.create_subscription(DiagnosticArray, DIAGNOSTICS, got.append, RELIABLE_QOS)
    assert harness.spin_until(lambda: got, timeout), "no /diagnostics"
    status = got[-1].status[0]
    return status, {kv.key: kv.value for kv in status.values}


def test_realtime_plant_survives_a_huge_disturbance_with_an_emergency_stop(harness):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(
        {"mode": "realtime", "max_disturbance": 1e300, "brakes_engaged": "joint3"})))
    states: list[JointState] = []
    listener = harness.add(Node("listener", context=harness.context))
    listener.create_subscription(JointState, JOINT_STATES, states.append, RELIABLE_QOS)
    pub = listener.create_publisher(Float64MultiArray, DISTURBANCE, RELIABLE_QOS)
    assert harness.spin_until(lambda: len(states) > 50, 10)
    pub.publish(Float64MultiArray(data=[1e20, 0.0, 0.0]))
    assert harness.spin_until(lambda: plant.sim.estop_cause is not None, 5)
    count = len(states)
    # still publishing after the stop (500 more states; however long a loaded machine takes)
    assert harness.spin_until(lambda: len(states) - count >= 500, 30), len(states) - count
    assert all(np.all(np.isfinite(s.position)) for s in states[count:])
    status, values = _diagnostics(harness)
    assert status.level == DiagnosticStatus.ERROR and status.message.startswith("emergency stop")
    assert values["emergency stop"] == plant.sim.estop_cause
    reset = listener.create_client(Trigger, RESET_SERVICE)
    assert harness.call(reset, Trigger.Request()).success
    assert plant.sim.estop_cause is None


def test_lockstep_plant_ignores_stale_answers_and_reports_two_command_publishers(harness):
    plant = harness.add(PlantNode(context=harness.context))
    probe = harness.add(LockstepProbe(harness.context, lambda s: [0.0, 0.0, 0.0]))  # answers zeros
    other = harness.add(Node("second_controller", context=harness.context))
    stale = other.create_publisher(Float64MultiArray, COMMANDS, RELIABLE_QOS)
    assert harness.spin_until(lambda: plant.steps_taken >= 20, 10)
    for _ in range(5):
        stale.publish(stamped_array([1.0, 0.0, 1.0], 0))  # answers state 0, long gone
    assert harness.spin_until(lambda: plant.stale_answers >= 5, 5)
    harness.spin_for(0.3)
    assert all(list(s.effort) == [0.0, 0.0, 0.0] for s in probe.states)  # never applied
    assert harness.spin_until(lambda: plant.command_publishers == 2, 3)  # the diagnostics timer counts them
    status, values = _diagnostics(harness)
    assert status.level == DiagnosticStatus.WARN and values[f"publishers on {COMMANDS}"] == "2"


def test_realtime_watchdog_zeroes_torque_and_engages_every_brake(harness):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides({"mode": "realtime"})))
    node = harness.add(Node("commander", context=harness.context))
    pub = node.create_publisher(Float64MultiArray, COMMANDS, RELIABLE_QOS)
    efforts: list[tuple[float, list[float]]] = []
    node.create_subscription(JointState, JOINT_STATES, lambda m: efforts.append((time.monotonic(), list(m.effort))),
                             RELIABLE_QOS)
    assert harness.spin_until(lambda: pub.get_subscription_count() > 0, 10)
    deadline = time.monotonic() + 0.5
    while time.monotonic() < deadline:  # commands at ~100 Hz, then silence
        pub.publish(Float64MultiArray(data=[0.3, 0.0, 0.3]))
        harness.spin_for(0.01)
    last_command = time.monotonic()
    assert harness.spin_until(lambda: plant.watchdog_trips == 1, 2)
    harness.spin_for(0.1)
    zero_from = next(t for t, e in efforts if t > last_command and e == [0.0, 0.0, 0.0])
    # watchdog_timeout 50 ms, plus a period and delivery; 0.5 s more allowed for a loaded machine (without
    # the watchdog the effort would stay 0.3 for good)
    assert zero_from - last_command < 0.05 + 0.5
    assert all(plant.sim.brake_state(j) for j in range(3))


def test_junk_on_every_input_topic_does_not_change_a_lockstep_run(domain_id):
    """≥ 10 000 malformed messages on each topic the plant and the controller subscribe, from a
    foreign publisher during a lockstep run: the run ends with the same states as without. (The flood
    stops at 10 000 a topic, within the first plant second: a flood of the whole run on the same
    executor took 6 min here and shows nothing more.)"""
    counts = {COMMANDS: 0, DISTURBANCE: 0, JOINT_STATES: 0, ACTUATORS: 0}
    flooded_during_run: dict[str, float] = {}

    def states_of(flood: bool):
        kept: dict[int, list[float]] = {}

        class Keeper(Node):
            def __init__(self, context):
                super().__init__("keeper", context=context)
                self.create_subscription(JointState, JOINT_STATES, self._keep, INPUT_QOS)  # keep-all: lose none

            def _keep(self, m):
                if list(m.name) == ["joint1", "joint2", "joint3"] and np.all(np.isfinite(m.position)):
                    kept.setdefault(ns_from_stamp(m.header.stamp), list(m.position))

        # with the flood on the same executor the states come slowly, which in lockstep is no fault
        spec = RunSpec(ExperimentParameters(plant=EXPERIMENT_PLANT, controller={"law": "ct", "final_time": 5.0},
                                            disturbance={"profile": "td1"}))
        def done() -> None:
            flooded_during_run["plant time"] = max(kept, default=0) * 1e-9

        extra = [Keeper] + ([lambda context: Flooder(context, counts, limit=10_000, on_done=done)] if flood else [])
        outcome = run_experiment(spec, domain_id=domain_id, extra_nodes=extra, quiet=True)
        return outcome, kept

    quiet_outcome, quiet = states_of(False)
    flood_outcome, flooded = states_of(True)
    assert min(counts.values()) >= 10_000, counts
    assert flooded_during_run["plant time"] < 5.0, flooded_during_run  # the flood hit the running experiment
    assert flood_outcome.final_positions == quiet_outcome.final_positions
    real = {s: q for s, q in flooded.items() if s in quiet}
    assert real == quiet


def test_a_nonfinite_control_output_faults_and_is_never_published(harness):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(EXPERIMENT_PLANT)))
    controller = harness.add(ControllerNode(context=harness.context))
    commands: list[list[float]] = []
    node = harness.add(Node("spy", context=harness.context))
    node.create_subscription(Float64MultiArray, COMMANDS, lambda m: commands.append(list(m.data)), RELIABLE_QOS)
    assert harness.spin_until(lambda: controller.program.phase == Phase.PHASE1, 10)
    original = controller.program.step

    def broken(t, q, qd):
        out = original(t, q, qd)
        if out is not None:
            out.torque = [float("nan")] * 3
        return out
    controller.program.step = broken
    assert harness.spin_until(lambda: controller.program.phase == Phase.FAULT, 5)
    faulted_at = len(commands)
    assert "non-finite" in controller.program.fault_reason
    # the fault path: zero torque from then on, every brake requested and engaged, the node alive
    assert harness.spin_until(lambda: all(plant.sim.brake_state(i) for i in range(3)), 10), \
        [plant.sim.brake_state(i) for i in range(3)]
    assert all(np.all(np.isfinite(c)) for c in commands)
    assert commands[faulted_at - 1:] and all(c == [0.0, 0.0, 0.0] for c in commands[faulted_at:])
    assert commands[-1] == [0.0, 0.0, 0.0]
    assert controller.program.phase == Phase.FAULT and controller.context.ok()


@pytest.mark.parametrize("service, data, reason", [
    (motor_service("joint1"), False, "joint1 motor disabled"),
    (brake_service("joint2"), False, "joint2 brake released"),
])
def test_a_motor_or_brake_changed_by_someone_else_faults_the_run(harness, service, data, reason):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(EXPERIMENT_PLANT)))
    controller = harness.add(ControllerNode(context=harness.context))
    other = harness.add(Node("someone_else", context=harness.context))
    client = other.create_client(SetBool, service)
    until = 2.1 if "brake" in service else 0.3  # joint 2 is braked from 2.0 s on
    assert harness.spin_until(lambda: plant.sim.time > until and controller.program.phase in (1, 2), 30)
    future = client.call_async(SetBool.Request(data=data))
    assert harness.spin_until(lambda: controller.program.phase == Phase.FAULT, 10), controller.program.phase
    assert reason in controller.program.fault_reason
    del future


def test_a_realtime_reset_restarts_the_controller(harness):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(
        {**EXPERIMENT_PLANT, "mode": "realtime"})))
    controller = harness.add(ControllerNode(context=harness.context))
    phases: list[int] = []
    node = harness.add(Node("watch", context=harness.context))
    node.create_subscription(UInt8, PHASE, lambda m: phases.append(m.data), LATCHED_QOS)
    assert harness.spin_until(lambda: plant.sim.time > 0.5 and controller.program.phase == 1, 15)
    started = controller.program.t0
    reset_at = plant.rules.stamp_ns * 1e-9
    assert harness.call(node.create_client(Trigger, RESET_SERVICE), Trigger.Request()).success
    # stamps go on in realtime; the reset shows on /uarm/actuators and the experiment starts again
    assert harness.spin_until(lambda: controller.program.t0 not in (None, started), 10)
    assert controller.program.t0 >= reset_at and controller.program.phase == Phase.PHASE1


# -- processes: startup errors, kill -9 -------------------------------------------------------------
def _script(name: str) -> str:
    return str(Path(sys.executable).parent / name)


@pytest.mark.parametrize("executable, args, words", [
    ("plant_sim", ["-p", "watchdog_timeout:=-1.0"], "watchdog_timeout must be a positive number"),
    ("plant_sim", ["-p", "service_timeout:=-1.0"], "service_timeout must be a positive number"),
    ("plant_sim", ["-p", "mode:=sideways"], "mode must be one of"),
    ("controller", ["-p", "rate_hz:=0.0"], "rate_hz must be within 1..10000 Hz"),
    ("controller", ["-p", "law:=mu", "-p", f"design_file:={ROOT}"], "cannot be read"),
    ("disturbance", ["-p", "joint:=joint7"], "joint7 is not a joint of any model"),
    # issue 19: a misspelt override used to be ignored (the node ran its default) ...
    ("controller", ["-p", "lawz:=h2"], "uarm_controller has no parameter 'lawz' (did you mean 'law'?)"),
    ("plant_sim", ["-p", "watchdog_timout:=0.01"],
     "uarm_plant has no parameter 'watchdog_timout' (did you mean 'watchdog_timeout'?)"),
    ("disturbance", ["-p", "profil:=td1"], "uarm_disturbance has no parameter 'profil'"),
    ("recorder", ["-p", "outptu:=/tmp/x"], "uarm_recorder has no parameter 'outptu'"),
    # ... and absurd values were accepted
    ("plant_sim", ["-p", "brakes_engaged:=joint1,,joint1"], "brakes_engaged has an empty entry"),
    ("plant_sim", ["-p", "brakes_engaged:=joint1,joint1"], "brakes_engaged names joint1 more than once"),
    ("plant_sim", ["-p", "initial_positions:=[1e300,0.0,0.0]"], "initial_positions must be finite and within"),
    ("plant_sim", ["-p", "rate_hz:=1e9"], "rate_hz must be within 1..10000 Hz"),
])
def test_a_bad_parameter_stops_a_node_with_one_clear_line(domain_id, executable, args, words):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    done = subprocess.run([_script(executable), "--ros-args", *args], env=env, capture_output=True, text=True,
                          timeout=120)
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 2 and lines == [f"{executable}: error: {lines[0].split(': error: ', 1)[-1]}"], done.stderr
    assert words in done.stderr and "Traceback" not in done.stderr + done.stdout, done.stderr


def test_a_misspelt_parameter_in_a_params_file_is_refused_too(domain_id, tmp_path):
    params = tmp_path / "plant.yaml"
    params.write_text("uarm_plant:\n  ros__parameters:\n    brakes_engagd: joint3\n")
    done = subprocess.run([_script("plant_sim"), "--ros-args", "--params-file", str(params)],
                          env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)), capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2 and "no parameter 'brakes_engagd' (did you mean 'brakes_engaged'?)" in done.stderr


def test_an_unstable_design_controller_is_refused(tmp_path, domain_id):
    from uarm_control.cli.design import main as design

    path = tmp_path / "design.json"
    assert design(["--json", str(path), "--no-lmi", "-q", "--methods", "hinf"]) == 0
    data = json.loads(path.read_text())
    K = data["phases"]["1"]["methods"]["hinf"]["discrete_controller"]
    K["A"] = (4.0 * np.eye(len(K["A"]))).tolist()  # spectral radius 4
    path.write_text(json.dumps(data))
    done = subprocess.run([_script("controller"), "--ros-args", "-p", "law:=hinf", "-p", f"design_file:={path}"],
                          env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)), capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2 and "does not stabilize" in done.stderr and "Traceback" not in done.stderr


def _logs(folder: Path) -> str:
    """The tails of a NodeProcesses log folder, for an assertion message."""
    return "\n".join(f"--- {log.name}\n" + "\n".join(log.read_text().splitlines()[-15:])
                     for log in sorted(folder.glob("*.log")))


def test_killing_the_plant_faults_the_controller_and_killing_the_controller_trips_the_watchdog(tmp_path, domain_id,
                                                                                               ros_context):
    """kill -9 mid-run (realtime, separate processes). The plant's watchdog is 1 s, not 50 ms: on a
    machine this test shares (seen: the suite beside a calibration), a realtime controller can be
    late by 50 ms while alive, the watchdog then rightly brakes, and the run faults before it is
    under way; what is tested is a dead peer, found within DEAD_PLANT_BOUND_S (plant) or 3 s (the
    1-s watchdog and a 2-s margin: controller)."""
    harness = Harness(ros_context)
    phases: list[int] = []
    watch = harness.add(Node("watch", context=ros_context))
    watch.create_subscription(UInt8, PHASE, lambda m: phases.append(m.data), LATCHED_QOS)
    try:
        for victim in ("plant_sim", "controller"):
            phases.clear()
            with NodeProcesses(domain_id, logs=tmp_path / victim) as nodes:
                plant = nodes.start("plant_sim", "--params-file", str(ROOT / "config" / "plant.yaml"),
                                    "-p", "mode:=realtime", "-p", "watchdog_timeout:=1.0")
                controller = nodes.start("controller", "-p", "state_timeout:=0.5")
                # the phase topic is latched with depth 1: a late discovery sees only the current phase
                assert harness.spin_until(lambda: bool({1, 2} & set(phases)), 60), (
                    victim, phases, _logs(tmp_path / victim))
                harness.spin_for(0.2)
                assert phases[-1] in (1, 2), phases  # mid-run: after phase 3 there is nothing to supervise
                killed = time.monotonic()
                (plant if victim == "plant_sim" else controller).kill()
                if victim == "plant_sim":
                    assert harness.spin_until(lambda: 255 in phases, 10), (phases, _logs(tmp_path / victim))
                    assert time.monotonic() - killed < DEAD_PLANT_BOUND_S
                else:
                    log = tmp_path / victim / "plant_sim.log"
                    assert harness.spin_until(lambda log=log: "no command for" in log.read_text(), 10), (
                        _logs(tmp_path / victim))
                    assert time.monotonic() - killed < 3.0
    finally:
        harness.close()


# -- network and files ----------------------------------------------------------------------------------
def _descendants(pid: int) -> list[int]:
    """``pid`` and every process below it (from /proc/<pid>/task/*/children)."""
    found, queue = [], [pid]
    while queue:
        current = queue.pop()
        found.append(current)
        try:
            for task in os.listdir(f"/proc/{current}/task"):
                queue += [int(c) for c in Path(f"/proc/{current}/task/{task}/children").read_text().split()]
        except OSError:
            continue
    return found


def _address(hex_address: str) -> str:
    host = hex_address.split(":")[0]
    if len(host) == 8:  # IPv4, little-endian
        return ".".join(str(int(host[i:i + 2], 16)) for i in (6, 4, 2, 0))
    words = [host[i:i + 8] for i in range(0, 32, 8)]  # IPv6: four little-endian 32-bit words
    raw = b"".join(bytes.fromhex(w)[::-1] for w in words)
    return ":".join(raw[i:i + 2].hex() for i in range(0, 16, 2))


def _bound_addresses(pid: int) -> set[tuple[str, str]]:
    """``(protocol, local address)`` of every UDP socket and listening TCP socket of ``pid`` and its
    children."""
    found = set()
    for process in _descendants(pid):
        inodes = set()
        try:
            for fd in os.listdir(f"/proc/{process}/fd"):
                target = os.readlink(f"/proc/{process}/fd/{fd}")
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
            tables = {name: Path(f"/proc/{process}/net/{name}").read_text().splitlines()[1:]
                      for name in ("udp", "udp6", "tcp", "tcp6")}
        except OSError:
            continue
        for name, lines in tables.items():
            for line in lines:
                fields = line.split()
                if fields[9] in inodes and (name.startswith("udp") or fields[3] == "0A"):  # 0A: LISTEN
                    found.add((name, _address(fields[1])))
    return found


LOOPBACK = {"127.0.0.1", "0000:0000:0000:0000:0000:0000:0000:0001"}


def _outside(addresses: set[tuple[str, str]]) -> set[tuple[str, str]]:
    """What is bound beyond loopback (multicast groups joined on loopback are fine)."""
    return {(p, a) for p, a in addresses if a not in LOOPBACK and not a.startswith("239.")}


@pytest.mark.parametrize("argv", [
    ["plant_sim"], ["controller"], ["disturbance"], ["recorder", "--ros-args", "-p", "output:={tmp}/bag"],
    ["pd_demo", "--duration", "60"],
    ["study", "--laws", "ct", "--disturbances", "none", "--output", "{tmp}/study", "--no-figures", "--jobs", "1",
     "--design-file", "{design}"],
    ["sweep", "--samples", "1", "--laws", "ct", "--disturbances", "none", "--workers", "1",
     "--output", "{tmp}/sweep", "--no-report", "--design-file", "{design}"],
], ids=lambda argv: argv[0])
def test_every_socket_of_every_executable_is_on_loopback(tmp_path, domain_id, design_file, argv):
    """issue 19: the recorder's main skipped localhost_only() and bound 0.0.0.0 and the external
    address; sweep's Dask dashboard listened on 0.0.0.0:8787. Every UDP socket and listening TCP
    socket of the process and its children, sampled for 5 s once DDS (and for sweep, Dask) is up."""
    env = {k: v for k, v in os.environ.items() if k not in ("FASTRTPS_DEFAULT_PROFILES_FILE", "UARM_NETWORK",
                                                             "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    env["ROS_DOMAIN_ID"] = str(domain_id)
    command = [_script(argv[0]), *(a.replace("{tmp}", str(tmp_path)).replace("{design}", str(design_file))
                                   for a in argv[1:])]
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        seen: set[tuple[str, str]] = set()
        up_since = None
        while time.monotonic() < deadline and process.poll() is None:
            seen |= _bound_addresses(process.pid)
            up = any(p == "udp" for p, _ in seen) and (argv[0] != "sweep" or any(p.startswith("tcp") for p, _ in seen))
            if up and up_since is None:
                up_since = time.monotonic()
            if up_since is not None and time.monotonic() - up_since > 5.0:
                break
            time.sleep(0.2)
        assert up_since is not None, f"no DDS socket seen: {sorted(seen)}"
        assert not _outside(seen), sorted(seen)
    finally:
        stop_process(process, timeout=30)


def test_domain_lock_files_are_private():
    with private_domain() as domain:
        mode = stat.S_IMODE(os.stat(LOCK_DIR / f"{domain}.lock").st_mode)
    assert mode & 0o077 == 0 or (LOCK_DIR / f"{domain}.lock").stat().st_uid != os.getuid(), oct(mode)


def test_parameter_types_are_checked_too(harness):
    with pytest.raises(Exception) as error:
        PlantNode(context=harness.context, parameter_overrides=[Parameter("rate_hz", value="fast")])
    assert "rate_hz" in str(error.value)


def test_junk_on_every_input_topic_in_realtime_leaves_the_rig_running(harness):
    """Realtime: ≥ 10 000 malformed messages on each input topic of plant and controller, from another
    process; no crash, the state stays finite and keeps coming once the flood stops. (The
    rate a flood leaves is a benchmark's figure: ``benchmarks/bench_realtime_flood.py``; here, on a
    machine that may be loaded, at least 20 % of it.) No emergency stop: a starved controller is
    caught by the plant's watchdog before a held command drives the arm to 100 rad/s."""
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(
        {**EXPERIMENT_PLANT, "mode": "realtime"})))
    controller = harness.add(ControllerNode(context=harness.context))
    # a foreign publisher is another process (in this one its Python would hold the GIL the plant's
    # stepping thread and the controller need: the GIL's test, not the nodes')
    env = dict(os.environ, ROS_DOMAIN_ID=str(harness.context.get_domain_id()))
    flood = subprocess.Popen([sys.executable, "-c", FLOOD_SCRIPT, "10000"], env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    try:
        assert harness.spin_until(lambda: flood.poll() is not None, 300), "the flood did not end"
    finally:
        stop_process(flood)
    assert flood.returncode == 0, flood.stdout.read()
    assert harness.spin_until(lambda: plant.rejected[COMMANDS] > 0 and controller.rejected_states > 0, 10)
    harness.spin_for(0.5)
    states: list[JointState] = []
    node = harness.add(Node("counter", context=harness.context))
    node.create_subscription(JointState, JOINT_STATES, states.append, INPUT_QOS)
    harness.spin_for(0.3)
    states.clear()
    harness.spin_for(1.0)
    assert len(states) >= 200 and all(np.all(np.isfinite(m.position)) for m in states), len(states)
    assert plant.rejected[COMMANDS] > 0 and plant.rejected[DISTURBANCE] > 0 and controller.rejected_states > 0
    assert plant.sim.estop_cause is None
    # Known limit (measured here on every try): junk on /joint_states at 12x the state rate replaces
    # the valid states in the controller's depth-1 input before it takes them, so it stops answering;
    # the plant's 50-ms watchdog then holds the arm (zero torque, every brake) and the controller sees
    # the brakes change and faults. That safe outcome is what is asserted when it happens, not skipped.
    if controller.program.phase == Phase.FAULT:
        assert plant.watchdog_trips > 0 and "by someone else" in controller.program.fault_reason
        assert all(plant.sim.brake_state(j) for j in range(3))
        print(f"junk flood: the watchdog held the arm ({plant.watchdog_trips} trips); controller: "
              f"{controller.program.fault_reason}")
    else:
        assert controller.program.phase in (Phase.PHASE1, Phase.PHASE2, Phase.DONE)
        assert plant.watchdog_trips == 0



# -- services ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("clients", [50, 1])
def test_fifty_concurrent_service_calls_are_all_answered(harness, clients):
    """issue 19: on the default keep-last-10 service QoS only 10–11 of 50 concurrent /uarm/reset
    calls were ever answered. 50 clients, or one client with 50 calls in flight, all on SERVICE_QOS
    (keep-all). Clients on rclpy's default QoS are not used: every client of a service reads every
    response on the shared reply topic into its own keep-last-10 history, so with 50 calls in flight
    a default client can lose its own response (measured here, quiet: 38 and 15 of 50 answered in 2
    of 8 rounds, 50 in the others; keep-all clients 50 in all 8) -- the client's QoS, not the
    server's queue (docs/reliability.md)."""
    from uarm_control.nodes.common import SERVICE_QOS

    harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(EXPERIMENT_PLANT)))
    caller = harness.add(Node("caller", context=harness.context))
    pool = [caller.create_client(Trigger, RESET_SERVICE, qos_profile=SERVICE_QOS) for _ in range(clients)]
    assert all(c.wait_for_service(timeout_sec=20) for c in pool)
    # one call each first: a client's response route may still be in discovery when wait_for_service
    # returns (rmw's race, not the server's queue; seen here: 42 of 50 right after discovery)
    warm = {c: c.call_async(Trigger.Request()) for c in pool}
    for _ in range(12):  # a call sent before its response route was matched is lost: send it again
        if harness.spin_until(lambda: all(f.done() for f in warm.values()), 5):
            break
        warm.update({c: c.call_async(Trigger.Request()) for c, f in warm.items() if not f.done()})
    assert all(f.done() for f in warm.values())
    futures = [pool[i % len(pool)].call_async(Trigger.Request()) for i in range(50)]
    assert harness.spin_until(lambda: all(f.done() for f in futures), 60), sum(f.done() for f in futures)
    assert all(f.result().success for f in futures)
    motor = caller.create_client(SetBool, motor_service("joint1"), qos_profile=SERVICE_QOS)  # the same QoS
    assert motor.wait_for_service(timeout_sec=20)
    futures = [motor.call_async(SetBool.Request(data=i % 2 == 1)) for i in range(50)]
    assert harness.spin_until(lambda: all(f.done() for f in futures), 60), sum(f.done() for f in futures)


# -- the command-line tools: one line for a user error, Ctrl-C without a traceback --------------------
def _run_tool(argv: list[str], timeout: float = 300.0) -> subprocess.CompletedProcess:
    return subprocess.run([_script(argv[0]), *argv[1:]], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("argv, words", [
    (["design", "--json", "/proc/uarm/x.json"], "cannot write /proc/uarm/x.json"),
    (["design", "--json", "{tmp}/d.json", "--phase2-e2=1e-300"], "phase2_e2 must be at least 1e-06"),
    (["design", "--json", "{tmp}/d.json", "--dt", "1e-12"], "dt must be at least 0.0001 s"),
    (["design", "--json", "{tmp}", "--methods", "hinf"], "is a folder, not a file"),
    (["study", "--output", "/proc/uarm_study", "--no-progress"], "/proc/uarm_study"),
    (["calibrate", "--tables", "seed000", "--fit", "friction_coulomb", "--output", "/proc/x.yaml"],
     "cannot write /proc/x.yaml"),
    (["sweep", "--samples", "1", "--laws", "ct", "--output", "/proc/uarm_sweep"], "cannot write /proc/uarm_sweep"),
    (["score", "{tmp}/no_such_bag", "--json", "/proc/x.json"], "cannot write /proc/x.json"),
])
def test_a_user_error_is_one_line_before_any_work(tmp_path, argv, words):
    """issue 19: study --output /proc/x printed 26 lines, design --phase2-e2=1e-300 a traceback, design
    --json /proc/x.json failed only after the whole design naming a temporary file, --dt 1e-12 ran."""
    done = _run_tool([a.replace("{tmp}", str(tmp_path)) for a in argv])
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode != 0 and len(lines) == 1 and lines[0].startswith(f"{argv[0]}: "), done.stderr
    assert words in lines[0] and "Traceback" not in done.stderr + done.stdout, done.stderr
    assert done.stdout == "", done.stdout  # nothing was designed, run or written before the error
    assert not any(tmp_path.iterdir())


def test_ctrl_c_stops_design_with_one_line_exit_130_and_no_file(tmp_path):
    """As from a terminal: a suite started in the background (``nohup … &``) ignores SIGINT, and a
    child would inherit that (Python then installs no handler and the tool rightly runs on), so
    the design starts with SIGINT handled, as an interactive shell starts it."""
    out = tmp_path / "design.json"
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)  # handled here: default in the child
    try:
        process = subprocess.Popen([_script("design"), "--json", str(out), "--no-lmi"], stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True)
    finally:
        signal.signal(signal.SIGINT, inherited)
    first = process.stdout.readline()  # a progress line: the design is under way
    assert first, process.stderr.read()
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, (stdout, stderr)
    # stderr: design's progress lines (issue 22: one per phase x method ended so far; how many
    # depends on the machine's speed), then the one line of the interruption
    *progress, last = stderr.strip().splitlines()
    assert last == "design: interrupted" and "Traceback" not in stdout + stderr, stderr
    assert all(line.startswith("design: phase ") for line in progress), stderr
    assert not any(tmp_path.iterdir())  # no design file, no temporary one


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_sigint_stops_running_nodes_cleanly(tmp_path, domain_id, mode):
    """issue 19 / 22: Ctrl-C printed 'publisher's context is invalid' tracebacks (the realtime plant's
    stepping thread publishing on a dead context, callbacks of the others)."""
    with NodeProcesses(domain_id, logs=tmp_path) as nodes:
        nodes.start("recorder", "-p", f"output:={tmp_path / 'bag'}")
        nodes.start("plant_sim", "--params-file", str(ROOT / "config" / "plant.yaml"), "-p", f"mode:={mode}")
        nodes.start("disturbance", "-p", "profile:=td1")
        nodes.start("controller", "-p", "final_time:=600.0")
        deadline = time.monotonic() + 60
        log = tmp_path / "controller.log"
        while "law ct" not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(2.0)  # running: states, commands, disturbances and records flowing
        codes = nodes.stop(["controller", "disturbance", "plant_sim", "recorder"])
    assert codes == {"recorder": 0, "plant_sim": 0, "disturbance": 0, "controller": 0}, _logs(tmp_path)
    for name in codes:
        text = (tmp_path / f"{name}.log").read_text()
        for bad in ("Traceback", "RCLError", "FATAL", "Exception in", "context is invalid"):
            assert bad not in text, f"{name}: {text[-2000:]}"


@pytest.mark.parametrize("command, status", [
    (["plant_sim"], 0),                                               # a node: it stops cleanly itself
    (["sleep", "60"], 130),                                           # a program SIGINT kills
], ids=["node", "killed-by-sigint"])
def test_ctrl_c_in_run_py_exec_is_the_childs_with_no_traceback(domain_id, command, status):
    """issue 22: Ctrl-C (SIGINT to the whole process group, as a terminal sends it) during
    ``run.py exec`` printed run.py's own KeyboardInterrupt traceback; now run.py leaves it to the
    child and exits with the child's status (128 + 2 when SIGINT killed it)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    process = subprocess.Popen([sys.executable, str(ROOT / "run.py"), "exec", *command], cwd=ROOT, env=env,
                               start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60
        started = False
        while time.monotonic() < deadline and not started:  # the child is up: a process below run.py
            started = bool(subprocess.run(["pgrep", "-P", str(process.pid)], capture_output=True).stdout)
            time.sleep(0.2)
        assert started, "the command did not start"
        time.sleep(3.0)  # a node: past its start-up
        os.killpg(process.pid, signal.SIGINT)
        output, _ = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.communicate()
    assert process.returncode == status, output
    assert "Traceback" not in output and "KeyboardInterrupt" not in output, output


def test_a_strict_lockstep_plant_ignores_unstamped_answers_and_counts_them(harness):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(
        {**EXPERIMENT_PLANT, "strict_lockstep": True})))
    node = harness.add(Node("stamped_client", context=harness.context))
    pub = node.create_publisher(Float64MultiArray, COMMANDS, RELIABLE_QOS)
    node.create_subscription(JointState, JOINT_STATES, lambda m: pub.publish(
        stamped_array([0.1, 0.0, 0.0], ns_from_stamp(m.header.stamp))), RELIABLE_QOS)
    assert harness.spin_until(lambda: plant.steps_taken >= 20, 20)
    intruder = harness.add(Node("unstamped_client", context=harness.context))
    other = intruder.create_publisher(Float64MultiArray, COMMANDS, RELIABLE_QOS)
    assert harness.spin_until(lambda: other.get_subscription_count() > 0, 10)
    for _ in range(20):
        other.publish(Float64MultiArray(data=[2.0, 0.0, 2.0]))
    assert harness.spin_until(lambda: plant.rules.unstamped_ignored >= 20, 10), plant.rules.unstamped_ignored
    harness.spin_for(0.2)
    assert plant.sim.measurement().effort.tolist()[0] == pytest.approx(0.1)  # only the stamped answers act
    _, values = _diagnostics(harness)
    assert int(values["unstamped answers ignored (strict_lockstep)"]) >= 20


def test_the_plant_warns_on_diagnostics_when_it_missed_more_than_5_percent_of_the_periods_since_its_last_report(
        harness):
    """The realtime loop's counters driven by hand (a lockstep plant: no stepping thread moves them)."""
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(EXPERIMENT_PLANT)))
    stats = plant.realtime_stats
    assert plant.diagnostics().level == DiagnosticStatus.OK
    for ticks, missed, level in ((940, 60, DiagnosticStatus.WARN), (990, 10, DiagnosticStatus.OK),
                                 (951, 49, DiagnosticStatus.OK), (949, 51, DiagnosticStatus.WARN)):
        stats.ticks += ticks
        stats.missed_periods += missed
        status = plant.diagnostics()
        assert status.level == level, (ticks, missed, status.message)
        assert (status.message == f"missed {missed} of {ticks + missed} periods since the last report") is (
            level == DiagnosticStatus.WARN)


def test_a_realtime_plant_applies_the_newest_valid_command_of_a_burst(harness):
    """issue 19, item 7: only the newest valid command of a period counts (taken by the stepping
    thread), a malformed newest one does not hide the valid one before it."""
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(
        {**EXPERIMENT_PLANT, "mode": "realtime", "watchdog_timeout": 30.0})))
    node = harness.add(Node("burster", context=harness.context))
    pub = node.create_publisher(Float64MultiArray, COMMANDS, RELIABLE_QOS)
    assert harness.spin_until(lambda: pub.get_subscription_count() > 0, 10)
    for k in range(200):
        pub.publish(Float64MultiArray(data=[k * 1e-3, 0.0, 0.0]))
    pub.publish(Float64MultiArray(data=[float("nan"), 0.0, 0.0]))  # malformed, newest
    assert harness.spin_until(lambda: plant.rejected[COMMANDS] == 1, 10)
    harness.spin_for(0.1)
    assert plant.rules.command == [0.199, 0.0, 0.0]
    assert plant.sim.measurement().effort.tolist()[0] == pytest.approx(0.199)
