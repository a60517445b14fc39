"""The controller's supervision and fault path with the real nodes (issue 19, item 1).

Every reason a controller faults a run (``FaultReason``) is driven here, and each leaves the node
alive (its start service still answers), at zero torque, in phase 255, with an engage request
sent to every brake. A plant that is slow but alive never faults a run; a dead one does within
``DEAD_PLANT_BOUND_S`` (the 2-s lease, the graph check and a margin for a loaded machine).
"""
from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import pytest
from rclpy.node import Node
from ros_helpers import DEAD_PLANT_BOUND_S, Harness
from std_msgs.msg import Float64MultiArray, UInt8
from std_srvs.srv import SetBool, Trigger

from uarm_control.contract import (
    COMMANDS,
    PHASE,
    START_SERVICE,
    UARM_JOINTS,
    Phase,
    brake_service,
    motor_service,
)
from uarm_control.harness.inprocess import overrides
from uarm_control.harness.processes import NodeProcesses
from uarm_control.laws.supervision import FaultReason
from uarm_control.nodes.common import LATCHED_QOS, RELIABLE_QOS
from uarm_control.nodes.controller import ControllerNode
from uarm_control.nodes.plant import PlantNode

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENT_PLANT = {"brakes_engaged": "joint3"}


class Witness(Node):
    """Keeps the controller's commands and phases; with ``serve_brakes`` it also answers the brake
    services itself (a plant that is gone no longer does) and keeps every request."""

    def __init__(self, context, serve_brakes: bool = False) -> None:
        super().__init__("witness", context=context)
        self.commands: list[list[float]] = []
        self.phases: list[int] = []
        self.brake_requests: list[tuple[str, bool]] = []
        self.create_subscription(Float64MultiArray, COMMANDS, lambda m: self.commands.append(list(m.data)),
                                 RELIABLE_QOS)
        self.create_subscription(UInt8, PHASE, lambda m: self.phases.append(m.data), LATCHED_QOS)
        self.start = self.create_client(Trigger, START_SERVICE)
        if serve_brakes:
            for joint in UARM_JOINTS:
                self.create_service(SetBool, brake_service(joint), partial(self._brake, joint))

    def _brake(self, joint, request, response):
        self.brake_requests.append((joint, bool(request.data)))
        response.success, response.message = True, "witness"
        return response


def _spy_on_brakes(plant: PlantNode, refuse: bool = False) -> list[tuple[str, bool]]:
    """Record every brake request the plant's services get (and refuse them all with ``refuse``)."""
    calls: list[tuple[str, bool]] = []
    original = plant.set_brake

    def set_brake(joint: int, engage: bool) -> tuple[bool, str]:
        calls.append((plant.joint_names[joint], engage))
        return (False, "refused by the test") if refuse else original(joint, engage)
    plant.set_brake = set_brake
    return calls


def _running(harness: Harness, controller: ControllerNode, plant: PlantNode | None = None, after: float = 0.2):
    assert harness.spin_until(lambda: controller.program.phase == Phase.PHASE1
                              and (plant is None or plant.sim.time > after), 30), controller.program.phase


# -- one driver per fault reason: set the run up, provoke the fault; returns where brake requests go
def _plant_gone(harness):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(EXPERIMENT_PLANT)))
    controller = harness.add(ControllerNode(context=harness.context))
    _running(harness, controller, plant)
    harness.nodes.remove(plant)
    harness.executor.remove_node(plant)
    plant.destroy_node()  # its /joint_states publisher leaves the graph
    witness = harness.add(Witness(harness.context, serve_brakes=True))  # the brake services, now someone else's
    return controller, witness, witness.brake_requests


def _plant_silent(harness):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(
        {**EXPERIMENT_PLANT, "mode": "realtime", "watchdog_timeout": 30.0})))
    calls = _spy_on_brakes(plant)
    controller = harness.add(ControllerNode(context=harness.context, parameter_overrides=overrides(
        {"state_timeout": 0.3})))
    witness = harness.add(Witness(harness.context))
    _running(harness, controller, plant)
    plant._stop_stepping()  # alive (in the graph), but it publishes nothing any more
    return controller, witness, calls


def _brake_refused(harness):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(EXPERIMENT_PLANT)))
    calls = _spy_on_brakes(plant, refuse=True)  # the very first requests (t = 0) are refused
    controller = harness.add(ControllerNode(context=harness.context))
    witness = harness.add(Witness(harness.context))
    return controller, witness, calls


def _brake_unanswered(harness):
    # the release of joint 3 takes 0.5 s of plant time, its deadline is 25 ms: the lockstep run holds
    # at the deadline, the brake never acts, the call is never answered
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(
        {**EXPERIMENT_PLANT, "brake_release_delay": 0.5})))
    calls = _spy_on_brakes(plant)
    controller = harness.add(ControllerNode(context=harness.context, parameter_overrides=overrides(
        {"brake_answer_timeout": 0.5})))
    witness = harness.add(Witness(harness.context))
    return controller, witness, calls


def _actuator_changed(harness):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(EXPERIMENT_PLANT)))
    calls = _spy_on_brakes(plant)
    controller = harness.add(ControllerNode(context=harness.context))
    witness = harness.add(Witness(harness.context))
    _running(harness, controller, plant)
    witness.create_client(SetBool, motor_service("joint1")).call_async(SetBool.Request(data=False))
    return controller, witness, calls


def _broken_law(harness, torque: Callable[[], list[float]] | None):
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(EXPERIMENT_PLANT)))
    calls = _spy_on_brakes(plant)
    controller = harness.add(ControllerNode(context=harness.context))
    witness = harness.add(Witness(harness.context))
    _running(harness, controller, plant)
    original = controller.program.step

    def broken(t, q, qd):
        if torque is None:
            raise RuntimeError("injected by the test")
        out = original(t, q, qd)
        if out is not None:
            out.torque = torque()
        return out
    controller.program.step = broken
    return controller, witness, calls


DRIVERS = {
    FaultReason.PLANT_GONE: _plant_gone,
    FaultReason.PLANT_SILENT: _plant_silent,
    FaultReason.BRAKE_REFUSED: _brake_refused,
    FaultReason.BRAKE_UNANSWERED: _brake_unanswered,
    FaultReason.ACTUATOR_CHANGED: _actuator_changed,
    FaultReason.NONFINITE_OUTPUT: lambda harness: _broken_law(harness, lambda: [float("nan")] * 3),
    FaultReason.INTERNAL_ERROR: lambda harness: _broken_law(harness, None),
}


def test_every_fault_reason_has_a_driver():
    assert set(DRIVERS) == set(FaultReason)


@pytest.mark.parametrize("reason", list(FaultReason), ids=lambda r: r.name.lower())
def test_a_fault_leaves_the_controller_alive_at_zero_torque_in_phase_255_with_every_brake_requested(harness, reason):
    controller, witness, brake_requests = DRIVERS[reason](harness)
    assert harness.spin_until(lambda: controller.program.phase == Phase.FAULT, 20), controller.program.phase
    assert controller.program.fault_reason.startswith(reason.value), controller.program.fault_reason
    engage_all = {(joint, True) for joint in UARM_JOINTS}
    assert harness.spin_until(lambda: engage_all <= set(brake_requests), 10), brake_requests
    assert controller.fault_brakes_sent == set(UARM_JOINTS) and not controller.fault_brakes_pending
    assert harness.spin_until(lambda: witness.phases and witness.phases[-1] == Phase.FAULT, 5), witness.phases
    harness.spin_for(0.3)
    assert all(x == x for c in witness.commands for x in c)  # never a non-finite command
    if witness.commands:  # the last word is zero torque (a run refused at t = 0 never commanded)
        assert witness.commands[-1] == [0.0, 0.0, 0.0], witness.commands[-3:]
    answer = harness.call(witness.start, Trigger.Request())  # alive: its callbacks still run
    assert not answer.success and "255" in answer.message


def test_a_long_callback_of_its_own_never_counts_as_the_plants_silence(harness):
    """Realtime, state_timeout 0.3 s: the controller's executor is blocked for 1.5 s (as by a
    kernel compile on the first step); the plant kept publishing meanwhile; no fault."""
    plant = harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(
        {**EXPERIMENT_PLANT, "mode": "realtime", "watchdog_timeout": 30.0})))
    controller = harness.add(ControllerNode(context=harness.context, parameter_overrides=overrides(
        {"state_timeout": 0.3})))
    _running(harness, controller, plant)
    blocker = harness.add(Node("blocker", context=harness.context))
    blocked = []

    def block_once():
        if not blocked:
            blocked.append(time.monotonic())
            time.sleep(1.5)
    blocker.create_timer(0.05, block_once)
    harness.spin_until(lambda: blocked, 5)
    harness.spin_for(1.0)
    assert controller.program.phase in (Phase.PHASE1, Phase.PHASE2), controller.program.fault_reason


def _logs(folder: Path) -> str:
    return "\n".join(f"--- {log.name}\n" + "\n".join(log.read_text().splitlines()[-15:])
                     for log in sorted(folder.glob("*.log")))


def test_a_lockstep_plant_frozen_for_a_second_is_slow_not_dead_and_a_killed_one_faults_after_its_lease(
        tmp_path, domain_id, ros_context):
    """Separate processes, lockstep, default parameters: SIGSTOP the plant for 1 s mid-run (alive:
    its DDS lease of 2 s holds) — the run goes on; then kill -9 it — phase 255 once the lease
    expires (``DEAD_PLANT_BOUND_S``)."""
    harness = Harness(ros_context)
    phases: list[int] = []
    watch = harness.add(Node("watch", context=ros_context))
    watch.create_subscription(UInt8, PHASE, lambda m: phases.append(m.data), LATCHED_QOS)
    try:
        with NodeProcesses(domain_id, logs=tmp_path) as nodes:
            plant = nodes.start("plant_sim", "--params-file", str(ROOT / "config" / "plant.yaml"))
            nodes.start("controller", "--params-file", str(ROOT / "config" / "controller.yaml"),
                        "-p", "final_time:=600.0")
            assert harness.spin_until(lambda: bool({1, 2} & set(phases)), 60), (phases, _logs(tmp_path))
            os.kill(plant.pid, signal.SIGSTOP)
            harness.spin_for(1.0)
            os.kill(plant.pid, signal.SIGCONT)
            harness.spin_for(1.5)
            assert Phase.FAULT not in phases, _logs(tmp_path)
            killed = time.monotonic()
            plant.kill()
            assert harness.spin_until(lambda: Phase.FAULT in phases, 10), (phases, _logs(tmp_path))
            assert time.monotonic() - killed < DEAD_PLANT_BOUND_S
            assert "plant left the graph" in (tmp_path / "controller.log").read_text()
    finally:
        harness.close()
