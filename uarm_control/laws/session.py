"""The client side of a control program: what a controller keeps around it between plant states.

A :class:`ControlSession` wraps one :class:`~uarm_control.laws.program.ControlProgram` and owns
the rules that turn plant states, actuator status and brake answers into what the controller does.
It is driven by plant time only (state stamps in ns) and knows no ROS: the controller node
(``nodes/controller.py``) feeds it what it receives and publishes what it answers (futures,
wall-clock supervision, publishers and logging stay there), and
:func:`uarm_control.experiment.run_loop` drives it from the ROS-free rig. The rules:

start
    States are answered only once a start was requested (``autostart``, or :meth:`~ControlSession.start`)
    and, while the program is idle, only when the client is ready to start it (its brake services
    and listeners there: :meth:`~ControlSession.may_answer`).
reset
    A plant reset shows as state stamps going backwards (lockstep: stamps restart at 0) or as a new
    reset count in the actuator status (realtime: stamps go on). Whichever shows first resets the
    session (program back to idle, brake requests and held command dropped, the start again
    ``autostart``'s); the other sign of the same reset is not a second one.
brake requests
    The requests of an answer are pending until :meth:`~ControlSession.brake_answered`, which passes
    the answer to the program (``confirm``). A program that needs an answer returns ``None``:
    the state waits (:attr:`Reply.WAIT`); a refused one faults the program itself
    (:attr:`Reply.FAULTED`).
held command
    The command answering a state at which brake requests are made is held until an actuator status
    stamped at or after that state shows them registered
    (:func:`uarm_control.sim.lockstep.requests_registered`), so they take effect at that state's
    plant time whatever the latency (:attr:`Reply.HOLD`, released by
    :meth:`~ControlSession.actuators_seen`, or :meth:`~ControlSession.release` for a plant that
    registers them at once).
done
    Without ``hold_after_done`` an answer in phase 3 carries no command (:attr:`Reply.SILENT`): a
    lockstep plant stops there.
faults
    A non-finite torque is never answered and faults the run, as does an actuator status that
    contradicts what the running program relies on (:attr:`Reply.FAULT`). From a fault on (the
    program's own, the session's or :meth:`~ControlSession.fault` from outside) every state is
    answered with zero torque and the program is not asked again (:attr:`Reply.ZERO`), so a
    lockstep plant steps on and the requested brakes engage.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from types import MappingProxyType

from ..contract import Phase
from ..models.base import FloatArray
from ..sim.lockstep import ActuatorStatus, actuator_fault, requests_registered
from .program import ControlOutput, ControlProgram
from .supervision import FaultReason

__all__ = ["RUNNING", "Answer", "ControlSession", "Reply"]

#: The phases in which a program runs (and the actuator status is checked against it).
RUNNING = (Phase.PHASE1, Phase.PHASE2)


class Reply(Enum):
    """What the controller does with a plant state (:meth:`ControlSession.answer`) or an actuator
    status (:meth:`ControlSession.actuators_seen`)."""

    COMMAND = "command"
    """Publish :attr:`Answer.torque` as the answer to the state stamped :attr:`Answer.stamp_ns`."""
    HOLD = "hold"
    """The answer's brake requests are made; its command is held until the plant shows them."""
    WAIT = "wait"
    """A brake answer is due (or a command is still held): answer this state again later."""
    SILENT = "silent"
    """Phase 3 without ``hold_after_done``: the output is published, no command (the run is over)."""
    ZERO = "zero"
    """The fault hold: zero torque, the program not asked."""
    FAULTED = "faulted"
    """The program faulted itself at this state (a refused brake request): its output is not
    published; the controller's fault path runs (:attr:`Answer.reason`)."""
    FAULT = "fault"
    """The session faulted the run (a non-finite torque, never answered; an actuator changed by
    someone else): the controller's fault path runs (:attr:`Answer.reason`)."""
    RESET = "reset"
    """The actuator status shows a plant reset: the session is back to idle."""
    NOTHING = "nothing"
    """An actuator status that changes nothing (no held command released)."""


@dataclass(frozen=True)
class Answer:
    """One decision of a :class:`ControlSession`."""

    kind: Reply
    stamp_ns: int | None = None
    """The state it answers (``None`` for an actuator status that releases nothing)."""
    torque: list[float] = field(default_factory=list)
    """:attr:`Reply.COMMAND`, :attr:`Reply.HOLD`, :attr:`Reply.ZERO`: the torques, in the program's joint order."""
    output: ControlOutput | None = None
    """The program's output for the state (phase, reference, brake requests); on :attr:`Reply.ZERO`
    the phase-255 one. ``None`` on :attr:`Reply.WAIT` and on the answers to an actuator status."""
    reason: str = ""
    """:attr:`Reply.FAULTED`, :attr:`Reply.FAULT`: why the run faulted."""


@dataclass(frozen=True)
class _Held:
    """A command held until the plant shows its state's brake requests registered."""

    stamp_ns: int
    requests: dict[str, bool]
    torque: list[float]


class ControlSession:
    """The state a controller keeps around ``program`` between plant states, and its rules.

    Parameters
    ----------
    program:
        The program it drives (one :meth:`~ControlProgram.step` per answered state).
    autostart:
        Start at the first state (else after :meth:`start`, and again after every reset).
    hold_after_done:
        Go on answering states with commands in phase 3 (else answer them :attr:`Reply.SILENT`).
    """

    def __init__(self, program: ControlProgram, *, autostart: bool = True, hold_after_done: bool = True) -> None:
        self.program = program
        self.autostart = bool(autostart)
        self.hold_after_done = bool(hold_after_done)
        self._start_requested = self.autostart
        self._requests: dict[str, bool] = {}  # joint -> engage, made and not answered yet
        self._held: _Held | None = None
        self._actuators: ActuatorStatus | None = None
        self._last_stamp_ns: int | None = None
        self._resets: int | None = None
        self._absorb_next_reset = False  # a reset already seen as plant time going backwards

    # -- what it holds --------------------------------------------------------------------------
    @property
    def unanswered(self) -> Mapping[str, bool]:
        """The brake requests made and not answered yet, ``{joint: engage}`` in the order made."""
        return MappingProxyType(self._requests)

    @property
    def holding(self) -> bool:
        """A command waits for the plant to show its brake requests (new states wait too)."""
        return self._held is not None

    @property
    def faulted(self) -> bool:
        """The fault hold: the program is in phase 255."""
        return self.program.phase == Phase.FAULT

    @property
    def last_stamp_ns(self) -> int | None:
        """The stamp of the last state seen (``None`` before the first and after a realtime reset)."""
        return self._last_stamp_ns

    # -- start and resets -----------------------------------------------------------------------
    def start(self) -> bool:
        """A start request: the program starts at the next state; ``False`` (ignored) unless it is idle."""
        if self.program.phase != Phase.IDLE:
            return False
        self._start_requested = True
        return True

    def stamp_seen(self, stamp_ns: int) -> bool:
        """A new state stamped ``stamp_ns`` arrived. ``True`` if plant time went backwards: a reset,
        and the session is back to idle (the reset count that follows is then not a second one)."""
        reset = self._last_stamp_ns is not None and stamp_ns < self._last_stamp_ns
        if reset:
            self._restart()
            self._absorb_next_reset = True
        self._last_stamp_ns = stamp_ns
        return reset

    def may_answer(self, ready_to_start: Callable[[], bool] = lambda: True) -> bool:
        """Whether the state just seen is to be answered: a start was requested and, if the program
        has not started, ``ready_to_start()`` (asked only then). If not, no answer (a lockstep plant
        re-publishes the state)."""
        if not self._start_requested:
            return False
        return self.program.phase != Phase.IDLE or ready_to_start()

    def actuators_seen(self, status: ActuatorStatus) -> Answer:
        """The plant's actuator status: :attr:`Reply.RESET` (a reset count not seen as stamps going
        back), :attr:`Reply.FAULT` (it contradicts the running program), :attr:`Reply.COMMAND` (the
        held command, its brake requests now registered) or :attr:`Reply.NOTHING`."""
        previous, self._resets = self._resets, status.resets
        self._actuators = status
        if previous is not None and status.resets != previous:
            if self._absorb_next_reset:
                self._absorb_next_reset = False  # handled when the stamps went back
            else:  # realtime: stamps go on, the reset shows here only
                self._restart()
                self._last_stamp_ns = None
                return Answer(Reply.RESET)
        if self.program.phase in RUNNING:
            brakes, motors = self.program.expected_actuators(status.stamp_ns * 1e-9)
            problem = actuator_fault(status, brakes, motors)
            if problem is not None:
                reason = FaultReason.ACTUATOR_CHANGED.text(problem)
                self.fault(reason)
                return Answer(Reply.FAULT, reason=reason)
        released = self._release_if_registered()
        return Answer(Reply.NOTHING) if released is None else released

    def _restart(self) -> None:
        """Back to idle after a plant reset (and to waiting for a start without ``autostart``)."""
        self.program.reset()
        self._requests.clear()
        self._held = None
        self._start_requested = self.autostart

    # -- answering ------------------------------------------------------------------------------
    def answer(self, stamp_ns: int, q: Sequence[float] | FloatArray, qd: Sequence[float] | FloatArray) -> Answer:
        """What to do with the state ``(q, q̇)`` (the program's joints) stamped ``stamp_ns``, one that
        :meth:`may_answer` let through; asked again with the same state after :attr:`Reply.WAIT`."""
        if self._held is not None:
            return Answer(Reply.WAIT, stamp_ns)
        if self.faulted:
            n = len(self.program.joints)
            return Answer(Reply.ZERO, stamp_ns, [0.0] * n, ControlOutput.faulted(n))
        output = self.program.step(stamp_ns * 1e-9, q, qd)
        if output is None:
            return Answer(Reply.WAIT, stamp_ns)
        if output.phase == Phase.FAULT:
            return Answer(Reply.FAULTED, stamp_ns, output=output, reason=self.program.fault_reason)
        for request in output.brake_requests:
            self._requests[request.joint] = request.engage
        if output.phase == Phase.DONE and not self.hold_after_done:
            return Answer(Reply.SILENT, stamp_ns, output=output)
        if not all(math.isfinite(x) for x in output.torque):
            reason = FaultReason.NONFINITE_OUTPUT.text(f"{output.torque} at t={stamp_ns * 1e-9:.4f} s")
            self.fault(reason)
            return Answer(Reply.FAULT, stamp_ns, output=output, reason=reason)
        if not output.brake_requests:
            return Answer(Reply.COMMAND, stamp_ns, output.torque, output)
        self._held = _Held(stamp_ns, {r.joint: r.engage for r in output.brake_requests}, list(output.torque))
        released = self._release_if_registered()
        if released is not None:  # the last actuator status already shows them
            return Answer(Reply.COMMAND, stamp_ns, released.torque, output)
        return Answer(Reply.HOLD, stamp_ns, output.torque, output)

    def release(self) -> Answer | None:
        """The held command (:attr:`Reply.COMMAND`), released without an actuator status: for a plant
        that registers brake requests at once (the ROS-free rig). ``None`` if none is held."""
        held, self._held = self._held, None
        return None if held is None else Answer(Reply.COMMAND, held.stamp_ns, held.torque)

    def _release_if_registered(self) -> Answer | None:
        held, status = self._held, self._actuators
        if held is None or status is None or not requests_registered(status, held.stamp_ns, held.requests):
            return None
        return self.release()

    # -- brakes and faults ------------------------------------------------------------------------
    def brake_answered(self, joint: str, success: bool, message: str) -> bool:
        """The answer to the unanswered brake request of ``joint``, passed to the program; ``False``
        (ignored) if none is unanswered."""
        if joint not in self._requests:
            return False
        del self._requests[joint]
        self.program.confirm(joint, success, message)
        return True

    def fault(self, reason: str) -> None:
        """Stop the run (a supervision rule): the program faults, no command stays held, and every
        state from now on is answered :attr:`Reply.ZERO`."""
        self.program.fault(reason)
        self._held = None
