"""The rigid-body model interface shared by every robot model of the package.

A model describes the equations of motion

.. math::  M(q)\\,\\ddot q + C(q, \\dot q)\\,\\dot q + G(q) + F(\\dot q) = \\tau

(seed 000 eq. 1 with :math:`b = C\\dot q + G + F`; seed 001 eq. 3). Models are pure
numpy: no ROS imports, no state. The rig simulator (:mod:`uarm_control.sim`) integrates a
model; the control laws (:mod:`uarm_control.laws`) evaluate a *nominal* model.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class RobotModel(ABC):
    """Equations of motion of an n-joint mechanism with generalized coordinates ``q``.

    Subclasses implement :meth:`mass_matrix`, :meth:`coriolis_matrix`, :meth:`gravity`
    and :meth:`potential_energy`; :meth:`friction` defaults to none. Every method takes
    and returns float64 numpy arrays in joint order (``joint_names``).
    """

    #: Joint names in model order (base to tip for serial arms).
    joint_names: tuple[str, ...]
    #: Configuration string (one letter per joint, ``A`` active / ``P`` passive) that the
    #: model is normally run in; the plant's ``configuration`` parameter defaults to it.
    default_configuration: str
    #: Motor torque limit per joint (N·m) of the physical device the model describes.
    default_torque_limit: tuple[float, ...]
    #: RK4 substeps per 1 kHz period that keep the simulator's integration error below
    #: 1e-6 (measured in test/test_sim_rig.py); stiffer models need more.
    recommended_substeps: int = 2
    #: Joint friction the emulated rig adds on top of the model (viscous N·m·s/rad, Coulomb N·m);
    #: zero for models whose publication specifies all of their dissipation.
    rig_friction: tuple[float, float] = (0.0, 0.0)
    #: Gravitational acceleration the model is built with by default (m/s²).
    default_gravity: float = 0.0

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @abstractmethod
    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Inertia matrix :math:`M(q)`, symmetric positive definite, shape (n, n)."""

    @abstractmethod
    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """Coriolis/centrifugal matrix :math:`C(q, \\dot q)` with :math:`\\dot M - 2C` skew-symmetric."""

    def coriolis_vector(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """Coriolis and centrifugal torques :math:`C(q, \\dot q)\\dot q`, shape (n,)."""
        return self.coriolis_matrix(q, qd) @ np.asarray(qd, dtype=float)

    @abstractmethod
    def gravity(self, q: ArrayLike) -> FloatArray:
        """Conservative generalized forces :math:`G(q) = \\partial U / \\partial q`, shape (n,)."""

    @abstractmethod
    def potential_energy(self, q: ArrayLike) -> float:
        """Potential energy :math:`U(q)` whose gradient is :meth:`gravity` (J)."""

    def friction(self, qd: ArrayLike) -> FloatArray:
        """Dissipative torques :math:`F(\\dot q)` that belong to the model itself (N·m).

        Zero unless the published model has damping (e.g. the flexible joint of seed 004).
        The rig's joint friction is a non-ideality of the simulator, not part of the model.
        """
        return np.zeros(self.n)

    def switching_functions(self, q: Sequence[float]) -> list[float] | None:
        """Functions of ``q`` whose sign changes mark kinks of the dynamics, or ``None``.

        A piecewise-defined model (e.g. a piecewise-affine spring) returns one value per kink;
        the simulator then steps exactly onto every sign change instead of across it, which
        keeps its Runge–Kutta integrator at full order through the kinks.
        """
        return None

    def bias(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """:math:`b(q, \\dot q) = C(q, \\dot q)\\dot q + G(q) + F(\\dot q)` (seed 000, eq. 2)."""
        return self.coriolis_vector(q, qd) + self.gravity(q) + self.friction(qd)

    def mass_matrix_and_bias(self, q: ArrayLike, qd: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(M(q), b(q, qd))`` in one call; models override it to share trigonometry."""
        return self.mass_matrix(q), self.bias(q, qd)

    def mass_matrix_and_bias_lists(self, q: Sequence[float],
                                   qd: Sequence[float]) -> tuple[list[list[float]], list[float]]:
        """:meth:`mass_matrix_and_bias` as plain Python lists (the simulator's hot path).

        Small models override this with scalar code: for n <= 3 numpy's per-call overhead
        is many times the arithmetic. The result must equal :meth:`mass_matrix_and_bias`.
        """
        M, b = self.mass_matrix_and_bias(np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
        return M.tolist(), b.tolist()

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> float:
        """Kinetic energy :math:`\\tfrac12 \\dot q^T M(q) \\dot q` (J)."""
        qd = np.asarray(qd, dtype=float)
        return 0.5 * float(qd @ self.mass_matrix(q) @ qd)

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Joint accelerations :math:`\\ddot q = M^{-1}(\\tau - b)` of the free mechanism."""
        M, b = self.mass_matrix_and_bias(q, qd)
        return np.linalg.solve(M, np.asarray(tau, dtype=float) - b)

    def joint_index(self, name: str) -> int:
        """Index of joint ``name``; raises ``KeyError`` with the known names otherwise."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f"unknown joint {name!r}; this model has {list(self.joint_names)}") from None
