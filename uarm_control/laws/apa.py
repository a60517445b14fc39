"""The two-phase APA experiment of seed 000 ("Experimental Results") as a pure state machine.

Configuration APA: joints 1 and 3 active, joint 2 passive. From ``q(0) = 0`` to the targets
(default [30°, 20°, 10°]):

phase 1 (``t0 ≤ t``)
    joint 3 braked; passive joint 2 follows a quintic to its target over ``T1`` (0.5 s) through
    its dynamic coupling with joint 1: computed torque on eq. 3 with ``a = {joint1}``,
    ``u = {joint2}`` plus the phase-1 robust controller. Joint 1 has no reference.
switch (``t ≥ t0 + switch_time``, 2.0 s)
    1. request joint 2's brake; the phase-1 law keeps joint 2 on target meanwhile;
    2. ``brake_settle_time`` later (plant time) the confirmation must be there; phase 2 begins:
       joint 1 (which has no reference in phase 1 and may still be drifting) follows a quintic
       from its current position *and velocity* to its target, ending at ``phase2_end``
       (4.0 s), by computed torque on the reduced model with joints 2 and 3 locked; joint 3's
       brake release is requested and joint 3 gets no torque until it is confirmed;
    3. ``brake_settle_time`` later that confirmation must be there too: joint 3 follows its own
       quintic from its current position and velocity to its target, also ending at ``phase2_end``; the phase-2 robust
       controller starts from zero state and the law is computed torque on the reduced model
       of joints 1 and 3.
done (``t ≥ t0 + final_time``, 5 s)
    phase 3 is reported; the phase-2 law keeps holding the targets.

Brake confirmations are *required at fixed plant times* rather than acted on when they arrive:
their arrival depends on wall-clock latency, the settle deadlines do not, so lockstep runs stay
bit-identical. If a confirmation is missing at its deadline :meth:`ApaProgram.step`
returns ``None`` ("wait"); a refused request faults the run (zero torque, phase 255).
All times are plant times; nothing here reads the plant's true parameters.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from enum import Enum
from typing import cast

from .. import kernels, seed000
from ..contract import UARM_JOINTS, Phase
from ..models import RobotModel
from .computed_torque import CompiledComputedTorque, ComputedTorque, PdGains, computed_torque
from .program import BrakeRequest, ControlOutput
from .robust import RobustController, robust_correction
from .supervision import FaultReason
from .trajectory import QuinticSegment

#: The UArm II's joints, base to tip.
J1, J2, J3 = UARM_JOINTS
#: Comparison tolerance for plant times (s): stamps are whole nanoseconds.
_EPS = 1e-9


class Stage(Enum):
    """Where the experiment is; :attr:`phase` is what ``/uarm/controller/phase`` reports for it."""

    IDLE = "idle"
    PHASE1 = "phase1"
    BRAKE2 = "brake2"        # joint 2's brake requested, the phase-1 law still running
    RELEASE3 = "release3"    # joint 2 braked, joint 1 driven alone, joint 3's release requested
    PHASE2 = "phase2"
    DONE = "done"
    FAULT = "fault"

    @property
    def phase(self) -> Phase:
        return _STAGE_PHASE[self]


_STAGE_PHASE = {Stage.IDLE: Phase.IDLE, Stage.PHASE1: Phase.PHASE1, Stage.BRAKE2: Phase.PHASE1,
                Stage.RELEASE3: Phase.PHASE2, Stage.PHASE2: Phase.PHASE2, Stage.DONE: Phase.DONE,
                Stage.FAULT: Phase.FAULT}


@dataclass(frozen=True)
class ApaSchedule:
    """Targets and timing of the experiment (seconds from the start, radians)."""

    targets: tuple[float, ...] = tuple(math.radians(x) for x in seed000.TARGETS_DEG)
    phase1_duration: float = seed000.PHASE1_DURATION
    switch_time: float = seed000.SWITCH_TIME
    phase2_end: float = seed000.PHASE2_END
    final_time: float = seed000.FINAL_TIME
    brake_settle_time: float = 0.025

    def __post_init__(self) -> None:
        if len(self.targets) != 3 or not all(math.isfinite(x) for x in self.targets):
            raise ValueError(f"targets must be three finite angles, got {self.targets}")
        if not (0.0 < self.phase1_duration <= self.switch_time):
            raise ValueError("need 0 < phase1_duration <= switch_time")
        if not (self.switch_time + 2.0 * self.brake_settle_time < self.phase2_end <= self.final_time):
            raise ValueError("need switch_time + 2 brake_settle_time < phase2_end <= final_time")
        if self.brake_settle_time <= 0.0:
            raise ValueError("brake_settle_time must be > 0")


@dataclass(frozen=True)
class StageLaw:
    """What a period of the current stage computes when nothing else happens in it: the law
    (:data:`~uarm_control.kernels.LAW_PHASE1`, ``LAW_JOINT1``, ``LAW_PHASE2``), the phase it
    reports, its references (one joint each: joint 2; or joints 1 and 3), its gains and its robust
    controller (``None``: no robust term). The fused loop (:mod:`uarm_control.fused_loop`) runs it."""

    law: int
    phase: Phase
    trajectories: tuple[QuinticSegment, ...]
    gains: PdGains
    robust: RobustController | None


#: The joints whose brake requests each stage's step checks (``_settled``); ``steady_until`` reads the same.
_STAGE_CHECKS = {Stage.PHASE1: (J2, J3), Stage.BRAKE2: (J2,), Stage.RELEASE3: (J3,), Stage.PHASE2: (),
                 Stage.DONE: ()}


def _first_row(condition: Callable[[float], bool], time_of: Callable[[int], float], lo: int, hi: int) -> int:
    """The first row ``j`` in ``[lo, hi)`` with ``condition(time_of(j))``, else ``hi``; ``condition``
    is monotone in time (false, then true), so a bisection finds it."""
    while lo < hi:
        mid = (lo + hi) // 2
        if condition(time_of(mid)):
            hi = mid
        else:
            lo = mid + 1
    return lo


def _past(elapsed: float, offset: float) -> bool:
    """Whether ``elapsed`` s since the start has reached the schedule's time ``offset`` (plant-time
    stamps are whole nanoseconds: :data:`_EPS`)."""
    return elapsed + _EPS >= offset


def _reached(deadline: float) -> Callable[[float], bool]:
    """Whether plant time ``t`` is at or past ``deadline`` (``_settled``'s test, negated)."""
    return lambda t: not t + _EPS < deadline


@dataclass
class _Pending:
    request: BrakeRequest
    deadline: float
    result: tuple[bool, str] | None = None


class ApaProgram:
    """Controller logic of the APA experiment, one call of :meth:`step` per plant state.

    Parameters
    ----------
    model:
        The *nominal* UArm II model (``joint1..3``).
    gains:
        ``{1: PdGains (joint 2), 2: PdGains (joints 1, 3)}`` — Table 2.
    robust:
        ``{1: controller or None, 2: controller or None}``; ``None`` is computed torque with PD
        only (``law:=ct``).
    schedule:
        Targets and times.
    coupling_floor:
        Guard on the phase-1 coupling ``M_21`` (kg·m²): see ``partition_terms``.
    period:
        Control period T (s). The torque is held over each period (zero-order hold), so the
        acceleration feedforward is the reference's *mean* acceleration over the coming period,
        ``(q̇_d(t + T) - q̇_d(t)) / T``: the exact ZOH discretization of eq. 5's ``q̈_d`` term
        (with ``q̈_d(t)`` itself the tracking error lags by about ``T/2`` of reference jerk).
    kernel:
        Computed torque in ``python`` (:func:`computed_torque`, the reference) or ``compiled``
        (:class:`CompiledComputedTorque`); ``auto``: compiled when numba imports.
    """

    JOINTS = UARM_JOINTS
    #: The joints it answers for, and those whose brakes it switches.
    joints = UARM_JOINTS
    brake_joints = (J2, J3)

    def __init__(self, model: RobotModel, gains: Mapping[int, PdGains],
                 robust: Mapping[int, RobustController | None] | None = None,
                 schedule: ApaSchedule | None = None, coupling_floor: float = 0.02,
                 period: float = 1e-3, kernel: str = kernels.AUTO) -> None:
        if tuple(model.joint_names) != self.JOINTS:
            raise ValueError(f"the APA experiment needs the UArm II joints {self.JOINTS}, got {model.joint_names}")
        if len(gains[1].Kp) != 1 or len(gains[2].Kp) != 2:
            raise ValueError("phase-1 gains need one entry (joint 2), phase-2 gains two (joints 1, 3)")
        self.model = model
        self.gains = dict(gains)
        self.robust = {1: None, 2: None, **dict(robust or {})}
        self.schedule = schedule or ApaSchedule()
        self.coupling_floor = float(coupling_floor)
        if not period > 0.0:
            raise ValueError(f"control period must be > 0, got {period}")
        self.period = float(period)
        self.targets = [float(x) for x in self.schedule.targets]
        self._joint1_gains = PdGains(self.gains[2].Kp[:1], self.gains[2].Kv[:1])
        self.kernel = kernels.resolve_kernel(kernel)
        if self.kernel == kernels.COMPILED and getattr(model, "kernel_constants", lambda: None)() is None:
            self.kernel = kernels.PYTHON
        if self.kernel == kernels.COMPILED:
            self._law: Callable[..., ComputedTorque] = CompiledComputedTorque(model)
        else:
            self._law = lambda q, qd, **kwargs: computed_torque(model, q, qd, **kwargs)
        self.reset()

    def reset(self) -> None:
        """Back to idle (not started)."""
        self.stage = Stage.IDLE
        self.t0: float | None = None
        self.fault_reason = ""
        self.guard_activations = 0
        self._pending: dict[str, _Pending] = {}
        self._trajectory1: QuinticSegment | None = None
        self._joint1_trajectory: QuinticSegment | None = None
        self._joint3_trajectory: QuinticSegment | None = None
        for controller in self.robust.values():
            if controller is not None:
                controller.reset()

    # -- brake confirmations -------------------------------------------------------------------
    def confirm(self, joint: str, success: bool, message: str) -> None:
        """Feed the answer of a brake request made for ``joint``."""
        pending = self._pending.get(joint)
        if pending is not None and pending.result is None:
            pending.result = (bool(success), message)

    def _request(self, joint: str, engage: bool, t: float, out: list[BrakeRequest]) -> None:
        request = BrakeRequest(joint, engage)
        self._pending[joint] = _Pending(request, t + self.schedule.brake_settle_time)
        out.append(request)

    def _settled(self, joints: tuple[str, ...], t: float) -> bool | None:
        """True when the requests of ``joints`` are confirmed and their deadline has passed;
        None when a deadline has passed without confirmation (wait); False before the deadline.
        A refused request faults the experiment."""
        ready = True
        for joint in joints:
            pending = self._pending.get(joint)
            if pending is None:
                continue
            if pending.result is not None and not pending.result[0]:
                self._fault(FaultReason.BRAKE_REFUSED.text(f"{joint}: {pending.result[1]}"))
                return False
            if t + _EPS < pending.deadline:
                ready = False
            elif pending.result is None:
                return None
        return ready

    def _fault(self, reason: str) -> None:
        self.stage = Stage.FAULT
        self.fault_reason = reason

    def fault(self, reason: str) -> None:
        """Stop the experiment from outside (a supervision rule of the node): zero torque, phase 255."""
        if self.stage is not Stage.FAULT:
            self._fault(reason)

    #: Brake state each stage requires, ``{joint: engaged}`` (joints being switched are left out).
    _STAGE_BRAKES = {Stage.PHASE1: {J1: False, J2: False, J3: True}, Stage.BRAKE2: {J1: False, J3: True},
                     Stage.RELEASE3: {J1: False, J2: True}, Stage.PHASE2: {J1: False, J2: True, J3: False},
                     Stage.DONE: {J1: False, J2: True, J3: False}}

    def expected_actuators(self, t: float) -> tuple[dict[str, bool], tuple[str, ...]]:
        """What the plant's actuator status at plant time ``t`` must show while the experiment runs:
        ``({joint: brake engaged}, joints whose motor must be on)``. Joints whose brake request is
        unconfirmed or whose settle deadline is after ``t`` are left out; empty when idle or faulted."""
        brakes = dict(self._STAGE_BRAKES.get(self.stage, {}))
        for joint, pending in self._pending.items():
            if pending.result is None or pending.deadline > t + _EPS:
                brakes.pop(joint, None)
        motors = (J1, J3) if self.stage in self._STAGE_BRAKES else ()
        return brakes, motors

    # -- the loop ----------------------------------------------------------------------------------
    def stage_law(self) -> StageLaw | None:
        """The law the current stage runs in a period where nothing else happens (``None`` while
        idle or faulted)."""
        stage = self.stage
        if stage in (Stage.PHASE1, Stage.BRAKE2):
            assert self._trajectory1 is not None  # set on leaving IDLE
            return StageLaw(kernels.LAW_PHASE1, Phase.PHASE1, (self._trajectory1,), self.gains[1], self.robust[1])
        if stage in (Stage.RELEASE3, Stage.PHASE2, Stage.DONE):
            assert self._joint1_trajectory is not None and self._joint3_trajectory is not None
            trajectories = (self._joint1_trajectory, self._joint3_trajectory)
            if stage == Stage.RELEASE3:
                return StageLaw(kernels.LAW_JOINT1, Phase.PHASE2, trajectories, self._joint1_gains, None)
            return StageLaw(kernels.LAW_PHASE2, Phase.DONE if stage == Stage.DONE else Phase.PHASE2, trajectories,
                            self.gains[2], self.robust[2])
        return None

    def steady_until(self, time_of: Callable[[int], float], first: int, last: int) -> int:
        """The first row ``j`` in ``[first, last)`` at which :meth:`step` may do more than run
        :meth:`stage_law` (a stage change, a settle deadline, a brake request, a wait or a fault),
        else ``last``; ``time_of(j)`` is the plant time of row ``j`` (increasing). ``first`` when that
        row itself may. The conditions are :meth:`step`'s own expressions."""
        checks = _STAGE_CHECKS.get(self.stage)
        if checks is None or first >= last:
            return first
        t = time_of(first)
        bound = last
        for joint in checks:
            pending = self._pending.get(joint)
            if pending is None:
                continue
            if pending.result is not None and not pending.result[0]:
                return first  # refused: the step faults
            if t + _EPS < pending.deadline:
                bound = _first_row(_reached(pending.deadline), time_of, first, bound)
            elif pending.result is None or self.stage in (Stage.BRAKE2, Stage.RELEASE3):
                return first  # a wait, or the stage changes now
        t0 = cast(float, self.t0)
        limit = {Stage.PHASE1: self.schedule.switch_time, Stage.PHASE2: self.schedule.final_time}.get(self.stage)
        if limit is not None:
            bound = _first_row(lambda tj: _past(tj - t0, limit), time_of, first, bound)
        return bound

    def step(self, t: float, q: Iterable[float], qd: Iterable[float]) -> ControlOutput | None:
        """Control output for the plant state ``(q, qd)`` at plant time ``t`` (s).

        Returns ``None`` when a brake confirmation that must be in by now has not arrived:
        the caller should answer this state once it has (call :meth:`confirm`, then ``step``
        again with the same state).
        """
        if self.stage == Stage.FAULT:  # zero torque from the fault on (also one made while idle)
            return ControlOutput.faulted(3)
        q = [float(x) for x in q]
        qd = [float(x) for x in qd]
        requests: list[BrakeRequest] = []
        if self.stage == Stage.IDLE:
            self.t0 = t
            self._trajectory1 = QuinticSegment.between(t, t + self.schedule.phase1_duration,
                                                       q[1:2], self.targets[1:2], qd[1:2])
            self._request(J3, True, t, requests)   # phase 1 needs joint 3 locked ...
            self._request(J2, False, t, requests)  # ... and joint 2 free
            self.stage = Stage.PHASE1
        t0 = cast(float, self.t0)  # set on leaving IDLE
        elapsed = t - t0
        if self.stage == Stage.PHASE1:
            settled = self._settled(_STAGE_CHECKS[Stage.PHASE1], t)
            if settled is None:
                return None
            if _past(elapsed, self.schedule.switch_time) and settled is not False:
                self._request(J2, True, t, requests)
                self.stage = Stage.BRAKE2
        if self.stage == Stage.BRAKE2:
            settled = self._settled(_STAGE_CHECKS[Stage.BRAKE2], t)
            if settled is None:
                return None
            if settled:
                end = t0 + self.schedule.phase2_end
                self._joint1_trajectory = QuinticSegment.between(t, end, q[0:1], self.targets[0:1], qd[0:1])
                self._joint3_trajectory = QuinticSegment.between(t, end, q[2:3], q[2:3])  # held until released
                self._request(J3, False, t, requests)
                self.stage = Stage.RELEASE3
        if self.stage == Stage.RELEASE3:
            settled = self._settled(_STAGE_CHECKS[Stage.RELEASE3], t)
            if settled is None:
                return None
            if settled:
                end = t0 + self.schedule.phase2_end
                self._joint3_trajectory = QuinticSegment.between(t, end, q[2:3], self.targets[2:3], qd[2:3])
                if self.robust[2] is not None:
                    self.robust[2].reset()
                self.stage = Stage.PHASE2
        if self.stage in (Stage.PHASE2, Stage.DONE) and _past(elapsed, self.schedule.final_time):
            self.stage = Stage.DONE
        if self.stage == Stage.FAULT:
            return ControlOutput.faulted(3, requests)
        output = self._phase1(q, qd, t) if self.stage in (Stage.PHASE1, Stage.BRAKE2) else self._phase2(q, qd, t)
        output.brake_requests = requests
        return output

    def _reference(self, trajectory: QuinticSegment, t: float) -> tuple[list[float], list[float], list[float]]:
        """Position and velocity at ``t``; mean acceleration over ``[t, t + T]`` (ZOH feedforward)."""
        pos, vel, _ = trajectory.evaluate(t)
        _, vel_next, _ = trajectory.evaluate(t + self.period)
        return pos, vel, [(b - a) / self.period for a, b in zip(vel, vel_next)]

    def _phase1(self, q: list[float], qd: list[float], t: float) -> ControlOutput:
        assert self._trajectory1 is not None  # set on leaving IDLE, before phase 1
        pos, vel, acc = self._reference(self._trajectory1, t)
        v = self._robust_term(1, [pos[0] - q[1]])
        law = self._law(q, qd, active=[0], passive=[1], q_ref=pos, qd_ref=vel,
                              qdd_ref=acc, gains=self.gains[1], v=v, coupling_floor=self.coupling_floor)
        self.guard_activations += law.guarded
        return ControlOutput(law.torque, Phase.PHASE1, (J2,), pos, vel, guarded=law.guarded)

    def _phase2(self, q: list[float], qd: list[float], t: float) -> ControlOutput:
        # both set on entering RELEASE3, the first stage that runs the phase-2 law
        assert self._joint1_trajectory is not None and self._joint3_trajectory is not None
        p1, v1, a1 = self._reference(self._joint1_trajectory, t)
        p3, v3, a3 = self._reference(self._joint3_trajectory, t)
        pos, vel = p1 + p3, v1 + v3
        phase = Phase.DONE if self.stage == Stage.DONE else Phase.PHASE2
        if self.stage == Stage.RELEASE3:  # joint 3 still braked: drive joint 1 alone, no robust term yet
            law = self._law(q, qd, active=[0], passive=[], q_ref=p1, qd_ref=v1,
                                  qdd_ref=a1, gains=self._joint1_gains)
        else:
            v = self._robust_term(2, [pos[0] - q[0], pos[1] - q[2]])
            law = self._law(q, qd, active=[0, 2], passive=[], q_ref=pos, qd_ref=vel,
                                  qdd_ref=a1 + a3, gains=self.gains[2], v=v)
        return ControlOutput(law.torque, phase, (J1, J3), pos, vel)

    def _robust_term(self, phase: int, error: list[float]) -> list[float] | None:
        controller = self.robust[phase]
        return None if controller is None else robust_correction(controller, error)

    @property
    def phase(self) -> Phase:
        """What ``/uarm/controller/phase`` reports now."""
        return self.stage.phase
