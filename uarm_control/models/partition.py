"""Partitioned dynamics of an underactuated arm (seed 000, eqs. 2–3).

Split the joints into *active* ones used for control (a), *unlocked passive* ones (u) and
*locked* ones (braked, held at zero velocity and absent from the equations). With the free
joints ordered (a, u), eq. 2 reads

.. math::  \\begin{bmatrix}\\tau_a\\\\0\\end{bmatrix} =
           \\begin{bmatrix}M_{aa} & M_{au}\\\\ M_{ua} & M_{uu}\\end{bmatrix}
           \\begin{bmatrix}\\ddot q_a\\\\ \\ddot q_u\\end{bmatrix} +
           \\begin{bmatrix}b_a\\\\ b_u\\end{bmatrix}.

If passive joints are free (phase 1 of seed 000), the second row gives
:math:`\\ddot q_a = -M_{ua}^{-1}(M_{uu}\\ddot q_u + b_u)` and the first becomes
:math:`\\tau_a = \\bar M \\ddot q_u + \\bar b` with
:math:`\\bar M = M_{au} - M_{aa} M_{ua}^{-1} M_{uu}` and
:math:`\\bar b = b_a - M_{aa} M_{ua}^{-1} b_u` (eq. 3; the printed ``M_uu M_uu`` in eq. 2 is
``M_ua M_uu``, and the accelerations in eq. 3 are those of the *controlled passive* joints).
This needs as many active as passive joints and an invertible coupling :math:`M_{ua}`.

Without free passive joints the active joints form the fully actuated reduced model
:math:`\\tau_a = M_{aa}\\ddot q_a + b_a` (phase 2).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .base import FloatArray, RobotModel


@dataclass(frozen=True)
class PartitionedDynamics:
    """``tau_a = M_bar @ qdd_controlled + b_bar`` for the joints in ``controlled``."""

    M_bar: FloatArray
    """(n_a, n_a) inertia seen by the active torques."""
    b_bar: FloatArray
    """(n_a,) non-inertial terms seen by the active torques."""
    active: tuple[int, ...]
    """Indices of the joints whose torques ``tau_a`` are computed."""
    controlled: tuple[int, ...]
    """Indices of the joints whose accelerations appear (passive ones if any are free)."""
    coupling_sigma_min: float
    """Smallest singular value of M_ua (inf when no passive joint is free): how far the
    inertial coupling is from vanishing, where M_bar grows without bound."""
    guarded: bool = False
    """True if singular values of M_ua below ``coupling_floor`` were raised to it."""


def partition_terms(M: ArrayLike, b: ArrayLike, active: Sequence[int], passive: Sequence[int],
                    coupling_floor: float = 0.0) -> PartitionedDynamics:
    """Eqs. 2–3 on given ``M`` and ``b`` (joints not listed are locked and ignored).

    Parameters
    ----------
    coupling_floor:
        Guard for controllers: singular values of ``M_ua`` below this value (kg·m²) are raised
        to it before inverting (singular directions kept), so ``M_bar`` stays bounded where the
        coupling vanishes. 0 disables the guard.

    Raises
    ------
    ValueError
        if a joint is listed twice, passive joints are free but their number differs from
        that of the active ones, or the coupling ``M_ua`` is singular (and not guarded).
    """
    M = np.asarray(M, dtype=float)
    b = np.asarray(b, dtype=float)
    a, u = tuple(int(i) for i in active), tuple(int(i) for i in passive)
    if len(set(a) | set(u)) != len(a) + len(u):
        raise ValueError(f"joints listed twice: active {a}, passive {u}")
    if not a:
        raise ValueError("at least one active joint is needed")
    if not u:
        ix = np.ix_(a, a)
        return PartitionedDynamics(M[ix].copy(), b[list(a)].copy(), a, a, float("inf"))
    if len(a) != len(u):
        raise ValueError(f"eq. 3 needs as many active as free passive joints, got {len(a)} and {len(u)}")
    M_aa, M_au = M[np.ix_(a, a)], M[np.ix_(a, u)]
    M_ua, M_uu = M[np.ix_(u, a)], M[np.ix_(u, u)]
    U, sigma, Vt = np.linalg.svd(M_ua)
    sigma_min = float(sigma.min())
    guarded = bool(coupling_floor > 0.0 and sigma_min < coupling_floor)
    if guarded:
        M_ua = (U * np.maximum(sigma, coupling_floor)) @ Vt
    elif sigma_min <= 1e-12 * max(1.0, float(np.abs(M).max())):
        raise ValueError(f"inertial coupling M_ua is singular (sigma_min = {sigma_min:.3g})")
    # M_aa M_ua^{-1} [M_uu, b_u] with one solve: M_ua^T X^T = M_aa^T.
    X = np.linalg.solve(M_ua.T, M_aa.T).T
    M_bar = M_au - X @ M_uu
    b_bar = b[list(a)] - X @ b[list(u)]
    return PartitionedDynamics(M_bar, b_bar, a, u, sigma_min, guarded)


def partitioned_dynamics(model: RobotModel, q: ArrayLike, qd: ArrayLike, active: Sequence[int],
                         passive: Sequence[int], coupling_floor: float = 0.0) -> PartitionedDynamics:
    """Evaluate ``model`` at ``(q, qd)`` and partition it (eqs. 2–3).

    Joints in neither ``active`` nor ``passive`` are locked: their velocities are taken as
    zero (a braked joint does not move) and their rows and columns are dropped.
    """
    qd_free = np.zeros(model.n)
    free = list(active) + list(passive)
    qd_free[free] = np.asarray(qd, dtype=float)[free]
    M, b = model.mass_matrix_and_bias(q, qd_free)
    return partition_terms(M, b, active, passive, coupling_floor)
