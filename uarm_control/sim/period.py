"""One plant period, ``period(params, state, inputs)``: the pure-Python reference implementation.

:class:`PythonPeriod` and :class:`~.compiled.CompiledPeriod` are the two implementations of
:class:`Period`, built once from a rig's :class:`~.params.RigParams` and run on its
:class:`~.state.RigState`: :meth:`Period.advance` integrates one control period ``T`` with the
command and disturbance held (zero-order hold), applying the brake events that fall due between
substeps, then reads the sensors and checks the state; :meth:`Period.sense` reads the sensors only.

Inside the period the dynamics are integrated by ``substeps`` classical Runge–Kutta (RK4) steps.
A held joint (brake, or stiction) keeps its position to the bit and has zero velocity; the free
joints follow the constrained dynamics ``M_FF q̈_F = (τ + τ_d − b − τ_f)_F``. Friction is the
stick–slip model of :mod:`.friction`: at every substep a joint at rest whose holding torque stays
within its static level is held like a braked joint (the one that exceeds its level most breaks
away first); a sliding joint's velocity reversal inside a substep is located like a kink of the
model and its velocity set to exactly zero there. The drive (:mod:`.actuator`) turns the command
into the applied torque; the encoder reads the true position plus seeded Gaussian noise, quantized,
and the velocity is the filtered backward difference of the readings (:mod:`.nonidealities`).
"""
from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from .actuator import substep_torque, target_torque
from .nonidealities import filtered_velocity, quantize
from .params import RigParams
from .state import RigState, apply_due_events

__all__ = ["Period", "PythonPeriod", "solve_spd"]


class Period(Protocol):
    """One implementation of the plant period (the Python reference or the compiled kernel)."""

    def advance(self, state: RigState, command: list[float], tau_d: list[float] | None) -> None:
        """One period with ``command`` and ``tau_d`` held; raises ``ArithmeticError`` (non-finite
        state, a joint faster than ``max_velocity``), ``ValueError`` / ``OverflowError`` (a reading
        the encoder cannot count) or ``numpy.linalg.LinAlgError`` (a mass matrix not positive definite)."""

    def sense(self, state: RigState) -> None:
        """The encoder reading and velocity estimate of the current true state."""


class PythonPeriod:
    """The reference period on plain Python floats (any model; the compiled one is checked against it)."""

    def __init__(self, params: RigParams) -> None:
        self.params = p = params
        self.n = p.n
        self.model = p.model
        self.friction = p.friction
        self._friction_on = p.friction_on
        self._sticks = p.friction.sticks
        self._static_level = p.friction.static_level
        self._watch_velocity = list(p.watch_velocity)
        self._has_kinks = p.has_kinks
        self._ideal_drive = p.drive.ideal
        self._external = not p.drive.motor_disturbance
        self._resolution = p.config.encoder_resolution
        self._from_encoder = bool(p.config.velocity_from_encoder)
        self._max_velocity = p.config.max_velocity
        # the substep's working state: true q, qd; sliding joints, their directions, joints held
        self._q: list[float] = []
        self._qd: list[float] = []
        self._free: list[int] = []
        self._braked: list[int] = []
        self._moving: list[int] = []
        self._locked: list[int] = []
        self._direction = [0.0] * self.n

    # -- the period ------------------------------------------------------------------------------
    def advance(self, state: RigState, command: list[float], tau_d: list[float] | None) -> None:
        p, lay = self.params, state.layout
        target = target_torque(p.drive, state.delay_line, command, tau_d, state.motor_mask)
        external = tau_d if tau_d is not None and self._external else None
        constant = self._ideal_drive
        applied = target if constant else [0.0] * self.n
        lag = state.read(lay.LAG)
        self._load(state)
        for _ in range(p.substeps):
            if self._events_due(state):
                self._apply_events(state)
            torque = target if constant else substep_torque(target, lag, p.lag_decay, p.lag_weight)
            if not constant:
                applied = [a + t for a, t in zip(applied, torque)]
            self._substep(torque if external is None else [t + d for t, d in zip(torque, external)], p.substep)
            state.tick += 1
        if self._events_due(state):
            # events due exactly at the end of the period act before the state is reported
            self._apply_events(state)
        state.write(lay.Q, self._q)
        state.write(lay.QD, self._qd)
        state.write(lay.LAG, lag)
        state.step_index += 1
        state.write(lay.APPLIED, applied if constant else [a / p.substeps for a in applied])
        self.sense(state)
        self._check()

    def sense(self, state: RigState) -> None:
        lay = state.layout
        q = state.read(lay.Q)
        reading = [x + e for x, e in zip(q, state.noise.sample())] if state.noise.sigma else q
        position = quantize(reading, self._resolution)
        state.write(lay.POS, position)
        if self._from_encoder:
            estimate = filtered_velocity(self.params.velocity_alpha, 1.0 / self.params.period,
                                         state.read(lay.EST), position, state.read(lay.PREV))
            state.write(lay.EST, estimate)
            state.write(lay.PREV, position)
            state.write(lay.VEL, estimate)
        else:
            state.write(lay.VEL, state.s[lay.QD:lay.QD + self.n])  # ideal sensor: the true velocity

    def acceleration(self, state: RigState, q: list[float], qd: list[float], force: list[float]) -> list[float]:
        """Constrained joint accelerations with the brakes of ``state`` (held joints: 0; friction of
        the sliding joints in their velocities' directions)."""
        self._free = self._moving = state.free
        self._direction = [0.0 if v == 0.0 else math.copysign(1.0, v) for v in qd]
        return self._acceleration(q, qd, force)

    # -- steps -------------------------------------------------------------------------------------
    def _load(self, state: RigState) -> None:
        lay = state.layout
        self._q, self._qd = state.read(lay.Q), state.read(lay.QD)
        self._free, self._braked = state.free, state.braked
        self._moving, self._locked = state.free, state.braked

    @staticmethod
    def _events_due(state: RigState) -> bool:
        return bool(state.pending) and state.pending[0].tick <= state.tick

    def _apply_events(self, state: RigState) -> None:
        lay = state.layout
        state.write(lay.Q, self._q)
        state.write(lay.QD, self._qd)
        apply_due_events(self.params, state)
        self._load(state)

    def _check(self) -> None:
        if not all(math.isfinite(x) for x in self._q) or not all(math.isfinite(x) for x in self._qd):
            raise ArithmeticError(f"non-finite state q={self._q}, qd={self._qd}")
        fastest = max(abs(x) for x in self._qd)
        if fastest > self._max_velocity:
            raise ArithmeticError(f"joint speed {fastest:.3g} rad/s exceeds max_velocity "
                                  f"{self._max_velocity:g} rad/s")

    def _acceleration(self, q: list[float], qd: list[float], force: list[float]) -> list[float]:
        n = self.n
        qdd = [0.0] * n
        free = self._moving
        if not free:
            return qdd
        M, b = self.model.mass_matrix_and_bias_lists(q, qd)
        rhs_all = self._net_torque(force, b, qd)
        if len(free) == n:
            return solve_spd(M, rhs_all)
        x = solve_spd([[M[i][j] for j in free] for i in free], [rhs_all[i] for i in free])
        for k, i in enumerate(free):
            qdd[i] = x[k]
        return qdd

    def _net_torque(self, force: list[float], b: list[float], qd: list[float]) -> list[float]:
        """``force − b − τ_f`` per joint, friction of the sliding joints in their substep directions."""
        if not self._friction_on:
            return [force[i] - b[i] for i in range(self.n)]
        slide, direction = self.friction.sliding_torque, self._direction
        return [force[i] - b[i] - slide(i, qd[i], direction[i]) for i in range(self.n)]

    def _contact_state(self, force: list[float]) -> None:
        """Which free joints stick for the next substep, and the sliding joints' directions.

        A free joint at rest (velocity exactly 0) that can stick is held if the torque needed to
        hold it, with the others moving, is within its static level; else the joint whose
        holding torque exceeds its level most breaks away (in that torque's direction) and the
        rest are solved again.
        """
        free = self._free
        self._moving, self._locked = free, self._braked
        if not self._friction_on:
            return
        qd = self._qd
        self._direction = direction = [0.0 if v == 0.0 else math.copysign(1.0, v) for v in qd]
        candidates = [i for i in free if qd[i] == 0.0 and self._sticks[i]]
        if not candidates:
            return
        q, level = self._q, self._static_level
        M, b = self.model.mass_matrix_and_bias_lists(q, qd)
        stuck = list(candidates)
        while True:
            moving = [i for i in free if i not in stuck]
            rhs = self._net_torque(force, b, qd)
            qdd = solve_spd([[M[i][j] for j in moving] for i in moving], [rhs[i] for i in moving]) if moving else []
            worst, worst_excess = -1, 0.0
            for j in stuck:
                hold = force[j] - b[j] - sum(M[j][k] * a for k, a in zip(moving, qdd))
                excess = abs(hold) - level[j]
                if excess > worst_excess:
                    worst, worst_excess, worst_sign = j, excess, math.copysign(1.0, hold)
            if worst < 0:
                break
            stuck.remove(worst)
            direction[worst] = worst_sign
        self._moving = moving
        self._locked = sorted(self._braked + stuck)

    def _switching(self) -> list[float] | None:
        """The substep's switching functions: the model's kinks (of q), then ``direction·q̇`` of
        each watched sliding joint (it crosses zero where the joint stops)."""
        kinks = self.model.switching_functions(self._q) if self._has_kinks else None
        if not (self._friction_on and self._watch_velocity):
            return kinks
        qd, direction = self._qd, self._direction
        velocities = [direction[i] * qd[i] if direction[i] != 0.0 and i in self._moving else 1.0
                      for i in self._watch_velocity]
        return velocities if kinks is None else kinks + velocities

    def _substep(self, force: list[float], h: float, depth: int = 0) -> None:
        """One RK4 substep: stiction decided at its start; split at the first kink it would cross
        or where a sliding joint stops (that joint's velocity is then set to exactly zero)."""
        self._contact_state(force)
        s0 = self._switching()
        if s0 is None:
            self._rk4(force, h)
            return
        q0, qd0 = self._q, self._qd
        self._rk4(force, h)
        s1 = self._switching()
        assert s1 is not None  # None only without kinks and watched joints: fixed per rig, and s0 is not None
        crossings = [(a / (a - b), i) for i, (a, b) in enumerate(zip(s0, s1))
                     if (a < 0.0) != (b < 0.0) and a != b]
        if not crossings or depth >= 8:
            return
        fraction, index = min(crossings)  # the first switch reached
        a = s0[index]
        for _ in range(4):  # secant refinement of the crossing time of that switch
            self._q, self._qd = q0, qd0
            self._rk4(force, fraction * h)
            s = self._switching()
            assert s is not None  # as s1
            at = s[index]
            if abs(at) < 1e-14 or a == at:
                break
            fraction = min(1.0, max(1e-6, fraction * a / (a - at)))
        kinks = len(s0) - len(self._watch_velocity) if self._friction_on and self._watch_velocity else len(s0)
        if index >= kinks:  # a sliding joint stopped here: at rest exactly
            joint = self._watch_velocity[index - kinks]
            self._qd = list(self._qd)
            self._qd[joint] = 0.0
        self._substep(force, (1.0 - fraction) * h, depth + 1)

    def _rk4(self, force: list[float], h: float) -> None:
        q, qd, n, acc = self._q, self._qd, self.n, self._acceleration
        hh = 0.5 * h
        a1 = acc(q, qd, force)
        v2 = [qd[i] + hh * a1[i] for i in range(n)]
        a2 = acc([q[i] + hh * qd[i] for i in range(n)], v2, force)
        v3 = [qd[i] + hh * a2[i] for i in range(n)]
        a3 = acc([q[i] + hh * v2[i] for i in range(n)], v3, force)
        v4 = [qd[i] + h * a3[i] for i in range(n)]
        a4 = acc([q[i] + h * v3[i] for i in range(n)], v4, force)
        h6 = h / 6.0
        q_new = [q[i] + h6 * (qd[i] + 2.0 * (v2[i] + v3[i]) + v4[i]) for i in range(n)]
        qd_new = [qd[i] + h6 * (a1[i] + 2.0 * (a2[i] + a3[i]) + a4[i]) for i in range(n)]
        for i in self._locked:  # held joints (brake or stiction): position untouched to the bit, velocity 0
            q_new[i] = q[i]
            qd_new[i] = 0.0
        self._q, self._qd = q_new, qd_new


def solve_spd(A: list[list[float]], b: list[float]) -> list[float]:
    """Solve ``A x = b`` for a small symmetric positive definite ``A`` (Cholesky, plain floats).

    Raises ``numpy.linalg.LinAlgError`` if ``A`` is not positive definite.
    """
    n = len(b)
    if n == 1:
        if not A[0][0] > 0.0:
            raise np.linalg.LinAlgError("matrix is not positive definite")
        return [b[0] / A[0][0]]
    if n == 2:
        (a, c), (_, d) = A
        det = a * d - c * c
        if not (a > 0.0 and det > 0.0):
            raise np.linalg.LinAlgError("matrix is not positive definite")
        return [(d * b[0] - c * b[1]) / det, (a * b[1] - c * b[0]) / det]
    if n == 3:  # Cholesky written out
        (a11, a12, a13), (_, a22, a23), (_, _, a33) = A
        if not a11 > 0.0:
            raise np.linalg.LinAlgError("matrix is not positive definite")
        l11 = math.sqrt(a11)
        l21, l31 = a12 / l11, a13 / l11
        d22 = a22 - l21 * l21
        if not d22 > 0.0:
            raise np.linalg.LinAlgError("matrix is not positive definite")
        l22 = math.sqrt(d22)
        l32 = (a23 - l31 * l21) / l22
        d33 = a33 - l31 * l31 - l32 * l32
        if not d33 > 0.0:
            raise np.linalg.LinAlgError("matrix is not positive definite")
        l33 = math.sqrt(d33)
        y1 = b[0] / l11
        y2 = (b[1] - l21 * y1) / l22
        y3 = (b[2] - l31 * y1 - l32 * y2) / l33
        x3 = y3 / l33
        x2 = (y2 - l32 * x3) / l22
        return [(y1 - l21 * x2 - l31 * x3) / l11, x2, x3]
    L = [[0.0] * n for _ in range(n)]
    for i in range(n):
        Li = L[i]
        for j in range(i + 1):
            Lj = L[j]
            acc = A[i][j]
            for k in range(j):
                acc -= Li[k] * Lj[k]
            if i == j:
                if not acc > 0.0:
                    raise np.linalg.LinAlgError("matrix is not positive definite")
                Li[i] = math.sqrt(acc)
            else:
                Li[j] = acc / Lj[j]
    y = [0.0] * n
    for i in range(n):
        acc = b[i]
        Li = L[i]
        for k in range(i):
            acc -= Li[k] * y[k]
        y[i] = acc / Li[i]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n):
            acc -= L[k][i] * x[k]
        x[i] = acc / L[i][i]
    return x
