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

The LMIs are solved on :func:`synthesis_plant`, the same channels with the measurement filtered by
the slow factor ``W_I`` of ``W_P = W_R W_I`` (the seed's near-origin "integrator", its double pole
at −0.001); the controller is ``K = K̃ W_I`` (assumptions F9).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np
import scipy.linalg as sla

from ... import seed004
from ..lti import SS, series

__all__ = ["JointParameters", "StiffnessUncertainty", "linearized_joint", "uncertain_joint",
           "performance_weight", "split_performance_weight", "balanced_realization", "Weights",
           "GeneralizedPlant004", "generalized_plant", "SynthesisPlant004", "synthesis_plant"]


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

    ``slow_pole`` replaces the double pole at −0.001 (``None``: the seed's value, what the designs
    use; other values only for comparisons).

    The cascade of first-order sections has the double pole at −0.001 in a Jordan-like block
    with coupling ≈ 15 ≫ 0.001: so non-normal that no Lyapunov matrix of moderate condition
    exists and the SDP solver fails even on plain stabilisation; the balanced realization of
    the same transfer function is what the analysis uses (assumptions F6).
    """
    poles = _w_p_poles(slow_pole)
    W = _cascade(seed004.W_P_ZEROS, poles, seed004.W_P_GAIN)
    return balanced_realization(W) if balanced else W


def _w_p_poles(slow_pole: float | None) -> tuple[float, ...]:
    poles = seed004.W_P_POLES if slow_pole is None else \
        (seed004.W_P_POLES[0],) + (float(slow_pole),) * (len(seed004.W_P_POLES) - 1)
    if not all(math.isfinite(p) and p > 0 for p in poles):
        raise ValueError(f"W_P poles must be positive (stable weight), got {poles}")
    return poles


def _cascade(zeros, poles, gain: float) -> SS:
    """``gain · Π (s + z_i)/(s + p_i)`` as a cascade of first-order sections."""
    secs = [_first_order(z, p) for z, p in zip(zeros, poles)]
    W = secs[0]
    for sec in secs[1:]:
        W = series(W, sec)
    return SS(W.A, W.B, W.C * gain, W.D * gain)


def split_performance_weight(slow_pole: float | None = None) -> tuple[SS, SS]:
    """``(W_I, W_R)`` with ``W_P = W_R W_I`` exactly (eq. 23b).

    ``W_I = (s + 5)(s + 15)/(s + 0.001)²`` carries the seed's slow double pole (its near-origin
    "integrator") with the two zeros of ``W_P`` nearest to it; ``W_R = (s + 50)/(500 (s + 0.2))``
    is the rest. ``W_I`` is biproper (``D = 1``), stable and minimum phase, so ``K = K̃ W_I``
    covers every proper controller (``K̃ = K W_I⁻¹``); both in balanced realizations.
    """
    slow = _w_p_poles(slow_pole)[1:]
    zeros = sorted(seed004.W_P_ZEROS)
    W_I = balanced_realization(_cascade(zeros[:len(slow)], slow, 1.0))
    W_R = _cascade(zeros[len(slow):], seed004.W_P_POLES[:1], seed004.W_P_GAIN)
    return W_I, W_R


@dataclass(frozen=True)
class Weights:
    """Eq. 23: ``W_P`` (dynamic) and the constants ``M_S, W_u, W_T = 10^(λ/20)``.

    ``W_I``, ``W_R``: the factors ``W_P = W_R W_I`` of :func:`split_performance_weight` used by
    :func:`synthesis_plant` (``None``: no split, the synthesis plant is ``augw``'s).
    """

    W_P: SS
    M_S: float = 10.0 ** (seed004.M_S_DB / 20.0)
    W_u: float = 10.0 ** (seed004.W_U_DB / 20.0)
    W_T: float = 10.0 ** (seed004.W_T_DB / 20.0)
    W_I: SS | None = None
    W_R: SS | None = None

    @classmethod
    def seed(cls, slow_pole: float | None = None) -> Weights:
        """The seed's weights (``slow_pole``: see :func:`performance_weight`) with the split."""
        W_I, W_R = split_performance_weight(slow_pole)
        return cls(performance_weight(slow_pole=slow_pole), W_I=W_I, W_R=W_R)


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


@dataclass(frozen=True)
class SynthesisPlant004:
    """The plant the LMIs are solved on: ``P̃`` with inputs ``[w, u]``, outputs
    ``[z_P, z_S, z_u, z_T, ỹ]`` (``augw``'s rows, all driven by the same ``w``), the uncertainty
    channel ``L``, ``R`` on its states, and the measurement filter ``W_I`` (``None``: ``ỹ = y``).
    The designed controller is ``K = K̃ W_I`` for ``u = K y``."""

    P: SS
    L: np.ndarray
    R: np.ndarray
    W_I: SS | None
    state_names: tuple[str, ...]


def synthesis_plant(gp: GeneralizedPlant004) -> SynthesisPlant004:
    """``P̃``: ``augw``'s channels with ``z_P = W_R v``, ``ỹ = v = W_I e`` (``e = w − q_m``).

    States ``[x̃; x_{W_I}; x_{W_R}]``: ``W_I``'s states are shared by the weight and the
    measurement, so ``F_l(P̃, K̃) = F_l(P, K̃ W_I)`` with a closed loop of ``n_x + n_K̃`` states.
    Why: in ``augw``'s ``P`` the states of ``W_P`` are driven by ``y`` alone, the filter half of
    the LMI then wants ``X`` unbounded along them and with the seed's pole at −0.001 (Hankel
    singular values ~10⁷) no SDP solver here returns a certificate; in ``P̃`` the slow states are
    read through ``W_I``'s fast zeros (−5, −15) and the LMIs solve in about a second. Every
    ``K̃`` of ``P̃`` gives ``K = K̃ W_I`` feasible for (14)/(22) on ``P`` (the two copies of ``W_I``
    differ by an uncontrollable stable mode), so this is the seed's relaxation restricted, not a
    different problem (assumptions F9).
    """
    wt = gp.weights
    if wt.W_I is None:
        return SynthesisPlant004(gp.P, gp.L, gp.R, None, gp.state_names)
    # W_R is set with W_I (Weights.seed); a cast, so a Weights with W_I but no W_R still fails below
    G, WI, WR = gp.G, wt.W_I, cast(SS, wt.W_R)
    ng, ni, nr = G.nx, WI.nx, WR.nx
    n = ng + ni + nr
    Cg = np.hstack([G.C, np.zeros((1, ni + nr))])
    # v = W_I e = C_I x_I + D_I (w − C_G x_G)
    v_C = np.hstack([-WI.D @ G.C, WI.C, np.zeros((1, nr))])
    v_D = np.hstack([WI.D, np.zeros((1, 1))])
    A = np.zeros((n, n))
    A[:ng, :ng] = G.A
    A[ng:ng + ni, :ng] = -WI.B @ G.C
    A[ng:ng + ni, ng:ng + ni] = WI.A
    A[ng + ni:] = WR.B @ v_C
    A[ng + ni:, ng + ni:] += WR.A
    B = np.zeros((n, 2))
    B[:ng, 1:] = G.B
    B[ng:ng + ni, :1] = WI.B
    B[ng + ni:] = WR.B @ v_D
    z_P_C = WR.D @ v_C + np.hstack([np.zeros((1, ng + ni)), WR.C])
    C = np.vstack([z_P_C,                                   # z_P = W_R v
                   -wt.M_S * Cg,                            # z_S = M_S (w − G u)
                   np.zeros((1, n)),                        # z_u = W_u u
                   wt.W_T * Cg,                             # z_T = W_T G u
                   v_C])                                    # ỹ = v
    D = np.vstack([WR.D @ v_D, [[wt.M_S, 0.0]], [[0.0, wt.W_u]], [[0.0, 0.0]], v_D])
    L = np.vstack([gp.L[:ng], np.zeros((ni + nr, 1))])
    R = np.hstack([gp.R[:, :ng], np.zeros((1, ni + nr))])
    names = gp.state_names[:ng] + tuple(f"x_WI{i + 1}" for i in range(ni)) \
        + tuple(f"x_WR{i + 1}" for i in range(nr))
    return SynthesisPlant004(SS(A, B, C, D), L, R, WI, names)
