"""H2 synthesis.

Seed 000's P has ``D11 ≠ 0`` (``z2 = W_e (e + w2)`` with ``W_e(∞) = 1/M_s``), so
``‖F_l(P, K)‖₂ = ∞`` for every proper ``K``: ``D12 D_K D21`` can never cancel the
``w2 → z2`` feedthrough.  SLICOT ``SB10HD`` (``control.h2syn``) *assumes* ``D11 = 0`` and silently
ignores it.  The standard treatment used here (Zhou, Doyle, Glover 1996, §14.7 for
``D11 ≠ 0``): restrict ``K`` to be strictly proper and minimise the H2 norm of the strictly proper
part ``F_l(P, K) − D11``, which is the H2 problem of ``P`` with ``D11 := 0``.  The achieved
``h2_norm`` reported everywhere is that of the strictly proper part.
"""
from __future__ import annotations

import control
import numpy as np
import scipy.linalg as sla

from .bounded import call_with_timeout
from .hinf import check_hinf_assumptions
from .lti import SS
from .riccati import care

__all__ = ["h2syn", "h2_riccati", "h2_optimal_cost", "dh2syn", "zero_d11"]


def zero_d11(P: SS, ny: int, nu: int) -> SS:
    """``P`` with ``D11 := 0`` (the strictly proper H2 problem)."""
    D = P.D.copy()
    D[:P.noutputs - ny, :P.ninputs - nu] = 0.0
    return SS(P.A, P.B, P.C, D, P.dt)


def _slycot_h2syn(A, B, C, D, ny, nu):
    K = control.h2syn(control.ss(A, B, C, D), ny, nu)
    return np.asarray(K.A), np.asarray(K.B), np.asarray(K.C), np.asarray(K.D)


def h2syn(P: SS, ny: int, nu: int, *, timeout: float = 30.0, check: bool = True) -> SS:
    """H2-optimal strictly proper controller via ``control.h2syn`` on ``P`` with ``D11 = 0``.

    The SLICOT call runs in a worker process with a time limit
    (:func:`~uarm_control.synthesis.bounded.call_with_timeout`).
    """
    if check:
        check_hinf_assumptions(P, ny, nu)
    P0 = zero_d11(P, ny, nu)
    A, B, C, D = call_with_timeout(_slycot_h2syn, P0.A, P0.B, P0.C, P0.D, ny, nu,
                                   timeout=timeout)
    return SS(A, B, C, D)


def h2_riccati(P: SS, ny: int, nu: int) -> tuple[SS, np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray]:
    """H2-optimal controller from the two Riccati equations (general ``D12ᵀC1``, ``B1D21ᵀ``).

    ``X2``: ``AᵀX + XA − (XB2 + C1ᵀD12)(D12ᵀD12)⁻¹(B2ᵀX + D12ᵀC1) + C1ᵀC1 = 0``,
    ``F2 = −(D12ᵀD12)⁻¹(B2ᵀX2 + D12ᵀC1)``; dually ``Y2``, ``L2 = −(Y2C2ᵀ + B1D21ᵀ)(D21D21ᵀ)⁻¹``;
    ``K = (A + B2F2 + L2C2, −L2, F2, 0)`` (``D11`` ignored, see module docstring).

    Returns
    -------
    (SS, X2, Y2, F2, L2)
    """
    nw, nz = P.ninputs - nu, P.noutputs - ny
    A, B1, B2 = P.A, P.B[:, :nw], P.B[:, nw:]
    C1, C2 = P.C[:nz], P.C[nz:]
    D12, D21 = P.D[:nz, nw:], P.D[nz:, :nw]
    R1 = D12.T @ D12
    R2 = D21 @ D21.T
    X = care(A, B2, C1.T @ C1, R1, C1.T @ D12).X
    Y = care(A.T, C2.T, B1 @ B1.T, R2, B1 @ D21.T).X
    F = -np.linalg.solve(R1, B2.T @ X + D12.T @ C1)
    L = -(Y @ C2.T + B1 @ D21.T) @ np.linalg.inv(R2)
    K = SS(A + B2 @ F + L @ C2, -L, F, np.zeros((nu, ny)))
    return K, X, Y, F, L


def h2_optimal_cost(P: SS, ny: int, nu: int) -> float:
    """Closed-form optimal value ``min ‖F_l(P, K) − D11‖₂ = (tr B1ᵀX2B1 + tr R1 F2 Y2 F2ᵀ)^½``."""
    nw = P.ninputs - nu
    nz = P.noutputs - ny
    _, X, Y, F, _ = h2_riccati(P, ny, nu)
    B1 = P.B[:, :nw]
    D12 = P.D[:nz, nw:]
    return float(np.sqrt(np.trace(B1.T @ X @ B1) + np.trace(D12.T @ D12 @ F @ Y @ F.T)))


def dh2syn(Pd: SS, ny: int, nu: int) -> SS:
    """Discrete-time H2 controller (predictor form, strictly proper) from two DAREs.

    ``X = DARE(A, B2, C1ᵀC1, D12ᵀD12, C1ᵀD12)``, ``F = −(B2ᵀXB2 + D12ᵀD12)⁻¹(B2ᵀXA + D12ᵀC1)``;
    ``Y = DARE(Aᵀ, C2ᵀ, B1B1ᵀ, D21D21ᵀ, B1D21ᵀ)``, ``L = −(AYC2ᵀ + B1D21ᵀ)(C2YC2ᵀ + D21D21ᵀ)⁻¹``;
    ``x̂⁺ = (A + B2F + LC2) x̂ − L y``, ``u = F x̂``.
    """
    nw, nz = Pd.ninputs - nu, Pd.noutputs - ny
    A, B1, B2 = Pd.A, Pd.B[:, :nw], Pd.B[:, nw:]
    C1, C2 = Pd.C[:nz], Pd.C[nz:]
    D12, D21 = Pd.D[:nz, nw:], Pd.D[nz:, :nw]
    X = sla.solve_discrete_are(A, B2, C1.T @ C1, D12.T @ D12, s=C1.T @ D12)
    Y = sla.solve_discrete_are(A.T, C2.T, B1 @ B1.T, D21 @ D21.T, s=B1 @ D21.T)
    F = -np.linalg.solve(B2.T @ X @ B2 + D12.T @ D12, B2.T @ X @ A + D12.T @ C1)
    L = -(A @ Y @ C2.T + B1 @ D21.T) @ np.linalg.inv(C2 @ Y @ C2.T + D21 @ D21.T)
    return SS(A + B2 @ F + L @ C2, -L, F, np.zeros((nu, ny)), Pd.dt)
