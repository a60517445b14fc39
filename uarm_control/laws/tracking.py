"""Tracking with the Chen–Lee–Feng nonlinear H∞ law (seed 001) on a fully actuated arm.

The applied torque (eq. 57) on the *nominal* model ``M_0, C_0, G_0``:

.. math:: \\tau^* = M_0(q)\\bigl(\\ddot q_r - T_{11}^{-1}T_{12}\\dot{\\tilde q}
          - T_{11}^{-1} M_0^{-1}(q)(C_0(q,\\dot q) B^T T_0 \\tilde x - u^*)\\bigr)
          + C_0(q,\\dot q)\\dot q + G_0(q), \\qquad u^* = -R^{-1} B^T T_0 \\tilde x  \\ (58)

with ``x̃ = [q̇ − q̇_r; q − q_r]`` (eq. 7). The printed eqs. 15, 45 and 57 put ``q̈`` (or ``q̃̈``)
after ``T11⁻¹T12``; the derivation (``M_0 ż̃₁ + C_0 z̃₁ = u`` with ``z̃₁ = T11 q̃̇ + T12 q̃``, eq.
12) gives the velocity error ``q̃̇``: that is what is used (docs/assumptions.md, E2). With the
perfect model the closed loop is ``M_0 ż̃₁ + (C_0 + R⁻¹) z̃₁ = d`` and ``q̃̇ = T11⁻¹(z̃₁ − T12 q̃)``.

The references: the reference model of eq. 6 (:class:`ReferenceModel`, seed 001's experiment) or
a quintic move to set-points (:class:`QuinticMove`, the UArm II in configuration AAA). The
torque is held over each control period (ZOH), so the feedforward ``q̈_r`` is the reference's
mean acceleration over the coming period, as in seed 000's law. :class:`TrackingProgram` is
the state machine the controller node runs (idle → tracking, reported as phase 1 → done at
``final_time``, phase 3).
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol, cast

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from ..contract import Phase
from ..models import RobotModel
from ..synthesis.robotic_hinf import RoboticHinfDesign
from .program import ControlOutput
from .run_state import RunState
from .trajectory import QuinticSegment

__all__ = ["Reference", "ReferenceModel", "QuinticMove", "RoboticHinfLaw", "TrackingProgram"]

#: Comparison tolerance for plant times (s): stamps are whole nanoseconds.
_EPS = 1e-9


class Reference(Protocol):
    """Desired positions and velocities of every joint as functions of time since the start."""

    def evaluate(self, t: float) -> tuple[list[float], list[float]]:
        """``(q_r(t), q̇_r(t))``."""


class ReferenceModel:
    """Eq. 6, ``q̈_r + K_v q̇_r + K_p q_r = K_r r`` with constant ``r``, solved exactly.

    The state ``x = [q_r; q̇_r]`` obeys ``ẋ = A x + b``; ``x(t)`` is read off ``expm`` of the
    augmented matrix ``[[A, b], [0, 0]] t``, which holds for singular ``A`` too (e.g. ``K_p = 0``).
    At multiples of ``period`` (every control period) the state is the ``k``-th power of the one-
    period transition ``Φ = expm(. T)`` applied to ``x(0)``, computed once and cached, so a run
    costs one ``expm`` rather than two a period (and the values do not depend on how many other
    processes use the BLAS threads); other times use ``expm`` directly.

    Parameters
    ----------
    Kp, Kv, Kr : array_like
        ``(n, n)`` gains, or scalars (times the identity).
    r : array_like
        The driving signal, ``(n,)``.
    q0, qd0 : array_like
        ``q_r(0)`` and ``q̇_r(0)``.
    period : float
        The control period (s) whose multiples are cached.
    """

    def __init__(self, Kp: ArrayLike, Kv: ArrayLike, Kr: ArrayLike, r: ArrayLike, q0: ArrayLike,
                 qd0: ArrayLike | None = None, period: float = 1e-3) -> None:
        q0 = np.atleast_1d(np.asarray(q0, dtype=float))
        n = q0.size
        qd0 = np.zeros(n) if qd0 is None else np.atleast_1d(np.asarray(qd0, dtype=float))
        r = np.atleast_1d(np.asarray(r, dtype=float))
        gains = [np.asarray(K, dtype=float) * (np.eye(n) if np.ndim(K) == 0 else 1.0) for K in (Kp, Kv, Kr)]
        if any(K.shape != (n, n) for K in gains) or r.shape != (n,) or qd0.shape != (n,):
            raise ValueError(f"reference model: gains must be {n}x{n} (or scalars) and r, q0, qd0 of length {n}")
        if not all(np.all(np.isfinite(x)) for x in (*gains, r, q0, qd0)):
            raise ValueError("reference model: every gain and signal must be finite")
        Kp, Kv, Kr = gains
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Kp, -Kv]])
        if np.linalg.eigvals(A).real.max() > 1e-12:
            raise ValueError("reference model (eq. 6) is unstable: the real part of an eigenvalue is positive")
        self.n = n
        self._augmented = np.zeros((2 * n + 1, 2 * n + 1))
        self._augmented[:2 * n, :2 * n] = A
        self._augmented[n:2 * n, 2 * n] = Kr @ r
        self._x0 = np.concatenate([q0, qd0, [1.0]])
        if not period > 0.0:
            raise ValueError(f"reference model: period must be > 0, got {period}")
        self.period = float(period)
        self._transition = scipy.linalg.expm(self._augmented * self.period)
        self._states = [self._x0]  # x(k T), k = 0, 1, ...

    def _state(self, t: float) -> np.ndarray:
        k = round(t / self.period)
        if k < 0 or abs(t - k * self.period) > 1e-9:
            return scipy.linalg.expm(self._augmented * float(t)) @ self._x0
        while len(self._states) <= k:
            self._states.append(self._transition @ self._states[-1])
        return self._states[k]

    def evaluate(self, t: float) -> tuple[list[float], list[float]]:
        x = self._state(float(t))
        return x[:self.n].tolist(), x[self.n:2 * self.n].tolist()


class QuinticMove:
    """Every joint from ``start`` to ``targets`` by one quintic over ``[0, duration]``, then held."""

    def __init__(self, start: ArrayLike, targets: ArrayLike, duration: float,
                 start_velocity: ArrayLike | None = None) -> None:
        self._segment = QuinticSegment.between(0.0, float(duration), start, targets, start_velocity)

    def evaluate(self, t: float) -> tuple[list[float], list[float]]:
        position, velocity, _ = self._segment.evaluate(t)
        return position, velocity


class RoboticHinfLaw:
    """Eq. 57 on the nominal ``model`` with the gains of ``design`` (:func:`robotic_hinf_design`)."""

    def __init__(self, model: RobotModel, design: RoboticHinfDesign) -> None:
        if design.n != model.n:
            raise ValueError(f"the design is for {design.n} joints, the model {list(model.joint_names)} "
                             f"has {model.n}")
        self.model = model
        self.design = design
        self._T11 = design.T11
        self._T12 = design.T12
        self._T11_inv_T12 = np.linalg.solve(design.T11, design.T12)
        self._R_inv = np.linalg.inv(design.R)

    def torque(self, q: ArrayLike, qd: ArrayLike, q_r: Sequence[float], qd_r: Sequence[float],
               qdd_r: Sequence[float]) -> tuple[list[float], list[float]]:
        """``(τ*, u*)`` for the state ``(q, q̇)`` and the reference ``(q_r, q̇_r, q̈_r)``."""
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        e_rate = qd - np.asarray(qd_r, dtype=float)        # q̃̇
        e = q - np.asarray(q_r, dtype=float)               # q̃
        z1 = self._T11 @ e_rate + self._T12 @ e            # Bᵀ T0 x̃
        u = -self._R_inv @ z1                              # eq. 58
        M, b = self.model.mass_matrix_and_bias(q, qd)      # b = C0 q̇ + G0 (+ the model's own damping)
        C = self.model.coriolis_matrix(q, qd)
        inner = np.linalg.solve(self._T11, np.linalg.solve(M, C @ z1 - u))
        tau = M @ (np.asarray(qdd_r, dtype=float) - self._T11_inv_T12 @ e_rate - inner) + b
        return tau.tolist(), u.tolist()

    def value_function(self, q: Sequence[float], qd: Sequence[float], q_r: Sequence[float],
                       qd_r: Sequence[float]) -> float:
        """``V = ½ x̃ᵀ T0ᵀ diag(M_0(q), K) T0 x̃`` (eq. 32 with the P of §3.1)."""
        n = self.model.n
        x = np.concatenate([np.asarray(qd, float) - np.asarray(qd_r, float),
                            np.asarray(q, float) - np.asarray(q_r, float)])
        z = self.design.T0 @ x
        return 0.5 * float(z[:n] @ self.model.mass_matrix(q) @ z[:n] + z[n:] @ self.design.K @ z[n:])


@dataclass(frozen=True)
class TrackingSchedule:
    """When the tracking experiment ends (seconds from its start)."""

    final_time: float

    def __post_init__(self) -> None:
        if not (self.final_time > 0.0 and math.isfinite(self.final_time)):
            raise ValueError(f"final_time must be a positive number, got {self.final_time}")


class TrackingProgram(RunState):
    """Controller logic of a tracking run on a fully actuated arm, one :meth:`step` per plant state.

    Starts at the first state (its time is ``t = 0`` of the reference), reports phase 1 while
    tracking and phase 3 (done) from ``final_time`` on, tracking on. No brakes are used.
    """

    def __init__(self, model: RobotModel, law: RoboticHinfLaw, reference_factory, final_time: float,
                 period: float = 1e-3) -> None:
        """``reference_factory(q0, qd0) -> Reference`` builds the reference from the first state."""
        if not period > 0.0:
            raise ValueError(f"control period must be > 0, got {period}")
        self.model = model
        self.joints = tuple(model.joint_names)
        self.law = law
        self.reference_factory = reference_factory
        self.schedule = TrackingSchedule(float(final_time))
        self.period = float(period)
        self.reset()

    def reset(self) -> None:
        """Back to idle."""
        self._clear_run_state()
        self.reference: Reference | None = None

    def expected_actuators(self, t: float) -> tuple[dict[str, bool], tuple[str, ...]]:
        """While tracking every brake must be released and every motor on."""
        if self.phase not in (Phase.PHASE1, Phase.DONE):
            return {}, ()
        return {joint: False for joint in self.joints}, self.joints

    def step(self, t: float, q: Iterable[float], qd: Iterable[float]) -> ControlOutput:
        """Torque and reference for the state ``(q, q̇)`` at plant time ``t``."""
        q = [float(x) for x in q]
        qd = [float(x) for x in qd]
        if self.fault_reason:
            return ControlOutput.faulted(len(self.joints))
        if self.t0 is None:
            self.t0 = t
            self.reference = self.reference_factory(q, qd)
        local = t - self.t0
        if local + _EPS >= self.schedule.final_time:
            self.done = True
        # built with t0 at the first state; None only if reference_factory raised then (AttributeError as before)
        reference = cast(Reference, self.reference)
        q_r, qd_r = reference.evaluate(local)
        _, qd_next = reference.evaluate(local + self.period)
        qdd_r = [(b - a) / self.period for a, b in zip(qd_r, qd_next)]
        torque, _ = self.law.torque(q, qd, q_r, qd_r, qdd_r)
        return ControlOutput(torque, self.phase, self.joints, q_r, qd_r)
