"""The non-linear flexible joint of seed 004 (Axelsson et al.), eqs. 15a–15b and Table 1.

Two inertias, arm ``q_a`` and motor ``q_m`` (both on the motor side of the gearbox), joined by
a linear damper ``d`` and a piecewise-affine spring :func:`spring_torque` of deflection
``Δq = q_m - q_a``; the motor has viscous friction ``f_m``; only the motor is actuated and
the input is limited to ±20 N·m:

.. math::  J_a \\ddot q_a - \\tau_s(\\Delta q) - d(\\dot q_m - \\dot q_a) = w_a, \\qquad
           J_m \\ddot q_m + \\tau_s(\\Delta q) + d(\\dot q_m - \\dot q_a) + f_m \\dot q_m = u + w_m.

In the model interface the spring is the conservative term ``G(q) = ∂U/∂q`` and the damper
and motor friction are ``F(qd)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from .. import seed004
from ..contract import FLEXIBLE_JOINT_JOINTS
from .base import FloatArray, RobotModel

JOINT_NAMES = FLEXIBLE_JOINT_JOINTS


@dataclass(frozen=True)
class FlexibleJointParameters:
    """Seed 004, Table 1 (:data:`uarm_control.seed004.TABLE_1`)."""

    J_a: float = seed004.TABLE_1["J_a"]
    J_m: float = seed004.TABLE_1["J_m"]
    Psi: float = seed004.TABLE_1["Psi"]  # 220 arc-minutes, in rad
    k_high: float = seed004.TABLE_1["k_high"]
    k_low: float = seed004.TABLE_1["k_low"]
    d: float = seed004.TABLE_1["d"]
    f_m: float = seed004.TABLE_1["f_m"]
    torque_limit: float = seed004.TORQUE_LIMIT

    @property
    def m_k(self) -> float:
        """Slope increment per segment, ``(k_high - k_low) / 4``."""
        return (self.k_high - self.k_low) / 4.0

    @cached_property
    def breakpoints(self) -> tuple[float, float, float, float]:
        """The deflections iΨ/4, i = 1 … 4, where the spring's slope changes (rad), as floats
        (read in every RK4 stage)."""
        b1, b2, b3, b4 = (self.Psi * np.array([0.25, 0.5, 0.75, 1.0])).tolist()
        return b1, b2, b3, b4


def spring_breakpoints(p: FlexibleJointParameters) -> FloatArray:
    """:attr:`FlexibleJointParameters.breakpoints` as an array."""
    return np.array(p.breakpoints)


def spring_torque(deflection: float, p: FlexibleJointParameters) -> float:
    """Piecewise-affine spring torque :math:`\\tau_s(\\Delta q)` of seed 004 (five segments).

    Written as ``sign(Δ)(k_low|Δ| + m_k Σ_i max(0, |Δ| - iΨ/4))``, which equals the seed's
    case-by-case formula on every segment and is continuous at the breakpoints.
    """
    x = abs(deflection)
    b1, b2, b3, b4 = p.breakpoints
    # plain floats (it runs in every RK4 stage), summed left to right as numpy sums the 4-vector
    # of excesses: the value of the array form it replaced to the bit (checked on 200 001 deflections)
    excess = ((max(0.0, x - b1) + max(0.0, x - b2)) + max(0.0, x - b3)) + max(0.0, x - b4)
    return math.copysign(p.k_low * x + p.m_k * excess, deflection)


def spring_energy(deflection: float, p: FlexibleJointParameters) -> float:
    """Potential energy :math:`\\int_0^{\\Delta} \\tau_s` of the spring (J)."""
    x = abs(deflection)
    excess = np.maximum(0.0, x - spring_breakpoints(p))
    return 0.5 * p.k_low * x * x + 0.5 * p.m_k * float(excess @ excess)


def spring_stiffness(deflection: float, p: FlexibleJointParameters) -> float:
    """Local stiffness :math:`d\\tau_s/d\\Delta` (N·m/rad), between k_low and k_high."""
    return p.k_low + p.m_k * float(np.count_nonzero(abs(deflection) > spring_breakpoints(p)))


class FlexibleJointModel(RobotModel):
    """Seed 004's two-mass flexible joint: coordinates ``[q_a, q_m]``, motor active, arm passive."""

    joint_names = JOINT_NAMES
    default_configuration = "PA"
    recommended_substeps = 4  # spring up to k_high = 100 N m/rad on J_m = 0.005 kg m^2: ~150 rad/s

    def __init__(self, parameters: FlexibleJointParameters | None = None) -> None:
        self.parameters = parameters or FlexibleJointParameters()
        p = self.parameters
        self.default_torque_limit = (0.0, p.torque_limit)  # the arm side has no motor
        self._M = np.diag([p.J_a, p.J_m])
        self._breaks = p.breakpoints

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        return self._M.copy()

    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        return np.zeros((2, 2))

    def coriolis_vector(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        return np.zeros(2)

    def gravity(self, q: ArrayLike) -> FloatArray:
        q = np.asarray(q, dtype=float)
        tau_s = spring_torque(q[1] - q[0], self.parameters)
        return np.array([-tau_s, tau_s])

    def potential_energy(self, q: ArrayLike) -> float:
        q = np.asarray(q, dtype=float)
        return spring_energy(q[1] - q[0], self.parameters)

    def friction(self, qd: ArrayLike) -> FloatArray:
        qd = np.asarray(qd, dtype=float)
        p = self.parameters
        damper = p.d * (qd[1] - qd[0])
        return np.array([-damper, damper + p.f_m * qd[1]])

    def mass_matrix_and_bias(self, q: ArrayLike, qd: ArrayLike) -> tuple[FloatArray, FloatArray]:
        return self._M.copy(), self.gravity(q) + self.friction(qd)

    def switching_functions(self, q) -> list[float]:
        """``|Δq| - iΨ/4`` for the four breakpoints of the spring."""
        x = abs(q[1] - q[0])
        return [x - b for b in self._breaks]

    def mass_matrix_and_bias_lists(self, q, qd) -> tuple[list[list[float]], list[float]]:
        p = self.parameters
        tau_s = spring_torque(q[1] - q[0], p)
        damper = p.d * (qd[1] - qd[0])
        return [[p.J_a, 0.0], [0.0, p.J_m]], [-tau_s - damper, tau_s + damper + p.f_m * qd[1]]


def flexible_joint_model(*, damping: bool = True) -> FlexibleJointModel:
    """Seed 004's joint; ``damping=False`` zeroes d and f_m (a conservative variant for tests)."""
    if damping:
        return FlexibleJointModel()
    return FlexibleJointModel(FlexibleJointParameters(d=0.0, f_m=0.0))
