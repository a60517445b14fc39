"""Seed 004's uncertain linear model and generalized plant (eqs. 1–4, 18–20, 23–24).

The flexible joint linearised at stiffness ``k`` (eq. 18), with the state
``x̃ = (q_a, q_m, q̇_a, q̇_m)`` (eq. 16), input the motor torque ``u`` and output ``q_m``:

.. math::  \\tilde A(\\delta) = \\tilde A + \\tilde L \\delta \\tilde R, \\qquad
           k(\\delta) = k + \\bar k \\delta, \\quad k = \\alpha k^{high} + \\beta k^{low}, \\quad
           \\bar k = \\alpha k^{high} - \\beta k^{low}.

The generalized plant is MATLAB's ``augw(G, [W_P; M_S], W_u, W_T)`` (Robust Control Toolbox
convention, also python-control's :func:`control.augw`)::

    z = [W_P e; M_S e; W_u u; W_T G u],   y = e = w − G u,   u = K y

so that ``F_l(P, K) = [W_P S; M_S S; W_u K S; W_T T]`` with ``S = (1 + G K)⁻¹``. It is built here
explicitly (states ``[x̃; x_{W_P}]``, the plant's first) so that the uncertainty channel (eq. 24)
is known exactly: ``L = (L̃; 0)``, ``R = (R̃, 0)`` in this state order (the seed writes the zero
block first: MATLAB's state order). The test compares it with :func:`control.augw`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ... import seed004
from ..lti import SS, series

__all__ = ["JointParameters", "StiffnessUncertainty", "linearized_joint", "uncertain_joint",
           "performance_weight", "balanced_realization", "Weights", "GeneralizedPlant004", "generalized_plant",
           "input_weighted_plant"]


@dataclass(frozen=True)
class JointParameters:
    """Seed 004, Table 1 (:data:`uarm_control.seed004.TABLE_1`)."""

    J_a: float = seed004.TABLE_1["J_a"]
    J_m: float = seed004.TABLE_1["J_m"]
    k_high: float = seed004.TABLE_1["k_high"]
    k_low: float = seed004.TABLE_1["k_low"]
    d: float = seed004.TABLE_1["d"]
    f_m: float = seed004.TABLE_1["f_m"]


@dataclass(frozen=True)
class StiffnessUncertainty:
    """``k(δ) = k + k̄δ``, ``δ ∈ [−1, 1]`` (eq. 1) and the scaling ``κ`` (Section 3.4).

    Raises
    ------
    ValueError
        Unless ``0 < β ≤ α`` (eq. 1, "β ≤ α" keeps ``k̄ ≥ 0``) and ``0 < κ ≤ 1``.
    """

    alpha: float = seed004.ALPHA
    beta: float = seed004.BETA
    kappa: float = seed004.KAPPA

    def __post_init__(self):
        if not (math.isfinite(self.alpha) and math.isfinite(self.beta)
                and 0.0 < self.beta <= self.alpha):
            raise ValueError(f"need 0 < beta <= alpha (eq. 1), got alpha={self.alpha}, "
                             f"beta={self.beta}")
        if not (0.0 < self.kappa <= 1.0):
            raise ValueError(f"need 0 < kappa <= 1 (Section 3.4), got kappa={self.kappa}")

    def nominal(self, p: JointParameters) -> float:
        """``k = α k_high + β k_low`` (eq. 1b)."""
        return self.alpha * p.k_high + self.beta * p.k_low

    def spread(self, p: JointParameters) -> float:
        """``k̄ = α k_high − β k_low`` (eq. 1c)."""
        return self.alpha * p.k_high - self.beta * p.k_low

    def k_range(self, p: JointParameters) -> tuple[float, float]:
        """``[2β k_low, 2α k_high]`` (eq. 2), the stiffness covered by ``δ ∈ [−1, 1]``."""
        return 2.0 * self.beta * p.k_low, 2.0 * self.alpha * p.k_high

    def delta(self, k: float, p: JointParameters) -> float:
        """The ``δ`` with ``k(δ) = k``."""
        return (k - self.nominal(p)) / self.spread(p)


def linearized_joint(k: float, p: JointParameters | None = None) -> SS:
    """``G = (Ã, B̃_u, C̃, 0)`` of eq. 18 at stiffness ``k``: ``u`` (N·m) → ``q_m`` (rad).

    ``B̃_u = (0, 0, 0, 1/J_m)ᵀ`` (eq. 17; the printed ``(0 0 0 1)ᵀ`` is read as OCR damage,
    assumptions F1).
    """
    p = p or JointParameters()
    Ja, Jm, d, fm = p.J_a, p.J_m, p.d, p.f_m
    A = np.array([[0.0, 0.0, 1.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0],
                  [-k / Ja, k / Ja, -d / Ja, d / Ja],
                  [k / Jm, -k / Jm, d / Jm, -(d + fm) / Jm]])
    B = np.array([[0.0], [0.0], [0.0], [1.0 / Jm]])
    C = np.array([[0.0, 1.0, 0.0, 0.0]])
    return SS(A, B, C, np.zeros((1, 1)))


def disturbance_input(p: JointParameters | None = None) -> np.ndarray:
    """``B̃_w`` of eq. 18b (``w = (w_a, w_m)``)."""
    p = p or JointParameters()
    return np.array([[0.0, 0.0], [0.0, 0.0], [1.0 / p.J_a, 0.0], [0.0, 1.0 / p.J_m]])


def uncertain_joint(p: JointParameters | None = None,
                    unc: StiffnessUncertainty | None = None) -> tuple[SS, np.ndarray, np.ndarray]:
    """``(G, L̃, R̃)``: eq. 18 at the nominal ``k`` and the rank-one ``L̃ δ R̃`` of eq. 19."""
    p, unc = p or JointParameters(), unc or StiffnessUncertainty()
    kb = unc.spread(p)
    L = np.array([[0.0], [0.0], [kb / p.J_a], [-kb / p.J_m]])
    R = np.array([[-1.0, 1.0, 0.0, 0.0]])
    return linearized_joint(unc.nominal(p), p), L, R


def _first_order(z: float, p: float) -> SS:
    """``(s + z)/(s + p) = 1 + (z − p)/(s + p)``."""
    return SS([[-p]], [[1.0]], [[z - p]], [[1.0]])


def balanced_realization(W: SS) -> SS:
    """Square-root balanced realization (equal, diagonal Gramians) of a stable minimal ``W``."""
    Wc = sla.solve_continuous_lyapunov(W.A, -W.B @ W.B.T)
    Wo = sla.solve_continuous_lyapunov(W.A.T, -W.C.T @ W.C)
    Lc, Lo = np.linalg.cholesky(Wc), np.linalg.cholesky(Wo)
    U, s, Vt = np.linalg.svd(Lo.T @ Lc)
    T = Lc @ Vt.T @ np.diag(s ** -0.5)
    Ti = np.diag(s ** -0.5) @ U.T @ Lo.T
    return SS(Ti @ W.A @ T, Ti @ W.B, W.C @ T, W.D)


def performance_weight(balanced: bool = True, slow_pole: float | None = None) -> SS:
    """``W_P(s)`` of eq. 23b, by default in a balanced realization.

    ``slow_pole`` replaces the double pole at −0.001 (``None``: the seed's value); the LMI
    designs use :data:`uarm_control.seed004.W_P_SLOW_POLE_LMI` (assumptions F9).

    The cascade of first-order sections has the double pole at −0.001 in a Jordan-like block
    with coupling ≈ 15 ≫ 0.001: so non-normal that no Lyapunov matrix of moderate condition
    exists and the SDP solver fails even on plain stabilisation; the balanced realization of
    the same transfer function makes (14)/(22) solvable (assumptions F6).
    """
    poles = seed004.W_P_POLES if slow_pole is None else \
        (seed004.W_P_POLES[0],) + (float(slow_pole),) * (len(seed004.W_P_POLES) - 1)
    if not all(math.isfinite(p) and p > 0 for p in poles):
        raise ValueError(f"W_P poles must be positive (stable weight), got {poles}")
    secs = [_first_order(z, p) for z, p in zip(seed004.W_P_ZEROS, poles)]
    W = secs[0]
    for s in secs[1:]:
        W = series(W, s)
    W = SS(W.A, W.B, W.C * seed004.W_P_GAIN, W.D * seed004.W_P_GAIN)
    return balanced_realization(W) if balanced else W


@dataclass(frozen=True)
class Weights:
    """Eq. 23: ``W_P`` (dynamic) and the constants ``M_S, W_u, W_T = 10^(λ/20)``."""

    W_P: SS
    M_S: float = 10.0 ** (seed004.M_S_DB / 20.0)
    W_u: float = 10.0 ** (seed004.W_U_DB / 20.0)
    W_T: float = 10.0 ** (seed004.W_T_DB / 20.0)

    @classmethod
    def seed(cls, slow_pole: float | None = None) -> "Weights":
        """The seed's weights (``slow_pole``: see :func:`performance_weight`)."""
        return cls(performance_weight(slow_pole=slow_pole))


@dataclass(frozen=True)
class GeneralizedPlant004:
    """``P̄`` of eq. 4 split into its parts.

    ``P`` (inputs ``[w, u]``, outputs ``[z_P, z_S, z_u, z_T, y]``) and the uncertainty channel
    ``L`` (column, input ``w_Δ``) and ``R`` (row, output ``z_Δ``) on the states of ``P``,
    unscaled (``δ ∈ [−1, 1]``); :meth:`with_uncertainty` stacks them (eq. 4).
    """

    P: SS
    L: np.ndarray
    R: np.ndarray
    G: SS
    weights: Weights
    state_names: tuple[str, ...]
    nw: int = 1
    nu: int = 1
    ny: int = 1
    nz: int = 4
    z_names: tuple[str, ...] = ("W_P S", "M_S S", "W_u K S", "W_T T")

    def partition(self) -> dict:
        """Sizes of the partition of :attr:`P`."""
        return dict(nx=self.P.nx, nw=self.nw, nu=self.nu, nz=self.nz, ny=self.ny)

    def with_uncertainty(self, scale: float = 1.0) -> SS:
        """Eq. 4: inputs ``[w_Δ, w, u]``, outputs ``[z_Δ, z, y]``, ``L`` scaled by ``scale``."""
        P = self.P
        B = np.hstack([scale * self.L, P.B])
        C = np.vstack([self.R, P.C])
        D = np.zeros((C.shape[0], B.shape[1]))
        D[1:, 1:] = P.D
        return SS(P.A, B, C, D)


def generalized_plant(p: JointParameters | None = None,
                      unc: StiffnessUncertainty | None = None,
                      weights: Weights | None = None) -> GeneralizedPlant004:
    """``augw(G, [W_P; M_S], W_u, W_T)`` with the uncertainty channel of eq. 24."""
    p, unc = p or JointParameters(), unc or StiffnessUncertainty()
    weights = weights or Weights.seed()
    G, Lt, Rt = uncertain_joint(p, unc)
    W = weights.W_P
    ng, nwp = G.nx, W.nx
    A = np.block([[G.A, np.zeros((ng, nwp))], [-W.B @ G.C, W.A]])
    Bw = np.vstack([np.zeros((ng, 1)), W.B])
    Bu = np.vstack([G.B, np.zeros((nwp, 1))])
    Cg = np.hstack([G.C, np.zeros((1, nwp))])
    C = np.vstack([np.hstack([-W.D @ G.C, W.C]),       # z_P = W_P (w − G u)
                   -weights.M_S * Cg,                  # z_S = M_S (w − G u)
                   np.zeros((1, ng + nwp)),            # z_u = W_u u
                   weights.W_T * Cg,                   # z_T = W_T G u
                   -Cg])                               # y = w − G u
    D = np.array([[W.D[0, 0], 0.0], [weights.M_S, 0.0], [0.0, weights.W_u], [0.0, 0.0],
                  [1.0, 0.0]])
    L = np.vstack([Lt, np.zeros((nwp, 1))])
    R = np.hstack([Rt, np.zeros((1, nwp))])
    names = ("q_a", "q_m", "qd_a", "qd_m") + tuple(f"x_WP{i + 1}" for i in range(nwp))
    return GeneralizedPlant004(SS(A, np.hstack([Bw, Bu]), C, D), L, R, G, weights, names)


def input_weighted_plant(gp: GeneralizedPlant004) -> tuple[SS, list[tuple[list, list]]]:
    """The synthesis plant of problem (22) with ``W_P`` moved to the input, and its channels.

    For a SISO loop ``‖W_P S‖∞ = ‖S W_P‖∞``, so the objective channel can be ``w̃ → e`` with the
    reference ``r = W_P w̃ + w``; the other channels ``w → (M_S e, W_u u, W_T G u)`` are
    unchanged. Inputs ``[w̃, w, u]``, outputs ``[e, M_S e, W_u u, W_T G u, y = e]``, states
    ``[x̃; x_{W_P}]`` as in :attr:`GeneralizedPlant004.P` (so ``L``, ``R`` are the same).

    Why: in ``augw``'s realization the states of ``W_P`` (poles at −0.001, Hankel singular
    values ~10⁷) are unobservable from ``y``; the Lyapunov blocks of (22) then need
    ``X Y ~ 10¹²`` and the SDP solvers fail. Here they are observable from ``y`` and the
    problem is well conditioned (assumptions F6). Returns ``(P, channels)`` with
    ``channels[j] = (input columns, output rows)``; channel 0 is the objective.
    """
    G, W, wt = gp.G, gp.weights.W_P, gp.weights
    ng, nwp = G.nx, W.nx
    A = np.block([[G.A, np.zeros((ng, nwp))], [np.zeros((nwp, ng)), W.A]])
    B = np.block([[np.zeros((ng, 2)), G.B], [W.B, np.zeros((nwp, 2))]])
    e_C = np.hstack([-G.C, W.C])
    e_D = np.array([[W.D[0, 0], 1.0, 0.0]])
    C = np.vstack([e_C, wt.M_S * e_C, np.zeros((1, ng + nwp)),
                   wt.W_T * np.hstack([G.C, np.zeros((1, nwp))]), e_C])
    D = np.vstack([e_D, wt.M_S * e_D, [[0.0, 0.0, wt.W_u]], [[0.0, 0.0, 0.0]], e_D])
    return SS(A, B, C, D), [([0], [0]), ([1], [1]), ([1], [2]), ([1], [3])]
