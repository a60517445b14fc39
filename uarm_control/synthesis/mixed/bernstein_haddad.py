"""Mixed H2/H∞ control: Bernstein--Haddad (1989) coupled Riccati equations and an LMI cross-check.

Problem (seed 000, eqs. 13--17; Bernstein & Haddad, IEEE TAC 34(3), 1989).  Plant
``ẋ = A x + B1 w + B2 u``, ``y = C2 x + D21 w``; strictly proper full-order controller
``ẋ_k = A_k x_k + B_k y``, ``u = C_k x_k``.  Minimise the LQG (H2) cost

    J = lim E[xᵀ R1 x + uᵀ R2 u] = ‖T_{z2 w}‖₂²,   z2 = E1 x + E2 u,  R1 = E1ᵀE1, R2 = E2ᵀE2,

subject to ``‖T_{z∞ w}‖∞ ≤ γ`` with ``z∞ = E1∞ x + E2∞ u``.  Seed 000 takes ``R1∞ = R1``
("C2 = E1") and, as its controller formula ``S = (I + β²γ⁻² Q̂ P)⁻¹`` shows, ``R2∞ = β² R2``:
``z∞ = E1 x + β E2 u``.  B&H replace the closed-loop Lyapunov equation by the Riccati equation
``Ã Q̃ + Q̃ Ãᵀ + γ⁻² Q̃ R̃∞ Q̃ + Ṽ = 0`` whose solution bounds the covariance; minimising the
bound ``tr(Q̃ R̃)`` gives, for the full-order case, with ``V1 = B1B1ᵀ``, ``V2 = D21D21ᵀ``,
``V12 = B1D21ᵀ`` (the seed assumes ``V12 = 0``; here ``w2`` drives both ``y`` and ``W_e``, so the
general form derived in ``docs/assumptions.md`` is used), ``Σ = B2 R2⁻¹ B2ᵀ``, ``λ = γ⁻²``:

    (15)  A Q + Q Aᵀ + V1 + λ Q R1∞ Q − (Q C2ᵀ + V12) V2⁻¹ (C2 Q + V12ᵀ) = 0
    (16)  Āᵀ P + P Ā + R1 − Sᵀ P Σ P S = 0,             Ā = A + λ (Q + Q̂) R1∞
    (17)  A_Q Q̂ + Q̂ A_Qᵀ + λ Q̂ (R1∞ + β² Sᵀ P Σ P S) Q̂ + B_k V2 B_kᵀ = 0,
          A_Q = A − Σ P S + λ Q R1∞,   S = (I + β² λ Q̂ P)⁻¹
    A_k = A − B_k C2 − Σ P S + λ Q R1∞,  B_k = (Q C2ᵀ + V12) V2⁻¹,  C_k = −R2⁻¹ B2ᵀ P S.

(15) is decoupled; (16)--(17) are solved by Newton's method along a continuation in ``λ`` from
``λ = 0`` (where they are the LQG equations: LQR Riccati, Kalman Riccati, a Lyapunov equation).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.optimize as so

from ..lti import SS, is_stable, lft_lower, ss_balance
from ..riccati import RiccatiError, care, lyap, ric
from .problem import MixedProblem, MixedSynthesisError, mixed_plant_h2, mixed_plant_hinf

__all__ = ["MixedResult", "bernstein_haddad", "auxiliary_cost"]


@dataclass
class MixedResult:
    """Result of :func:`bernstein_haddad`.

    Attributes
    ----------
    K : SS
        Controller ``(A_k, B_k, C_k, 0)`` in the original plant coordinates (``u = K y``).
    gamma : float
        H∞ bound imposed on ``w → z∞``.
    Q, P, Qhat, Phat : ndarray
        Solutions of (15), (16), (17) and the fourth optimal-projection equation (``P̂``;
        Mustafa 1991 shows ``P̂ ≥ 0`` is necessary for the bound to be minimal).
    residuals : dict
        Relative residuals of (15)--(17).
    aux_cost : float
        Bernstein--Haddad bound ``tr(Q̃ R̃)`` on the H2 cost ``J``.
    steps : int
        Continuation steps taken.
    """

    K: SS
    gamma: float
    Q: np.ndarray
    P: np.ndarray
    Qhat: np.ndarray
    Phat: np.ndarray
    residuals: dict
    aux_cost: float
    steps: int
    newton_iterations: int
    seconds: float = 0.0
    path: list = field(default_factory=list)


def _cc(pb: MixedProblem, lam, Q, P, Qh):
    """``C_k`` from the ``C_k``-stationarity condition (general ``N = E1ᵀE2``).

    ``C_k = −R2⁻¹ [B2ᵀP + Nᵀ(I + βλ(Q + Q̂)P)] S``, ``S = (I + β²λ Q̂ P)⁻¹``; for ``N = 0``
    this is the seed's ``C_k = −R2⁻¹ B2ᵀ P S``.
    """
    n = pb.n
    R2 = pb.E2.T @ pb.E2
    N = pb.E1.T @ pb.E2
    b = pb.beta
    S = np.linalg.inv(np.eye(n) + b ** 2 * lam * Qh @ P)
    rhs = pb.B2.T @ P + N.T @ (np.eye(n) + b * lam * (Q + Qh) @ P)
    return S, -np.linalg.solve(R2, rhs @ S)


def _gains(pb: MixedProblem, lam, Q, P, Qh):
    """``S, A_k, B_k, C_k`` from the three solutions."""
    A, B2, C2 = pb.A, pb.B2, pb.C2
    R1 = pb.E1.T @ pb.E1
    N = pb.E1.T @ pb.E2
    V2 = pb.D21 @ pb.D21.T
    V12 = pb.B1 @ pb.D21.T
    S, Ck = _cc(pb, lam, Q, P, Qh)
    Bk = (Q @ C2.T + V12) @ np.linalg.inv(V2)
    Ak = A - Bk @ C2 + B2 @ Ck + lam * Q @ (R1 + pb.beta * N @ Ck)
    return S, Ak, Bk, Ck


def _solve_q(pb: MixedProblem, lam: float) -> np.ndarray:
    """Eq. (15): an H∞-filter type Riccati equation (stabilising solution)."""
    A, C2 = pb.A, pb.C2
    R1 = pb.E1.T @ pb.E1
    V1 = pb.B1 @ pb.B1.T
    V2i = np.linalg.inv(pb.D21 @ pb.D21.T)
    V12 = pb.B1 @ pb.D21.T
    Ar = A - V12 @ V2i @ C2
    res = ric(Ar.T, -(C2.T @ V2i @ C2 - lam * R1), V1 - V12 @ V2i @ V12.T)
    Q = res.X
    if np.linalg.eigvalsh(Q).min() < -1e-9 * max(1.0, np.abs(Q).max()):
        raise MixedSynthesisError("Q of eq. (15) is not positive semidefinite")
    return Q


def _residuals(pb: MixedProblem, lam, Q, P, Qh):
    """Residuals of (16), (17) in the general (unsimplified) form.

    With ``N = E1ᵀE2`` and ``C_k`` from :func:`_cc`:
    ``G = A + B2C_k + λQ(R1 + βNC_k) + λQ̂ M``, ``M = R1 + βNC_k + βC_kᵀNᵀ + β²C_kᵀR2C_k``,
    (16) ``GᵀP + PG + R1 + NC_k + C_kᵀNᵀ + C_kᵀR2C_k = 0``,
    (17) ``A_QQ̂ + Q̂A_Qᵀ + λQ̂MQ̂ + B_kV2B_kᵀ = 0``, ``A_Q = A + B2C_k + λQ(R1 + βNC_k)``.
    For ``N = 0`` they are eqs. 16--17 of the seed (``SᵀPΣPS`` form, see docs).
    """
    A, B2 = pb.A, pb.B2
    R1 = pb.E1.T @ pb.E1
    R2 = pb.E2.T @ pb.E2
    N = pb.E1.T @ pb.E2
    b = pb.beta
    S, Ak, Bk, Ck = _gains(pb, lam, Q, P, Qh)
    V2 = pb.D21 @ pb.D21.T
    M = R1 + b * N @ Ck + b * Ck.T @ N.T + b ** 2 * Ck.T @ R2 @ Ck
    AQ = A + B2 @ Ck + lam * Q @ (R1 + b * N @ Ck)
    G = AQ + lam * Qh @ M
    F16 = G.T @ P + P @ G + R1 + N @ Ck + Ck.T @ N.T + Ck.T @ R2 @ Ck
    F17 = AQ @ Qh + Qh @ AQ.T + lam * Qh @ M @ Qh + Bk @ V2 @ Bk.T
    return F16, F17


def _sym_vec(M, iu):
    return M[iu]


def _vec_sym(v, n, iu):
    M = np.zeros((n, n))
    M[iu] = v
    return M + M.T - np.diag(np.diag(M))


def _newton(pb, lam, Q, P0, Qh0, tol=1e-11, maxfev=4000):
    n = pb.n
    iu = np.triu_indices(n)
    sP = max(1.0, np.abs(P0).max())
    sQ = max(1.0, np.abs(Qh0).max())
    R1n = max(1.0, np.linalg.norm(pb.E1.T @ pb.E1, 2))
    Vn = max(1.0, np.linalg.norm(pb.B1 @ pb.B1.T, 2))

    def fun(v):
        P = _vec_sym(v[:len(iu[0])], n, iu) * sP
        Qh = _vec_sym(v[len(iu[0]):], n, iu) * sQ
        F16, F17 = _residuals(pb, lam, Q, P, Qh)
        return np.concatenate([_sym_vec(F16, iu) / (R1n + sP), _sym_vec(F17, iu) / (Vn + sQ)])

    v0 = np.concatenate([_sym_vec(P0 / sP, iu), _sym_vec(Qh0 / sQ, iu)])
    sol = so.root(fun, v0, method="hybr", options=dict(xtol=tol, maxfev=maxfev))
    P = _vec_sym(sol.x[:len(iu[0])], n, iu) * sP
    Qh = _vec_sym(sol.x[len(iu[0]):], n, iu) * sQ
    return P, Qh, float(np.abs(fun(sol.x)).max()), int(sol.nfev)


def _lqg_start(pb: MixedProblem):
    """λ = 0: LQR Riccati for P, Kalman Riccati for Q, Lyapunov equation for Q̂."""
    A, B2 = pb.A, pb.B2
    R1 = pb.E1.T @ pb.E1
    R2 = pb.E2.T @ pb.E2
    N = pb.E1.T @ pb.E2
    P = care(A, B2, R1, R2, N).X
    Q = _solve_q(pb, 0.0)
    _, Ak, Bk, Ck = _gains(pb, 0.0, Q, P, np.zeros_like(P))
    V2 = pb.D21 @ pb.D21.T
    Qh = lyap(A + B2 @ Ck, Bk @ V2 @ Bk.T)
    return Q, P, Qh


def _admissible(pb, lam, Q, P, Qh, K: SS) -> tuple[bool, str]:
    tolp = 1e-8
    for name, M in (("P", P), ("Qhat", Qh)):
        ev = np.linalg.eigvalsh(M)
        if ev.min() < -tolp * max(1.0, ev.max()):
            return False, f"{name} not PSD (min eig {ev.min():.3e})"
    cl = lft_lower(mixed_plant_h2(pb), K, pb.C2.shape[0], pb.B2.shape[1])
    if not is_stable(cl):
        return False, "closed loop unstable"
    return True, "ok"


def bernstein_haddad(pb: MixedProblem, gamma: float, *, steps: int = 24,
                     max_halvings: int = 12, balance: bool = True) -> MixedResult:
    """Solve (15)--(17) at level ``gamma`` by continuation in ``λ = γ⁻²`` from 0.

    Parameters
    ----------
    pb : MixedProblem
        Problem data.
    gamma : float
        H∞ bound on ``w → z∞``.
    steps : int
        Nominal number of continuation steps (uniform in ``λ``; halved adaptively on failure).
    max_halvings : int
        Bound on step halvings (keeps the run time bounded).
    balance : bool
        Solve in ``TB01ID``-balanced state coordinates (results mapped back).

    Raises
    ------
    MixedSynthesisError
        If the path cannot be continued to ``gamma`` with admissible solutions.
    """
    t0 = time.perf_counter()
    d = ss_balance(mixed_plant_h2(pb))[1] if balance else np.ones(pb.n)
    pbb = pb.similarity(d)
    lam_t = 1.0 / gamma ** 2
    Q, P, Qh = _lqg_start(pbb)
    lam = 0.0
    h = lam_t / steps
    nsteps, nfev, halv = 0, 0, 0
    path = []
    prev = None   # (lam, P, Qh) of the previous accepted step, for the secant predictor
    while lam < lam_t * (1 - 1e-14):
        lam_n = min(lam + h, lam_t)
        try:
            Qn = _solve_q(pbb, lam_n)
            if prev is not None and lam > prev[0]:
                r = (lam_n - lam) / (lam - prev[0])
                P0, Qh0 = P + r * (P - prev[1]), Qh + r * (Qh - prev[2])
            else:
                P0, Qh0 = P, Qh
            Pn, Qhn, err, fe = _newton(pbb, lam_n, Qn, P0, Qh0)
            nfev += fe
            ok = err < 1e-9
            why = f"Newton residual {err:.2e}"
            if ok:
                _, Ak, Bk, Ck = _gains(pbb, lam_n, Qn, Pn, Qhn)
                ok, why = _admissible(pbb, lam_n, Qn, Pn, Qhn,
                                      SS(Ak, Bk, Ck, np.zeros((Ck.shape[0], Bk.shape[1]))))
        except (RiccatiError, np.linalg.LinAlgError, MixedSynthesisError) as exc:
            ok, why = False, str(exc)
        if ok:
            prev = (lam, P, Qh)
            lam, Q, P, Qh = lam_n, Qn, Pn, Qhn
            nsteps += 1
            path.append((1.0 / np.sqrt(lam) if lam > 0 else np.inf, float(np.trace(P))))
            h = min(h * 1.5, lam_t / steps * 4)
        else:
            halv += 1
            h /= 2.0
            if halv > max_halvings * 4 or h < lam_t * 1e-6:
                g_reached = 1.0 / np.sqrt(lam) if lam > 0 else np.inf
                raise MixedSynthesisError(
                    f"continuation stopped at gamma = {g_reached:.6g} (target {gamma:.6g}): "
                    f"{why}")
    return _result(pb, pbb, d, lam, Q, P, Qh, gamma, nsteps, nfev, path,
                   time.perf_counter() - t0)


def _result(pb: MixedProblem, pbb: MixedProblem, d: np.ndarray, lam: float, Q, P, Qh,
            gamma: float, nsteps: int, nfev: int, path: list, seconds: float) -> MixedResult:
    """:class:`MixedResult` from the solutions in the balanced coordinates ``x = diag(d) x_b``."""
    S, Ak, Bk, Ck = _gains(pbb, lam, Q, P, Qh)
    F16, F17 = _residuals(pbb, lam, Q, P, Qh)
    # back to original coordinates: x = T x_b, X_orig = T X_b T' (covariances),
    # P_orig = T^-T P_b T^-1 (cost matrices)
    T, Ti = np.diag(d), np.diag(1.0 / d)
    Kb = SS(Ak, Bk, Ck, np.zeros((Ck.shape[0], Bk.shape[1])))
    K = SS(T @ Ak @ Ti, T @ Bk, Ck @ Ti, Kb.D)  # controller state x_k = T x_kb
    Qo, Qho = T @ Q @ T.T, T @ Qh @ T.T
    Po = Ti.T @ P @ Ti
    Phat = _phat(pbb, lam, Q, P, Qh)
    Phato = Ti.T @ Phat @ Ti
    R1 = pb.E1.T @ pb.E1
    R2 = pb.E2.T @ pb.E2
    N = pb.E1.T @ pb.E2
    aux = float(np.trace((Qo + Qho) @ R1) + 2 * np.trace(Qho @ K.C.T @ N.T)
                + np.trace(Qho @ K.C.T @ R2 @ K.C))
    res = dict(eq15=_rel_res15(pbb, lam, Q),
               eq16=float(np.linalg.norm(F16) / (1 + np.linalg.norm(P) * np.linalg.norm(pbb.A))),
               eq17=float(np.linalg.norm(F17) / (1 + np.linalg.norm(Qh) * np.linalg.norm(pbb.A))))
    return MixedResult(K=K, gamma=float(gamma), Q=Qo, P=Po, Qhat=Qho, Phat=Phato,
                       residuals=res, aux_cost=aux, steps=nsteps, newton_iterations=nfev,
                       seconds=seconds, path=path)


def _rel_res15(pb, lam, Q):
    A, C2 = pb.A, pb.C2
    R1 = pb.E1.T @ pb.E1
    V1 = pb.B1 @ pb.B1.T
    V2i = np.linalg.inv(pb.D21 @ pb.D21.T)
    V12 = pb.B1 @ pb.D21.T
    F = A @ Q + Q @ A.T + V1 + lam * Q @ R1 @ Q - (Q @ C2.T + V12) @ V2i @ (C2 @ Q + V12.T)
    return float(np.linalg.norm(F) / (1 + np.linalg.norm(Q) * np.linalg.norm(A)))


def _phat(pb, lam, Q, P, Qh):
    """Fourth optimal-projection equation: (1,1) block of the closed-loop adjoint equation.

    In error coordinates ``[x − x_k; x_k]`` the closed-loop multiplier is
    ``[[P + P̂, P], [P, P]]``; its (1,1) block gives the Lyapunov equation
    ``G11ᵀ(P + P̂) + (P + P̂) G11 + G21ᵀ P + P G21 + R1 = 0`` with
    ``G11 = A − B_k C2 + λ Q R1``, ``G21 = B_k C2 + λ Q̂ (R1 + β C_kᵀ Nᵀ)``.
    """
    R1 = pb.E1.T @ pb.E1
    N = pb.E1.T @ pb.E2
    _, Ak, Bk, Ck = _gains(pb, lam, Q, P, Qh)
    G11 = pb.A - Bk @ pb.C2 + lam * Q @ R1
    G21 = Bk @ pb.C2 + lam * Qh @ (R1 + pb.beta * Ck.T @ N.T)
    W = sla.solve_continuous_lyapunov(G11.T, -(G21.T @ P + P @ G21 + R1))
    W = 0.5 * (W + W.T)
    return W - P


def auxiliary_cost(pb: MixedProblem, K: SS, gamma: float) -> float:
    """B&H bound ``tr(Q̃ R̃)``: ``Q̃`` the stabilising solution of the closed-loop Riccati equation.

    ``Ã Q̃ + Q̃ Ãᵀ + γ⁻² Q̃ R̃∞ Q̃ + Ṽ = 0`` (computed from the closed loop, independently of
    the coupled equations).  Raises :class:`~uarm_control.synthesis.riccati.RiccatiError` if
    ``‖T_{z∞w}‖∞ ≥ γ``.
    """
    ny, nu = pb.C2.shape[0], pb.B2.shape[1]
    cl2 = lft_lower(mixed_plant_h2(pb), K, ny, nu)
    cli = lft_lower(mixed_plant_hinf(pb), K, ny, nu)
    At, Dt = cl2.A, cl2.B
    Rinf = cli.C.T @ cli.C
    Rt = cl2.C.T @ cl2.C
    Qt = ric(At.T, Rinf / gamma ** 2, Dt @ Dt.T).X
    return float(np.trace(Qt @ Rt))
