"""Mixed H2/H∞ output feedback by LMIs (Scherer, Gahinet, Chilali 1997): the cross-check of the
Bernstein--Haddad design and the direct discrete-time mixed synthesis (delta-operator form)."""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import cast

import cvxpy as cp
import numpy as np

from ..lti import SS, ss_balance
from ..sdp import solve_sdp
from .problem import MixedProblem, MixedSynthesisError, mixed_plant_h2

__all__ = ["LmiMixedResult", "lmi_mixed_h2hinf"]


@dataclass
class LmiMixedResult:
    """Result of :func:`lmi_mixed_h2hinf`."""

    K: SS
    gamma: float
    h2_bound: float
    status: str
    solver: str
    seconds: float


def _lmi_constraints(p: MixedProblem, Ci, Di, V: dict, gamma: float, eps: float,
                     dt: float | None) -> list:
    """The H2 and bounded-real LMIs of ``p`` in the variables ``V`` (Scherer et al. 1997, ``D_k = 0``).

    Continuous: ``[[𝒜 + 𝒜ᵀ, ℬ], [ℬᵀ, −I]] < 0``, ``[[𝒳, 𝒞₂ᵀ], [𝒞₂, W]] > 0`` and the
    bounded-real lemma on ``(𝒜, ℬ, 𝒞∞)``; with ``dt`` their delta-operator versions.
    """
    n = p.n
    A, B1, B2, C2, D21 = p.A, p.B1, p.B2, p.C2, p.D21
    C1, D12 = p.E1, p.E2
    nw, nz = B1.shape[1], C1.shape[0]
    X, Y, Ah, Bh, Ch, W = V["X"], V["Y"], V["Ah"], V["Bh"], V["Ch"], V["W"]
    I = np.eye(n)
    # closed-loop products in the new variables (Scherer et al. 1997, with Dk = 0)
    AA = cp.bmat([[A @ X + B2 @ Ch, A], [Ah, Y @ A + Bh @ C2]])
    BB = cp.bmat([[B1], [Y @ B1 + Bh @ D21]])
    XX = cp.bmat([[X, I], [I, Y]])
    CC2 = cp.bmat([[C1 @ X + D12 @ Ch, C1]])
    CCi = cp.bmat([[Ci @ X + Di @ Ch, Ci]])
    g = gamma

    def sym(M):
        return (M + M.T) / 2

    Z = np.zeros
    cons = []
    if dt is None:
        cons.append(sym(cp.bmat([[AA + AA.T, BB], [BB.T, -np.eye(nw)]]))
                    << -eps * np.eye(2 * n + nw))
        cons.append(sym(cp.bmat([[XX, CC2.T], [CC2, W]])) >> eps * np.eye(2 * n + nz))
        cons.append(sym(cp.bmat([[AA + AA.T, BB, CCi.T],
                                 [BB.T, -g * np.eye(nw), Z((nw, nz))],
                                 [CCi, Z((nz, nw)), -g * np.eye(nz)]]))
                    << -eps * np.eye(2 * n + nw + nz))
    else:
        r = np.sqrt(dt)
        # H2 (controllability form): [[AA + AA', BB, r AA], [BB', -I, 0], [r AA', 0, -XX]] < 0
        cons.append(sym(cp.bmat([[AA + AA.T, BB, r * AA],
                                 [BB.T, -np.eye(nw), Z((nw, 2 * n))],
                                 [r * AA.T, Z((2 * n, nw)), -XX]]))
                    << -eps * np.eye(4 * n + nw))
        cons.append(sym(cp.bmat([[XX, CC2.T], [CC2, W]])) >> eps * np.eye(2 * n + nz))
        # bounded real lemma in delta form (D of the channel is 0: D11 = 0, Dk = 0)
        cons.append(sym(cp.bmat([[AA + AA.T, BB, CCi.T, r * AA.T],
                                 [BB.T, -g * np.eye(nw), Z((nw, nz)), r * BB.T],
                                 [CCi, Z((nz, nw)), -g * np.eye(nz), Z((nz, 2 * n))],
                                 [r * AA, r * BB, Z((2 * n, nz)), -XX]]))
                    << -eps * np.eye(4 * n + nw + nz))
    return cons


#: Bounded ladder of solver settings: the 10-decade spread of time constants makes the default
#: interior-point run fail near gamma_opt; a little static regularisation helps.
MIXED_LADDER: tuple[dict[str, float], ...] = ({}, {"static_regularization_constant": 1e-7, "max_iter": 400},
                {"static_regularization_constant": 1e-6, "max_iter": 400})


def _solve(prob: cp.Problem, solver: str) -> str:
    """Solve ``prob`` with :data:`MIXED_LADDER`; the final status."""
    return solve_sdp(prob, solver, MIXED_LADDER)


def _controller(p: MixedProblem, V: dict, d: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(A_k, B_k, C_k)`` from the optimal variables, in the unbalanced coordinates."""
    A, B2, C2 = p.A, p.B2, p.C2
    Xv, Yv = V["X"].value, V["Y"].value
    Ahv, Bhv, Chv = V["Ah"].value, V["Bh"].value, V["Ch"].value
    # M N' = I - X Y with N = I, M = I - X Y (nonsingular because [[X, I], [I, Y]] > 0)
    Mm = np.eye(p.n) - Xv @ Yv
    Mti = np.linalg.inv(Mm.T)
    Ak = (Ahv - Yv @ A @ Xv - Bhv @ C2 @ Xv - Yv @ B2 @ Chv) @ Mti
    Bk = Bhv
    Ck = Chv @ Mti
    T, Ti = np.diag(d), np.diag(1.0 / d)
    return T @ Ak @ Ti, T @ Bk, Ck @ Ti


def lmi_mixed_h2hinf(pb: MixedProblem, gamma: float, *, solver: str = "CLARABEL",
                     balance: bool = True, eps: float = 1e-7,
                     dt: float | None = None,
                     hinf_output: tuple[np.ndarray, np.ndarray] | None = None
                     ) -> LmiMixedResult:
    """Multi-objective H2/H∞ output feedback by LMIs (Scherer, Gahinet, Chilali 1997).

    Common Lyapunov matrix and the linearising change of variables ``(X, Y, Â, B̂, Ĉ)`` with
    ``D_k = 0`` (needed for a finite continuous H2 cost); minimise ``tr W`` subject to the H2
    LMIs on ``w → z2 = E1x + E2u`` and the bounded-real LMI ``‖T_{z∞ w}‖∞ < γ``
    (``z∞ = E1x + βE2u``).  With ``dt`` the problem data are discrete-time and the discrete
    versions of the LMIs are used (``‖T‖₂²`` is then the discrete pulse-response energy).
    The controller is recovered from ``M Nᵀ = I − X Y`` with ``N = I``.  ``hinf_output``
    ``(C∞, D∞)`` replaces ``(E1, β E2)`` for the H∞ channel, which enters the LMI scaled by ``1/γ``
    (bounded-real LMI at level 1).
    """
    t0 = time.perf_counter()
    if dt is not None:
        # delta-operator form (Middleton & Goodwin): A_d = I + dt A_delta, B_d = dt B_delta.
        # The z-domain LMIs lose ~log10(1/(dt |lambda|)) digits when A_d ~ I; in delta form
        # they are as well conditioned as the continuous ones and tend to them as dt -> 0.
        n0 = pb.n
        pb = MixedProblem((pb.A - np.eye(n0)) / dt, pb.B1 / dt, pb.B2 / dt, pb.C2, pb.D21,
                          pb.E1, pb.E2, pb.beta)
    P2 = mixed_plant_h2(pb)
    d = ss_balance(P2)[1] if balance else np.ones(pb.n)
    p = pb.similarity(d)
    n = p.n
    if hinf_output is None:
        Ci, Di = p.E1, p.beta * p.E2
    else:
        Ci, Di = np.asarray(hinf_output[0], float) @ np.diag(d), np.asarray(hinf_output[1],
                                                                             float)
    # the bounded-real LMI at level 1 on z∞/γ, an exact equivalent: at γ ≈ 20 (phase 2 with the printed
    # E2 = 10) the LMI at level γ returned "optimal" with cond(Y) ~ 4e12 and an unstable controller
    Ci, Di = Ci / gamma, Di / gamma
    nu, ny, nz = p.B2.shape[1], p.C2.shape[0], p.E1.shape[0]
    V = dict(X=cp.Variable((n, n), symmetric=True), Y=cp.Variable((n, n), symmetric=True),
             Ah=cp.Variable((n, n)), Bh=cp.Variable((n, ny)), Ch=cp.Variable((nu, n)),
             W=cp.Variable((nz, nz), symmetric=True))
    prob = cp.Problem(cp.Minimize(cp.trace(V["W"])),
                      _lmi_constraints(p, Ci, Di, V, 1.0, eps, dt))
    status = _solve(prob, solver)
    if status not in ("optimal", "optimal_inaccurate"):
        raise MixedSynthesisError(f"LMI mixed H2/Hinf infeasible or failed: {status}")
    Ak, Bk, Ck = _controller(p, V, d)
    if dt is not None:          # back from the delta form
        Ak, Bk = np.eye(n) + dt * Ak, dt * Bk
    K = SS(Ak, Bk, Ck, np.zeros((nu, ny)), dt)
    return LmiMixedResult(K=K, gamma=float(gamma),
                          h2_bound=float(np.sqrt(max(np.trace(cast(np.ndarray, V["W"].value)), 0))),
                          status=status, solver=solver, seconds=time.perf_counter() - t0)
