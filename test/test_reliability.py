"""Faults, bad input and crashes (docs/reliability.md: every row names its test here)."""
from __future__ import annotations

import json
import os
import re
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
from ros_helpers import Harness, LockstepProbe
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
from uarm_control.nodes.common import INPUT_QOS, LATCHED_QOS, RELIABLE_QOS, ns_from_stamp, stamped_array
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

    def __init__(self, context, counts: dict[str, int] | None = None):
        super().__init__("flooder", context=context)
        self.counts = counts if counts is not None else {COMMANDS: 0, DISTURBANCE: 0, JOINT_STATES: 0, ACTUATORS: 0}
        self.running = True
        self.pubs = {COMMANDS: self.create_publisher(Float64MultiArray, COMMANDS, RELIABLE_QOS),
                     DISTURBANCE: self.create_publisher(Float64MultiArray, DISTURBANCE, RELIABLE_QOS),
                     JOINT_STATES: self.create_publisher(JointState, JOINT_STATES, RELIABLE_QOS),
                     ACTUATORS: self.create_publisher(JointState, ACTUATORS, RELIABLE_QOS)}
        self.create_timer(0.002, self._burst)

    def _burst(self):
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
    harness.spin_for(1.0)
    assert len(states) - count > 500  # still publishing at ≥ 50 % of 1 kHz after the stop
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
    assert zero_from - last_command < 0.05 + 0.05  # watchdog_timeout 50 ms, plus a period and delivery
    assert all(plant.sim.brake_state(j) for j in range(3))


def test_junk_on_every_input_topic_does_not_change_a_lockstep_run(domain_id):
    """≥ 10 000 malformed messages on each topic the plant and the controller subscribe, from a
    foreign publisher during a lockstep run: the run ends with the same states as without."""
    counts = {COMMANDS: 0, DISTURBANCE: 0, JOINT_STATES: 0, ACTUATORS: 0}

    def states_of(flood: bool):
        kept: dict[int, list[float]] = {}

        class Keeper(Node):
            def __init__(self, context):
                super().__init__("keeper", context=context)
                self.create_subscription(JointState, JOINT_STATES, self._keep, INPUT_QOS)  # keep-all: lose none

            def _keep(self, m):
                if list(m.name) == ["joint1", "joint2", "joint3"] and np.all(np.isfinite(m.position)):
                    kept.setdefault(ns_from_stamp(m.header.stamp), list(m.position))

        # state_timeout is wall-clock supervision: with the flood on the same executor the states
        # come slowly, which in lockstep is no fault
        spec = RunSpec(ExperimentParameters(plant=EXPERIMENT_PLANT,
                                            controller={"law": "ct", "final_time": 5.0, "state_timeout": 60.0},
                                            disturbance={"profile": "td1"}), timeout=600.0)
        extra = [Keeper] + ([lambda context: Flooder(context, counts)] if flood else [])
        outcome = run_experiment(spec, domain_id=domain_id, extra_nodes=extra, quiet=True)
        return outcome, kept

    quiet_outcome, quiet = states_of(False)
    flood_outcome, flooded = states_of(True)
    assert min(counts.values()) >= 10_000, counts
    assert flood_outcome.final_positions == quiet_outcome.final_positions
    real = {s: q for s, q in flooded.items() if s in quiet}
    assert real == quiet


def test_a_nonfinite_control_output_faults_and_is_never_published(harness):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(EXPERIMENT_PLANT)))
    controller = harness.add(ControllerNode(context=harness.context))
    commands: list[list[float]] = []
    node = harness.add(Node("spy", context=harness.context))
    node.create_subscription(Float64MultiArray, COMMANDS, lambda m: commands.append(list(m.data)), RELIABLE_QOS)
    assert harness.spin_until(lambda: controller.experiment.phase == Phase.PHASE1, 10)
    original = controller.experiment.step

    def broken(t, q, qd):
        out = original(t, q, qd)
        if out is not None:
            out.torque = [float("nan")] * 3
        return out
    controller.experiment.step = broken
    assert harness.spin_until(lambda: controller.experiment.phase == Phase.FAULT, 5)
    harness.spin_for(0.2)
    assert all(np.all(np.isfinite(c)) for c in commands) and "non-finite" in controller.experiment.fault_reason
    del plant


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
    assert harness.spin_until(lambda: plant.sim.time > until and controller.experiment.phase in (1, 2), 30)
    future = client.call_async(SetBool.Request(data=data))
    assert harness.spin_until(lambda: controller.experiment.phase == Phase.FAULT, 10), controller.experiment.phase
    assert reason in controller.experiment.fault_reason
    del future


def test_a_realtime_reset_restarts_the_controller(harness):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(
        {**EXPERIMENT_PLANT, "mode": "realtime"})))
    controller = harness.add(ControllerNode(context=harness.context))
    phases: list[int] = []
    node = harness.add(Node("watch", context=harness.context))
    node.create_subscription(UInt8, PHASE, lambda m: phases.append(m.data), LATCHED_QOS)
    assert harness.spin_until(lambda: plant.sim.time > 0.5 and controller.experiment.phase == 1, 15)
    started = controller.experiment.t0
    reset_at = plant.rules.stamp_ns * 1e-9
    assert harness.call(node.create_client(Trigger, RESET_SERVICE), Trigger.Request()).success
    # stamps go on in realtime; the reset shows on /uarm/actuators and the experiment starts again
    assert harness.spin_until(lambda: controller.experiment.t0 not in (None, started), 10)
    assert controller.experiment.t0 >= reset_at and controller.experiment.phase == Phase.PHASE1


# -- processes: startup errors, kill -9 -------------------------------------------------------------
def _script(name: str) -> str:
    return str(Path(sys.executable).parent / name)


@pytest.mark.parametrize("executable, args, words", [
    ("plant_sim", ["-p", "watchdog_timeout:=-1.0"], "watchdog_timeout must be a positive number"),
    ("plant_sim", ["-p", "service_timeout:=-1.0"], "service_timeout must be a positive number"),
    ("plant_sim", ["-p", "mode:=sideways"], "mode must be one of"),
    ("controller", ["-p", "rate_hz:=0.0"], "rate_hz must be a positive number"),
    ("controller", ["-p", "law:=mu", "-p", f"design_file:={ROOT}"], "cannot be read"),
    ("disturbance", ["-p", "joint:=joint7"], "joint7 is not a joint of any model"),
])
def test_a_bad_parameter_stops_a_node_with_one_clear_line(domain_id, executable, args, words):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    start = time.monotonic()
    done = subprocess.run([_script(executable), "--ros-args", *args], env=env, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2 and time.monotonic() - start < 20
    assert words in done.stderr and "Traceback" not in done.stderr + done.stdout, done.stderr


def test_an_unstable_design_controller_is_refused(tmp_path, domain_id):
    from uarm_control.cli.design import main as design

    path = tmp_path / "design.json"
    assert design(["--json", str(path), "--no-lmi", "-q", "--methods", "hinf"]) == 0
    data = json.loads(path.read_text())
    K = data["phases"]["1"]["methods"]["hinf"]["discrete_controller"]
    K["A"] = (4.0 * np.eye(len(K["A"]))).tolist()  # spectral radius 4
    path.write_text(json.dumps(data))
    done = subprocess.run([_script("controller"), "--ros-args", "-p", "law:=hinf", "-p", f"design_file:={path}"],
                          env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)), capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "does not stabilize" in done.stderr and "Traceback" not in done.stderr


def _logs(folder: Path) -> str:
    """The tails of a NodeProcesses log folder, for an assertion message."""
    return "\n".join(f"--- {log.name}\n" + "\n".join(log.read_text().splitlines()[-15:])
                     for log in sorted(folder.glob("*.log")))


def test_killing_the_plant_faults_the_controller_and_killing_the_controller_trips_the_watchdog(tmp_path, domain_id,
                                                                                               ros_context):
    """kill -9 mid-run (realtime, separate processes)."""
    harness = Harness(ros_context)
    phases: list[int] = []
    watch = harness.add(Node("watch", context=ros_context))
    watch.create_subscription(UInt8, PHASE, lambda m: phases.append(m.data), LATCHED_QOS)
    try:
        for victim in ("plant_sim", "controller"):
            phases.clear()
            with NodeProcesses(domain_id, logs=tmp_path / victim) as nodes:
                plant = nodes.start("plant_sim", "--params-file", str(ROOT / "config" / "plant.yaml"),
                                    "-p", "mode:=realtime")
                controller = nodes.start("controller", "-p", "state_timeout:=0.5")
                # the phase topic is latched with depth 1: a late discovery sees only the current phase
                assert harness.spin_until(lambda: bool({1, 2} & set(phases)), 60), (victim, phases, _logs(tmp_path / victim))
                harness.spin_for(0.2)
                assert phases[-1] in (1, 2), phases  # mid-run: after phase 3 there is nothing to supervise
                killed = time.monotonic()
                (plant if victim == "plant_sim" else controller).kill()
                if victim == "plant_sim":
                    assert harness.spin_until(lambda: 255 in phases, 10), (phases, _logs(tmp_path / victim))
                    assert time.monotonic() - killed < 3.0
                else:
                    log = tmp_path / victim / "plant_sim.log"
                    assert harness.spin_until(lambda: "no command for" in log.read_text(), 10), _logs(tmp_path / victim)
                    assert time.monotonic() - killed < 3.0
    finally:
        harness.close()


# -- network and files ----------------------------------------------------------------------------------
def _udp_addresses(pid: int) -> set[str]:
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    addresses = set()
    for line in Path(f"/proc/{pid}/net/udp").read_text().splitlines()[1:]:
        fields = line.split()
        if fields[9] in inodes:
            hex_ip = fields[1].split(":")[0]
            addresses.add(".".join(str(int(hex_ip[i:i + 2], 16)) for i in (6, 4, 2, 0)))
    return addresses


def test_every_dds_socket_of_a_node_is_on_this_host(domain_id):
    env = {k: v for k, v in os.environ.items() if k not in ("FASTRTPS_DEFAULT_PROFILES_FILE", "UARM_NETWORK")}
    env["ROS_DOMAIN_ID"] = str(domain_id)
    plant = subprocess.Popen([_script("plant_sim")], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 20
        addresses: set[str] = set()
        while time.monotonic() < deadline and len(addresses) < 3:
            time.sleep(0.5)
            addresses = _udp_addresses(plant.pid)
        assert addresses, "no UDP socket found"
        outside = {a for a in addresses if a != "127.0.0.1" and not a.startswith("239.")}
        assert not outside, addresses
    finally:
        stop_process(plant, timeout=10)


def test_domain_lock_files_are_private():
    with private_domain() as domain:
        mode = stat.S_IMODE(os.stat(LOCK_DIR / f"{domain}.lock").st_mode)
    assert mode & 0o077 == 0 or (LOCK_DIR / f"{domain}.lock").stat().st_uid != os.getuid(), oct(mode)


def test_parameter_types_are_checked_too(harness):
    with pytest.raises(Exception) as error:
        PlantNode(context=harness.context, parameter_overrides=[Parameter("rate_hz", value="fast")])
    assert "rate_hz" in str(error.value)


def test_junk_on_every_input_topic_in_realtime_leaves_the_rig_running(harness):
    """Realtime: ≥ 10 000 malformed messages on each input topic of plant and controller; no crash,
    the state stays finite and comes at ≥ 80 % of the rate once the flood stops."""
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(
        {**EXPERIMENT_PLANT, "mode": "realtime"})))
    controller = harness.add(ControllerNode(context=harness.context))
    flooder = harness.add(Flooder(harness.context))
    assert harness.spin_until(lambda: min(flooder.counts.values()) >= 10_000, 120), flooder.counts
    flooder.running = False
    harness.spin_for(0.5)
    states: list[JointState] = []
    node = harness.add(Node("counter", context=harness.context))
    node.create_subscription(JointState, JOINT_STATES, states.append, INPUT_QOS)
    harness.spin_for(0.3)
    states.clear()
    harness.spin_for(1.0)
    assert len(states) >= 800 and all(np.all(np.isfinite(m.position)) for m in states), len(states)
    assert plant.rejected[COMMANDS] > 0 and plant.rejected[DISTURBANCE] > 0 and controller.rejected_states > 0
    assert plant.sim.estop_cause is None
    # a flood on the same executor can starve the controller past the plant's 50 ms watchdog: then
    # the watchdog engages the brakes and the controller faults cleanly on seeing them (documented)
    if controller.experiment.phase == Phase.FAULT:
        assert plant.watchdog_trips > 0 and "by someone else" in controller.experiment.fault_reason



def test_an_unanswered_brake_call_faults_the_run(harness):
    """A brake slower than the settle time holds the lockstep run at the deadline; the brake never
    acts, the call stays unanswered, and after brake_answer_timeout the controller faults."""
    harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(
        {**EXPERIMENT_PLANT, "brake_release_delay": 0.5, "service_timeout": 30.0})))
    controller = harness.add(ControllerNode(context=harness.context, parameter_overrides=overrides(
        {"brake_answer_timeout": 0.5})))
    assert harness.spin_until(lambda: controller.experiment.phase == Phase.FAULT, 20)
    assert re.match(r"no answer from /uarm/joint\d/brake for", controller.experiment.fault_reason)
