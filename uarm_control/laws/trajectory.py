"""Reference trajectories: quintic polynomials ending at rest (zero velocity and acceleration)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..models.base import FloatArray

# Rows: q(1), q'(1), q''(1) of c3 tau^3 + c4 tau^4 + c5 tau^5.
_END_CONDITIONS = np.array([[1.0, 1.0, 1.0], [3.0, 4.0, 5.0], [6.0, 12.0, 20.0]])


@dataclass(frozen=True)
class QuinticSegment:
    """``q(t)`` from ``(start, start_velocity, start_acceleration)`` at ``t0`` to ``end`` at rest at ``t1``.

    With zero start velocity and acceleration this is the classic
    ``q0 + (q1 - q0)(10 s^3 - 15 s^4 + 6 s^5)``, ``s = (t - t0)/(t1 - t0)``. A non-zero start
    velocity gives a bumpless start from a moving joint. Held at ``end`` after ``t1`` and at
    the start values' extrapolation is not done: before ``t0`` the start position is returned.
    """

    t0: float
    t1: float
    coefficients: FloatArray
    """(6, n) polynomial coefficients in normalized time ``tau = (t - t0)/(t1 - t0)``."""
    #: Per-joint coefficient tuples, derived from ``coefficients`` in ``__post_init__``.
    _rows: tuple[tuple[float, ...], ...] = field(init=False, repr=False, compare=False)

    @classmethod
    def between(cls, t0: float, t1: float, start: ArrayLike, end: ArrayLike,
                start_velocity: ArrayLike | None = None,
                start_acceleration: ArrayLike | None = None) -> QuinticSegment:
        start, end = np.atleast_1d(np.asarray(start, float)), np.atleast_1d(np.asarray(end, float))
        if start.shape != end.shape:
            raise ValueError(f"start {start.shape} and end {end.shape} differ in shape")
        if not t1 > t0:
            raise ValueError(f"a trajectory needs t1 > t0, got [{t0}, {t1}]")
        T = float(t1 - t0)
        v0 = np.zeros_like(start) if start_velocity is None else np.atleast_1d(np.asarray(start_velocity, float))
        a0 = (np.zeros_like(start) if start_acceleration is None
              else np.atleast_1d(np.asarray(start_acceleration, float)))
        c0, c1, c2 = start, v0 * T, 0.5 * a0 * T * T
        rhs = np.vstack([end - c0 - c1 - c2, -c1 - 2.0 * c2, -2.0 * c2])
        c345 = np.linalg.solve(_END_CONDITIONS, rhs)
        return cls(float(t0), float(t1), np.vstack([c0, c1, c2, c345]))

    def __post_init__(self) -> None:
        # per-joint coefficient tuples for the scalar evaluation (it runs every control period)
        object.__setattr__(self, "_rows", tuple(tuple(float(x) for x in col) for col in self.coefficients.T))

    @property
    def start(self) -> FloatArray:
        return self.coefficients[0].copy()

    @property
    def end(self) -> FloatArray:
        return self.coefficients.sum(axis=0)

    def evaluate(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """Desired positions, velocities and accelerations at time ``t`` (one entry per joint)."""
        T = self.t1 - self.t0
        rows = self._rows
        if t <= self.t0:
            return [c[0] for c in rows], [c[1] / T for c in rows], [2.0 * c[2] / (T * T) for c in rows]
        if t >= self.t1:
            return [sum(c) for c in rows], [0.0] * len(rows), [0.0] * len(rows)
        s = (t - self.t0) / T
        pos, vel, acc = [], [], []
        for c0, c1, c2, c3, c4, c5 in rows:
            pos.append(c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5)))))
            vel.append((c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))) / T)
            acc.append((2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))) / (T * T))
        return pos, vel, acc
