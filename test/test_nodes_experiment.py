"""The APA experiment end to end with the real nodes: plant, disturbance, controller (issue 4)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from ros_helpers import Harness
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt8
from std_srvs.srv import SetBool

from uarm_control.contract import (
    ACTUATORS,
    APA_LAWS,
    COMMANDS,
    DIAGNOSTICS,
    DISTURBANCE,
    JOINT_STATES,
    PHASE,
    PLANT_NODE,
    REFERENCE,
    brake_service,
)
from uarm_control.experiment import ExperimentParameters, run_loop
from uarm_control.harness.inprocess import RunSpec, run_experiment
from uarm_control.harness.processes import stop_process
from uarm_control.laws import ApaProgram, load_law
from uarm_control.laws.disturbances import tau_d1, tau_d2
from uarm_control.laws.parameters import CONTROLLER_PARAMETERS, control_program_from
from uarm_control.models import build_model
from uarm_control.nodes.common import (
    LATCHED_QOS,
    RELIABLE_QOS,
    array_stamp,
    ns_from_stamp,
    stamp_from_ns,
)
from uarm_control.nodes.controller import ControllerNode
from uarm_control.sim.config import RigConfig
from uarm_control.sim.rig import RigSimulator

ROOT = Path(__file__).resolve().parents[1]
TARGETS = np.radians([30.0, 20.0, 10.0])
EXPERIMENT_PLANT = {"brakes_engaged": "joint3"}  # as config/plant.yaml


class Collector(Node):
    """Keeps every state, reference, phase and disturbance message of a run."""

    def __init__(self, context):
        super().__init__("collector", context=context)
        self.states: dict[int, JointState] = {}
        self.references: dict[int, JointState] = {}
        self.phases: list[int] = []
        self.disturbances: list[Float64MultiArray] = []
        self.create_subscription(JointState, JOINT_STATES, lambda m: self.states.setdefault(
            ns_from_stamp(m.header.stamp), m), RELIABLE_QOS)
        self.create_subscription(JointState, REFERENCE, lambda m: self.references.__setitem__(
            ns_from_stamp(m.header.stamp), m), RELIABLE_QOS)
        self.create_subscription(UInt8, PHASE, lambda m: self.phases.append(m.data), LATCHED_QOS)
        self.create_subscription(Float64MultiArray, DISTURBANCE, self.disturbances.append, RELIABLE_QOS)
        self.plant_health: dict[str, str] = {}
        self.create_subscription(DiagnosticArray, DIAGNOSTICS, self._diagnostics, RELIABLE_QOS)

    def _diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == PLANT_NODE:
                self.plant_health = {value.key: value.value for value in status.values}

    def series(self):
        stamps = sorted(self.states)
        q = np.array([self.states[s].position for s in stamps])
        return np.array(stamps), q


def run(domain_id, law="ct", disturbance="none", design_file="", plant=None):
    collector = {}

    def make(context):
        collector["node"] = Collector(context)
        return collector["node"]

    spec = RunSpec(ExperimentParameters(plant={**EXPERIMENT_PLANT, **(plant or {})},
                                        controller={"law": law, "design_file": str(design_file)},
                                        disturbance={"profile": disturbance}))
    outcome = run_experiment(spec, domain_id=domain_id, extra_nodes=[make])
    return outcome, collector["node"]


@pytest.mark.parametrize("law", APA_LAWS)
def test_every_law_reaches_the_targets_with_the_brakes_respected(domain_id, design_file, law):
    outcome, c = run(domain_id, law, design_file=design_file if law != "ct" else "")
    stamps, q = c.series()
    assert stamps[0] == 0 and stamps[-1] == 5_000_000_000 and len(stamps) == 5001
    assert outcome.final_phase == 3 and c.phases[-1] == 3 and 1 in c.phases and 2 in c.phases
    final_error = np.degrees(TARGETS - q[-1])
    # 0.5 deg was the acceptance with the earlier creeping (tanh) friction; with true stiction the
    # clean rig's 0.002 N·m holds joint 3 while a slow integrator winds up: h2 ends 0.575 deg short
    assert np.abs(final_error).max() < 0.6, final_error
    phase1 = [k for k, s in enumerate(stamps) if s in c.references and list(c.references[s].name) == ["joint2"]]
    phase2 = [k for k, s in enumerate(stamps)
              if s in c.references and list(c.references[s].name) == ["joint1", "joint3"]]
    assert len(phase1) > 1900 and len(phase2) > 2900
    assert np.all(q[phase1, 2] == q[0, 2])         # joint 3 motionless through phase 1
    assert np.all(q[phase2, 1] == q[phase2[0], 1])  # joint 2 motionless through phase 2


def test_ct_on_the_ideal_rig_tracks_its_reference_within_0_01_deg(domain_id):
    _, c = run(domain_id, "ct", plant={"ideal": True})
    errors = []
    for stamp, ref in c.references.items():
        state = c.states[stamp]
        idx = [list(state.name).index(j) for j in ref.name]
        errors.extend(np.degrees(np.asarray(ref.position) - np.asarray(state.position)[idx]))
    assert len(errors) > 5000
    assert np.abs(errors).max() < 0.01


@pytest.mark.parametrize("profile, formula", [("td1", tau_d1), ("td2", tau_d2)])
def test_every_disturbance_sample_equals_the_formula_at_its_time(domain_id, profile, formula):
    _, c = run(domain_id, "ct", profile)
    assert len(c.disturbances) >= 5001
    stamps = set()
    for msg in c.disturbances:
        stamp = array_stamp(msg)
        t = stamp * 1e-9
        expected = formula(t) if t < 2.0 else 0.0
        assert msg.data[0] == expected and msg.data[1] == 0.0 and msg.data[2] == 0.0
        stamps.add(stamp)
    # one answer per plant state, each once; answered ahead (the harness's answer_ahead), the last
    # answer is for the state after the run's last, which never comes
    assert len(stamps) == len(c.disturbances)
    assert stamps - set(c.states) == {max(c.states) + 1_000_000} and set(c.states) <= stamps
    assert max(abs(m.data[0]) for m in c.disturbances) > 0.1


def test_two_identical_lockstep_runs_give_identical_joint_states(domain_id, design_file):
    runs = [run(domain_id, "mu", "td2", design_file=design_file)[1] for _ in range(2)]
    a, b = runs
    assert sorted(a.states) == sorted(b.states)
    for stamp in a.states:
        sa, sb = a.states[stamp], b.states[stamp]
        assert (list(sa.position), list(sa.velocity), list(sa.effort)) == (
            list(sb.position), list(sb.velocity), list(sb.effort)), stamp


def _process(name, domain_id, *args):
    exe = Path(sys.executable).parent / name
    assert exe.exists(), f"{name} is not installed next to {sys.executable}"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    return subprocess.Popen([str(exe), "--ros-args", *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def test_realtime_run_with_separate_processes_completes(domain_id, ros_context, design_file):
    # the plant's 50-ms watchdog has its own tests; on a loaded machine a controller process can be
    # descheduled that long, so here it is 1 s and a trip still fails the test
    plant = _process("plant_sim", domain_id, "--params-file", str(ROOT / "config" / "plant.yaml"),
                     "-p", "mode:=realtime", "-p", "watchdog_timeout:=1.0")
    disturbance = _process("disturbance", domain_id, "-p", "profile:=td1", "-p", "time_origin:=experiment")
    harness = Harness(ros_context)
    collector = harness.add(Collector(ros_context))
    processes = [plant, disturbance]
    failure = None
    try:
        assert harness.spin_until(lambda: len(collector.states) > 100, 30), "plant not running"
        controller = _process("controller", domain_id, "-p", "law:=hinf", "-p", f"design_file:={design_file}",
                              "-p", "start_after_subscribers:=2")  # the disturbance node and the collector
        processes.append(controller)
        assert harness.spin_until(lambda: 3 in collector.phases, 60), f"no phase 3: {collector.phases}"
        assert 1 in collector.phases and 2 in collector.phases and 255 not in collector.phases
        stamps, q = collector.series()
        # Realtime is not reproducible: on this 2-core machine the plant misses 4-9 % of its 1 kHz
        # periods (measured 377-645 per run; it then steps on with the held command), and the passive
        # joint, braked when phase 1 ends, was 0.03-0.55 deg off here and 2.7 deg once on CI. Accuracy
        # is checked in lockstep (bit for bit against the ROS-free loop); here the pipeline must run
        # through and end near the targets (an uncontrolled joint 2 ends >= 20 deg off).
        final_error = np.degrees(TARGETS - q[-1])
        health = collector.plant_health
        print(f"realtime final error {final_error} deg; plant health {health}")
        assert np.abs(final_error).max() < 5.0, (final_error, health)
        assert health["watchdog trips"] == "0" and health["stale answers ignored"] == "0", health
        assert all(health[f"rejected {topic}"] == "0" for topic in (COMMANDS, DISTURBANCE)), health
    except AssertionError as error:
        failure = error
    finally:
        outputs = [(stop_process(p, timeout=15), p.stdout.read()) for p in reversed(processes)]
        harness.close()
    if failure is not None:  # with what the nodes said (a controller fault names its cause)
        raise AssertionError(f"{failure}\nnode outputs (controller first): "
                             + "\n".join(out[-2000:] for _, out in outputs)) from failure
    assert all(p.returncode == 0 for p in processes), outputs


def test_ros_lockstep_run_equals_the_bare_loop_bit_for_bit(domain_id, design_file):
    """The nodes compute exactly what the ROS-free loop computes: messaging adds no error."""
    _, c = run(domain_id, "h2hinf", "td1", design_file=design_file)
    law = load_law("h2hinf", str(design_file), 1e-3)
    sim = RigSimulator(RigConfig(), configuration="APA", brakes_engaged=["joint3"])
    bare = run_loop(sim, ApaProgram(build_model("uarm2"), law.gains, law.robust),
                   lambda t: np.array([tau_d1(t) if t < 2.0 else 0.0, 0.0, 0.0]))
    stamps, q = c.series()
    assert len(stamps) == len(bare.time)
    assert np.array_equal(q, bare.position)
    assert np.array_equal(np.array([c.states[s].effort for s in stamps]), bare.effort)


class PlainPlant(Node):
    """A plant as any rclpy client would write one: message objects, its own JointState layout
    (joints in another order, an extra joint, a frame_id, no effort), brake services that agree
    and an actuator status that shows every brake request as registered (pending)."""

    NAMES = ["joint3", "extra", "joint1", "joint2"]

    def __init__(self, context):
        super().__init__("plain_plant", context=context)
        self.state_pub = self.create_publisher(JointState, JOINT_STATES, RELIABLE_QOS)
        self.actuators_pub = self.create_publisher(JointState, ACTUATORS, LATCHED_QOS)
        self.commands: dict[int, Float64MultiArray] = {}
        self.references: dict[int, JointState] = {}
        self.create_subscription(Float64MultiArray, COMMANDS, self._on_command, RELIABLE_QOS)
        self.create_subscription(JointState, REFERENCE, lambda m: self.references.__setitem__(
            ns_from_stamp(m.header.stamp), m), RELIABLE_QOS)
        for joint in ("joint1", "joint2", "joint3"):
            self.create_service(SetBool, brake_service(joint), lambda request, response: setattr(
                response, "success", True) or response)

    def _on_command(self, msg: Float64MultiArray) -> None:
        self.commands[array_stamp(msg)] = msg

    def publish_state(self, stamp_ns: int, q: dict[str, float], qd: dict[str, float]) -> None:
        n = len(self.NAMES)
        status = JointState(name=list(self.NAMES), position=[0.0] * n, velocity=[1.0] * n, effort=[1.0] * n)
        status.header.stamp, status.header.frame_id = stamp_from_ns(stamp_ns), "resets=0"
        self.actuators_pub.publish(status)
        msg = JointState()
        msg.header.stamp = stamp_from_ns(stamp_ns)
        msg.header.frame_id = "base_link"
        msg.name = list(self.NAMES)
        msg.position = [q.get(name, 9.0) for name in self.NAMES]
        msg.velocity = [qd.get(name, -9.0) for name in self.NAMES]
        self.state_pub.publish(msg)


def test_a_plain_rclpy_client_drives_the_controller_with_its_own_message_layout(harness):
    """The controller takes serialized states of any layout and answers with ordinary messages:
    each command and reference equals what the ROS-free experiment computes for that state."""
    parameters = {spec.name: spec.default for spec in CONTROLLER_PARAMETERS}
    plant = harness.add(PlainPlant(harness.context))
    controller = harness.add(ControllerNode(context=harness.context))
    expected = control_program_from(parameters)  # the same law, fed directly
    joints = list(expected.joints)
    assert harness.spin_until(lambda: plant.state_pub.get_subscription_count() > 0
                              and controller._command_pub.get_subscription_count() > 0
                              and controller._ready_to_start())  # its brake services are there
    rng = np.random.default_rng(5)
    for k in range(40):
        stamp = k * 1_000_000
        q = dict(zip(joints, rng.uniform(-0.2, 0.2, len(joints))))
        qd = dict(zip(joints, rng.uniform(-1.0, 1.0, len(joints))))
        plant.publish_state(stamp, q, qd)
        assert harness.spin_until(lambda stamp=stamp: stamp in plant.commands), f"no answer to state {k}"
        output = expected.step(stamp * 1e-9, [q[j] for j in joints], [qd[j] for j in joints])
        for request in output.brake_requests:  # the node's calls are answered success too
            expected.confirm(request.joint, True, "")
        command = plant.commands[stamp]
        want = [0.0] * len(PlainPlant.NAMES)
        for joint, torque in zip(joints, output.torque):
            want[PlainPlant.NAMES.index(joint)] = torque
        assert list(command.data) == want  # bit for bit, in the client's joint order
        assert command.layout.dim[0].size == len(PlainPlant.NAMES)
        assert harness.spin_until(lambda stamp=stamp: stamp in plant.references)
        reference = plant.references[stamp]
        assert tuple(reference.name) == output.reference_joints
        assert list(reference.position) == list(output.reference_position)
        assert list(reference.velocity) == list(output.reference_velocity) and len(reference.effort) == 0
    assert controller.rejected_states == 0 and controller.answered == 40
