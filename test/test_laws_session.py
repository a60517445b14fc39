"""The client-side session around a control program (``uarm_control.laws.session``), without ROS:
each rule checked against the fact it encodes, with a small fake program that records what it is asked."""
from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from uarm_control.contract import Phase
from uarm_control.laws.program import BrakeRequest, ControlOutput
from uarm_control.laws.session import ControlSession, Reply
from uarm_control.laws.supervision import FaultReason
from uarm_control.sim.lockstep import ActuatorStatus

JOINTS = ("a", "b")
Q, QD = [0.1, 0.2], [0.0, 0.0]


@dataclass(frozen=True)
class _Schedule:
    final_time: float = 1.0


class FakeProgram:
    """Answers torque ``torque(t)``; its ``n``-th output (from 0) makes the brake requests ``requests[n]``.

    ``wait_for_answers``: while a request is unanswered, :meth:`step` returns ``None``. A refused
    answer faults it at the next step (as the APA experiment does). From its ``done_from``-th output on: phase 3.
    """

    joints = JOINTS
    brake_joints = ("b",)
    targets = None
    schedule = _Schedule()

    def __init__(self, *, requests: dict[int, list[BrakeRequest]] | None = None, wait_for_answers: bool = False,
                 done_from: int | None = None, torque=lambda t: [1.0, 2.0]) -> None:
        self.requests = requests or {}
        self.wait_for_answers = wait_for_answers
        self.done_from = done_from
        self.torque = torque
        self.expected: tuple[dict[str, bool], tuple[str, ...]] = ({}, ())
        self.steps: list[float] = []
        self.confirmed: list[tuple[str, bool, str]] = []
        self.resets = -1
        self.reset()

    def reset(self) -> None:
        self.resets += 1
        self.fault_reason = ""
        self.outputs = 0
        self.started = False
        self.awaiting: set[str] = set()
        self.refused: tuple[str, str] | None = None

    @property
    def phase(self) -> Phase:
        if self.fault_reason:
            return Phase.FAULT
        if not self.started:
            return Phase.IDLE
        return Phase.DONE if self.done_from is not None and self.outputs > self.done_from else Phase.PHASE1

    def confirm(self, joint: str, success: bool, message: str) -> None:
        self.confirmed.append((joint, success, message))
        self.awaiting.discard(joint)
        if not success:
            self.refused = (joint, message)

    def fault(self, reason: str) -> None:
        if not self.fault_reason:
            self.fault_reason = reason

    def expected_actuators(self, t: float) -> tuple[dict[str, bool], tuple[str, ...]]:
        return self.expected

    def step(self, t, q, qd) -> ControlOutput | None:
        self.steps.append(t)
        if self.refused is not None:
            self.fault(FaultReason.BRAKE_REFUSED.text(f"{self.refused[0]}: {self.refused[1]}"))
        if self.fault_reason:
            return ControlOutput.faulted(len(JOINTS))
        self.started = True
        if self.wait_for_answers and self.awaiting:
            return None
        requests = list(self.requests.get(self.outputs, []))
        self.awaiting |= {r.joint for r in requests}
        self.outputs += 1
        return ControlOutput(self.torque(t), self.phase, JOINTS, list(q), list(qd), requests)


def status(stamp_ns: int, *, engaged=(0.0, 0.0), pending=(0.0, 0.0), resets: int = 0) -> ActuatorStatus:
    return ActuatorStatus(stamp_ns, JOINTS, tuple(engaged), tuple(pending), (1.0, 1.0), resets)


ENGAGE_B = {0: [BrakeRequest("b", True)]}


# -- the held command ---------------------------------------------------------------------------------------
def test_a_command_with_brake_requests_is_held_until_the_actuators_show_them_registered_at_its_stamp():
    program = FakeProgram(requests=ENGAGE_B)
    session = ControlSession(program)
    answer = session.answer(1000, Q, QD)
    assert answer.kind is Reply.HOLD and answer.stamp_ns == 1000 and answer.torque == [1.0, 2.0]
    assert answer.output is not None and answer.output.brake_requests == [BrakeRequest("b", True)]
    assert session.holding and dict(session.unanswered) == {"b": True}
    # an earlier status, even one showing the brake engaged, is not the plant registering this request
    assert session.actuators_seen(status(999, engaged=(0.0, 1.0))).kind is Reply.NOTHING
    # at the stamp, but the brake neither pending nor engaged: not registered yet
    assert session.actuators_seen(status(1000)).kind is Reply.NOTHING
    # a new state meanwhile waits; the program is not asked
    assert session.answer(2000, Q, QD).kind is Reply.WAIT and program.steps == [1000 * 1e-9]
    released = session.actuators_seen(status(1000, pending=(0.0, 1.0)))
    assert released.kind is Reply.COMMAND and released.stamp_ns == 1000 and released.torque == [1.0, 2.0]
    assert not session.holding
    assert session.actuators_seen(status(1000, pending=(0.0, 1.0))).kind is Reply.NOTHING  # released once
    assert session.answer(2000, Q, QD).kind is Reply.COMMAND


def test_a_status_that_already_shows_the_requests_releases_the_command_with_its_answer():
    session = ControlSession(FakeProgram(requests=ENGAGE_B))
    session.actuators_seen(status(1000, engaged=(0.0, 1.0)))  # realtime: the status is ahead of the state
    answer = session.answer(1000, Q, QD)
    assert answer.kind is Reply.COMMAND and answer.torque == [1.0, 2.0] and answer.output is not None
    assert not session.holding


def test_a_command_without_brake_requests_is_answered_at_once_and_release_serves_the_rig():
    session = ControlSession(FakeProgram(requests={1: [BrakeRequest("b", False)]}))
    assert session.answer(0, Q, QD).kind is Reply.COMMAND
    assert session.release() is None
    assert session.answer(1000, Q, QD).kind is Reply.HOLD
    released = session.release()  # the ROS-free rig registers the requests at once
    assert released is not None and released.kind is Reply.COMMAND and released.stamp_ns == 1000
    assert not session.holding and session.release() is None


# -- resets -------------------------------------------------------------------------------------------------
def _running_with_a_request(autostart: bool = True) -> tuple[FakeProgram, ControlSession]:
    program = FakeProgram(requests=ENGAGE_B)
    session = ControlSession(program, autostart=autostart)
    assert session.actuators_seen(status(0)).kind is Reply.NOTHING  # the reset count before any reset
    session.start()
    for stamp in (0, 1000, 2000):
        assert not session.stamp_seen(stamp) and session.may_answer()
        session.answer(stamp, Q, QD)
        session.release()
    assert dict(session.unanswered) == {"b": True} and program.resets == 0
    return program, session


def test_a_reset_seen_as_stamps_going_back_then_as_a_reset_count_is_handled_once():
    program, session = _running_with_a_request()
    assert session.stamp_seen(0)  # lockstep: stamps restart at 0
    assert program.resets == 1 and program.phase == Phase.IDLE and not session.unanswered
    assert session.actuators_seen(status(0, resets=1)).kind is Reply.NOTHING  # the same reset
    assert session.actuators_seen(status(0, resets=1)).kind is Reply.NOTHING
    assert program.resets == 1 and session.last_stamp_ns == 0
    assert session.actuators_seen(status(0, resets=2)).kind is Reply.RESET  # the next reset is one
    assert program.resets == 2


def test_a_reset_seen_as_a_reset_count_then_as_stamps_going_back_is_handled_once():
    program, session = _running_with_a_request()
    assert session.actuators_seen(status(2000, resets=1)).kind is Reply.RESET  # realtime: stamps go on
    assert program.resets == 1 and not session.unanswered and session.last_stamp_ns is None
    assert not session.stamp_seen(0)  # lockstep: the stamps that went back are the same reset
    assert program.resets == 1


def test_a_reset_drops_the_held_command_and_waits_for_a_start_again_without_autostart():
    program, session = _running_with_a_request(autostart=False)
    program.requests = {program.outputs: [BrakeRequest("b", False)]}
    assert session.answer(3000, Q, QD).kind is Reply.HOLD
    assert session.stamp_seen(0) and not session.holding
    assert not session.may_answer()  # back to waiting for a start
    assert session.actuators_seen(status(3000, pending=(0.0, 1.0))).kind is Reply.NOTHING  # nothing held


# -- start --------------------------------------------------------------------------------------------------
def test_states_are_answered_once_a_start_is_requested_and_the_client_is_ready():
    program = FakeProgram()
    session = ControlSession(program, autostart=False)
    asked: list[bool] = []

    def ready(value: bool):
        return lambda: asked.append(value) or value

    assert not session.may_answer(ready(True)) and asked == []  # no start requested: readiness not asked
    assert session.start()
    assert not session.may_answer(ready(False)) and asked == [False]
    assert session.may_answer(ready(True))
    session.answer(0, Q, QD)
    assert session.may_answer(ready(False)) and asked == [False, True]  # started: readiness no longer asked
    assert not session.start()  # running: a start request is refused


# -- brake answers ------------------------------------------------------------------------------------------
def test_a_due_brake_answer_makes_the_state_wait_and_is_passed_to_the_program():
    program = FakeProgram(requests=ENGAGE_B, wait_for_answers=True)
    session = ControlSession(program)
    session.answer(0, Q, QD)
    session.release()
    assert session.answer(1000, Q, QD).kind is Reply.WAIT  # asked again with the same state later
    assert not session.brake_answered("a", True, "no request")  # none made for a: ignored
    assert session.brake_answered("b", True, "engaged")
    assert program.confirmed == [("b", True, "engaged")] and not session.unanswered
    assert not session.brake_answered("b", True, "twice")
    assert session.answer(1000, Q, QD).kind is Reply.COMMAND
    assert program.confirmed == [("b", True, "engaged")]


def test_a_refused_brake_answer_faults_the_program_and_its_output_is_not_answered():
    program = FakeProgram(requests=ENGAGE_B)
    session = ControlSession(program)
    session.answer(0, Q, QD)
    session.release()
    assert session.brake_answered("b", False, "jammed")
    answer = session.answer(1000, Q, QD)
    assert answer.kind is Reply.FAULTED and answer.torque == []
    assert answer.reason == program.fault_reason == FaultReason.BRAKE_REFUSED.text("b: jammed")
    assert session.faulted
    steps = len(program.steps)
    assert session.answer(2000, Q, QD).kind is Reply.ZERO and len(program.steps) == steps


# -- the fault hold -----------------------------------------------------------------------------------------
def test_the_fault_hold_answers_zero_and_never_asks_the_program_again():
    program = FakeProgram(requests={1: [BrakeRequest("b", True)]})
    session = ControlSession(program)
    assert session.answer(0, Q, QD).kind is Reply.COMMAND
    assert session.answer(1000, Q, QD).kind is Reply.HOLD
    session.fault("stopped from outside")
    assert not session.holding and program.fault_reason == "stopped from outside"
    assert session.actuators_seen(status(1000, pending=(0.0, 1.0))).kind is Reply.NOTHING  # nothing released
    for stamp in (1000, 2000, 3000):
        answer = session.answer(stamp, Q, QD)
        assert answer.kind is Reply.ZERO and answer.stamp_ns == stamp and answer.torque == [0.0, 0.0]
        assert answer.output is not None and answer.output.phase == Phase.FAULT and not answer.output.brake_requests
    assert program.steps == [0.0, 1000 * 1e-9]
    session.fault("a second reason")
    assert program.fault_reason == "stopped from outside"


# -- done and non-finite torques ------------------------------------------------------------------------------
@pytest.mark.parametrize("hold_after_done", [False, True])
def test_done_without_hold_after_done_answers_no_command(hold_after_done):
    program = FakeProgram(done_from=2)
    session = ControlSession(program, hold_after_done=hold_after_done)
    for stamp in (0, 1000):
        assert session.answer(stamp, Q, QD).kind is Reply.COMMAND
    answer = session.answer(2000, Q, QD)
    assert answer.output is not None and answer.output.phase == Phase.DONE
    if hold_after_done:
        assert answer.kind is Reply.COMMAND and answer.torque == [1.0, 2.0]
    else:
        assert answer.kind is Reply.SILENT and answer.torque == []


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_nonfinite_torque_faults_and_is_never_answered(bad):
    program = FakeProgram(requests={1: [BrakeRequest("b", True)]}, torque=lambda t: [bad, 0.0] if t > 0 else [1.0, 2.0])
    session = ControlSession(program)
    assert session.answer(0, Q, QD).kind is Reply.COMMAND
    answer = session.answer(1000, Q, QD)
    assert answer.kind is Reply.FAULT and answer.torque == [] and not session.holding
    assert answer.reason.startswith(FaultReason.NONFINITE_OUTPUT.value) and "t=0.0000 s" in answer.reason
    assert program.fault_reason == answer.reason and session.faulted
    assert dict(session.unanswered) == {"b": True}  # its brake requests are still made
    assert session.answer(2000, Q, QD).kind is Reply.ZERO and len(program.steps) == 2


def test_the_done_rule_comes_before_the_finite_check():
    """A run over (no command) has no torque to check: its non-finite torque faults nothing."""
    session = ControlSession(FakeProgram(done_from=0, torque=lambda t: [math.nan, 0.0]), hold_after_done=False)
    assert session.answer(0, Q, QD).kind is Reply.SILENT and not session.faulted


# -- the actuator status ------------------------------------------------------------------------------------
def test_an_actuator_status_contradicting_the_running_program_faults_it():
    program = FakeProgram()
    program.expected = ({"b": True}, ("a",))
    session = ControlSession(program)
    assert session.actuators_seen(status(0)).kind is Reply.NOTHING  # idle: not checked
    session.answer(0, Q, QD)
    assert session.actuators_seen(status(0, engaged=(0.0, 1.0))).kind is Reply.NOTHING
    assert session.actuators_seen(status(0, pending=(0.0, 1.0))).kind is Reply.NOTHING  # switching: fine
    answer = session.actuators_seen(status(1000))
    assert answer.kind is Reply.FAULT and answer.reason == FaultReason.ACTUATOR_CHANGED.text(
        "b brake released by someone else")
    assert program.fault_reason == answer.reason and session.answer(2000, Q, QD).kind is Reply.ZERO
