"""Computed torque on the partitioned dynamics plus a robust correction (seed 000, eqs. 3–5, 8).

.. math::  \\tau_a = \\bar M_{est}\\,\\tau'_a + \\bar b_{est}, \\qquad
           \\tau'_a = \\ddot q^d_c + K_v \\dot e + K_p e + v, \\qquad e = q^d_c - q_c

where c are the *controlled* joints (the free passive ones in phase 1, the active ones in
phase 2) and ``M̄_est``, ``b̄_est`` come from the *nominal* model. With a perfect model the
loop is ``ë = -K_p e - K_v ė - v``. The robust controllers are designed on the generalized
plant whose error dynamics read ``ë = -K_p e - K_v ė + u`` with measurement ``y = e``
(``synthesis.generalized_plant``), so the robust term is ``v = -u``, ``u = K(y)``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import kernels
from ..models import RobotModel, partition_terms


@dataclass(frozen=True)
class PdGains:
    """Diagonal ``K_p``, ``K_v`` of eq. 5 for the controlled joints (Table 2)."""

    Kp: tuple[float, ...]
    Kv: tuple[float, ...]

    @classmethod
    def of(cls, Kp: ArrayLike, Kv: ArrayLike) -> PdGains:
        Kp = tuple(float(x) for x in np.atleast_1d(np.asarray(Kp, float)))
        Kv = tuple(float(x) for x in np.atleast_1d(np.asarray(Kv, float)))
        if len(Kp) != len(Kv) or min(Kp) <= 0 or min(Kv) <= 0:
            raise ValueError(f"Kp {Kp} and Kv {Kv} must be positive and of equal length")
        return cls(Kp, Kv)


@dataclass(frozen=True)
class ComputedTorque:
    """One evaluation of the law (plain lists: it runs once per control period)."""

    torque: list[float]
    """Motor torque for every joint of the model (zero for joints not in ``active``)."""
    error: list[float]
    """``e = q_d - q`` of the controlled joints."""
    error_rate: list[float]
    """``ė = q̇_d - q̇`` of the controlled joints."""
    guarded: bool
    """The inertial-coupling guard was active (see :func:`~uarm_control.models.partition_terms`)."""


def computed_torque(model: RobotModel, q: Sequence[float], qd: Sequence[float], *, active: Sequence[int],
                    passive: Sequence[int], q_ref: Sequence[float], qd_ref: Sequence[float],
                    qdd_ref: Sequence[float], gains: PdGains, v: Sequence[float] | None = None,
                    coupling_floor: float = 0.0) -> ComputedTorque:
    """Evaluate eqs. 3–5 (with the robust term ``v``) on the nominal ``model``.

    Joints in neither ``active`` nor ``passive`` are locked (braked): their velocity is taken
    as zero. The references are those of the controlled joints (``passive`` if any, else
    ``active``), in that order. The cases of the APA experiment (one active joint driving one
    passive joint; active joints only) are written out in scalar code; others go through
    :func:`~uarm_control.models.partition_terms`.
    """
    n = model.n
    free = list(active) + list(passive)
    qd_free = [0.0] * n
    for i in free:
        qd_free[i] = float(qd[i])
    M, b = model.mass_matrix_and_bias_lists(q, qd_free)
    controlled = list(passive) if passive else list(active)
    e = [float(r) - float(q[i]) for r, i in zip(q_ref, controlled)]
    e_rate = [float(r) - qd_free[i] for r, i in zip(qd_ref, controlled)]
    tau_prime = [a + kv * de + kp * x for a, kv, de, kp, x in zip(qdd_ref, gains.Kv, e_rate, gains.Kp, e)]
    if v is not None:
        tau_prime = [t + float(x) for t, x in zip(tau_prime, v)]
    torque = [0.0] * n
    guarded = False
    if not passive:  # reduced fully actuated model: tau_a = M_aa tau' + b_a
        for i in active:
            row = M[i]
            torque[i] = sum(row[j] * t for j, t in zip(active, tau_prime)) + b[i]
    elif len(active) == 1 and len(passive) == 1:  # eq. 3 with scalars: M_bar = M_au - M_aa M_uu / M_ua
        a, u = active[0], passive[0]
        coupling = M[u][a]
        if coupling_floor > 0.0 and abs(coupling) < coupling_floor:
            coupling = math.copysign(coupling_floor, coupling)
            guarded = True
        elif coupling == 0.0:
            raise ValueError("inertial coupling M_ua is singular (sigma_min = 0)")
        ratio = M[a][a] / coupling
        torque[a] = (M[a][u] - ratio * M[u][u]) * tau_prime[0] + b[a] - ratio * b[u]
    else:
        part = partition_terms(np.array(M), np.array(b), active, passive, coupling_floor)
        for i, value in zip(part.active, part.M_bar @ np.array(tau_prime) + part.b_bar):
            torque[i] = float(value)
        guarded = part.guarded
    return ComputedTorque(torque, e, e_rate, guarded)


class CompiledComputedTorque:
    """:func:`computed_torque` on ``model`` through :func:`uarm_control.kernels.computed_torque_3r`
    for the UArm II's two APA cases (one active joint driving one passive joint; active joints
    only), the same arithmetic compiled; other cases and models go through :func:`computed_torque`.
    Agrees with it to rounding (``test/test_laws_compiled.py``)."""

    def __init__(self, model: RobotModel) -> None:
        constants = getattr(model, "kernel_constants", None)
        constants = constants() if constants is not None else None
        if constants is None or not kernels.AVAILABLE:
            raise ValueError("no compiled computed torque for this model (or numba is missing)")
        self.model = model
        self._k = np.array(constants)
        self._cases: dict[tuple[tuple[int, ...], tuple[int, ...]], tuple] = {}
        self._gains: dict[int, tuple[PdGains, np.ndarray]] = {}
        self._no_v = np.zeros(3)

    def _case(self, active: Sequence[int], passive: Sequence[int]) -> tuple:
        key = (tuple(active), tuple(passive))
        case = self._cases.get(key)
        if case is None:
            a, u = key
            if not u and len(a) in (1, 2):
                kind = kernels.CT_ACTIVE
            elif len(a) == 1 and len(u) == 1:
                kind = kernels.CT_ONE_PASSIVE
            else:
                kind = None
            nc = len(u) or len(a)
            case = self._cases[key] = (kind, np.array(a, dtype=np.int64), np.array(u, dtype=np.int64),
                                       np.zeros(3 * nc), np.zeros(4 + 2 * nc), nc)
        return case

    def __call__(self, q: Sequence[float], qd: Sequence[float], *, active: Sequence[int],
                 passive: Sequence[int], q_ref: Sequence[float], qd_ref: Sequence[float],
                 qdd_ref: Sequence[float], gains: PdGains, v: Sequence[float] | None = None,
                 coupling_floor: float = 0.0) -> ComputedTorque:
        kind, a, u, ref, out, nc = self._case(active, passive)
        if kind is None:
            return computed_torque(self.model, q, qd, active=active, passive=passive, q_ref=q_ref, qd_ref=qd_ref,
                                   qdd_ref=qdd_ref, gains=gains, v=v, coupling_floor=coupling_floor)
        cached = self._gains.get(id(gains))
        if cached is None or cached[0] is not gains:
            cached = self._gains[id(gains)] = (gains, np.array(gains.Kp + gains.Kv, dtype=float))
        ref[0:nc] = q_ref
        ref[nc:2 * nc] = qd_ref
        ref[2 * nc:3 * nc] = qdd_ref
        has_v = v is not None
        v_array = np.array(v, dtype=float) if has_v else self._no_v
        if not kernels.computed_torque_3r(self._k, np.array(q, dtype=float), np.array(qd, dtype=float), kind,
                                          a, u, ref, cached[1], v_array, has_v, float(coupling_floor), out):
            raise ValueError("inertial coupling M_ua is singular (sigma_min = 0)")
        values = out.tolist()
        return ComputedTorque(values[0:3], values[3:3 + nc], values[3 + nc:3 + 2 * nc], bool(values[3 + 2 * nc]))
