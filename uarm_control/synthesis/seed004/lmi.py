"""LMI synthesis of seed 004: problems (14) and (22) by the change of variables of
Scherer, Gahinet & Chilali (1997), solved with cvxpy.

With the closed-loop Lyapunov matrix ``𝒫 = [[Y, N], [Nᵀ, ∗]]``, ``𝒫⁻¹ = [[X, M], [Mᵀ, ∗]]``,
``M Nᵀ = I − X Y`` and the new variables

.. math::  \\hat A = N A_K M^T + N B_K C_y X + Y B_u C_K M^T + Y (A + B_u D_K C_y) X, \\quad
           \\hat B = N B_K + Y B_u D_K, \\quad \\hat C = C_K M^T + D_K C_y X, \\quad
           \\hat D = D_K,

every bounded-real inequality (8) on a channel ``(B_j, C_j, D_j)`` of the closed loop, with
the *same* ``𝒫`` (the Lyapunov shaping paradigm), becomes linear in ``(X, Y, Â, B̂, Ĉ, D̂, γ)``:

.. math::  \\begin{pmatrix} \\mathcal A + \\mathcal A^T & \\mathcal B_j & \\mathcal C_j^T \\\\
           \\mathcal B_j^T & -\\gamma_j I & \\mathcal D_j^T \\\\
           \\mathcal C_j & \\mathcal D_j & -\\gamma_j I \\end{pmatrix} \\prec 0, \\qquad
           \\begin{pmatrix} X & I \\\\ I & Y \\end{pmatrix} \\succ 0.

* problem (14): one channel ``w → z`` with ``γ`` minimised (14c), and with ``robust=True`` the
  robust-stability channel ``w_Δ → z_Δ`` through ``κ L`` and ``R`` at level 1 (14d);
* problem (22) (``formulation="mixed"``): ``‖W_P S‖∞ < γ`` minimised, ``‖M_S S‖∞ < 1``,
  ``‖W_u K S‖∞ < 1``, ``‖W_T T‖∞ < 1``, each the channel ``w → z_i`` of one row of ``augw``'s
  plant (all driven by the same ``w``) with the same ``𝒫``, and (14d).

The LMIs are solved on :func:`.plant.synthesis_plant` (the measurement filtered by ``W_I``; the
controller is ``K = K̃ W_I``), in the contragredient coordinates of a Riccati reference design
(:mod:`.conditioning`; ``coordinates="riccati"``, the default) or on a diagonally balanced copy
of the plant (``"tb01id"``); the controller's states are not affected. ``K̃`` is recovered with
the factors of ``M Nᵀ = I − X Y`` from its SVD (``M = U Σ^{1/2}``, ``N = V Σ^{1/2}``: both
inverses are an orthogonal matrix times a diagonal one; ``λ(X Y)`` reaches ~10¹⁰ and the textbook
``N = I`` puts the whole condition number into ``M⁻¹``, which flipped a slow closed-loop pole
across the axis with solver round-off). The recovered closed loop must have every pole left of
``−α/2`` (half the certified decay rate ``α``), else :class:`LmiRecoveryError`. Strict
inequalities are ``≼ −ε I``. The bound γ the solver returns is *not* reported as the design's γ:
:mod:`.analysis` recomputes every norm from the controller.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from ...errors import UarmError
from ..lti import SS, lft_lower, poles, series, ss_balance
from ..sdp import solve_sdp
from .conditioning import contragredient_coordinates
from .plant import GeneralizedPlant004, synthesis_plant

__all__ = ["LmiResult", "LmiInfeasibleError", "LmiRecoveryError", "lmi_hinf_synthesis",
           "recover_controller", "FORMULATIONS", "COORDINATES"]

FORMULATIONS = ("mixed", "single")
COORDINATES = ("riccati", "tb01id", "identity")


class LmiInfeasibleError(UarmError, RuntimeError):
    """The LMI problem is infeasible (e.g. a fixed γ below the achievable) or the solver failed."""


class LmiRecoveryError(UarmError, RuntimeError):
    """The controller recovered from the LMI variables does not give the certified closed loop."""


@dataclass
class LmiResult:
    """Result of :func:`lmi_hinf_synthesis` (``gamma_solver`` is the solver's bound only).

    ``gamma_min`` is the minimised γ of (14a); ``gamma_solver`` the level certified for the
    returned controller (``(1 + recenter) γ_min`` after re-centring). ``K = K̃ W_I`` is the
    controller for ``u = K y``; ``K_tilde`` the LMI's own (for ``ỹ = W_I y``);
    ``max_pole_real`` the largest real part of the LMI's closed loop ``F_l(P̃, K̃)``.
    """

    K: SS
    K_tilde: SS
    max_pole_real: float
    gamma_solver: float
    gamma_min: float
    status: str
    solver: str
    seconds: float
    robust: bool
    formulation: str
    kappa: float


def _sym(M):
    return (M + M.T) / 2


def _brl(AA, Bj, Cj, Dj, g, eps, XI=None, decay=0.0):
    """Bounded-real LMI of one channel at level ``g`` and margin ``eps`` (floats or cvxpy);
    with ``decay = α > 0`` the Lyapunov term is ``𝒜 + 𝒜ᵀ + 2α [[X, I], [I, Y]]`` (all
    closed-loop poles left of ``−α``)."""
    nw, nz = Bj.shape[1], Cj.shape[0]
    n2 = AA.shape[0]
    gw = g * np.eye(nw)
    gz = g * np.eye(nz)
    lyap = AA + AA.T if not decay else AA + AA.T + 2.0 * decay * XI
    M = cp.bmat([[lyap, Bj, Cj.T], [Bj.T, -gw, Dj.T], [Cj, Dj, -gz]])
    return _sym(M) << -eps * np.eye(n2 + nw + nz)


def _channels(gp: GeneralizedPlant004, formulation: str) -> list[tuple[list, list]]:
    """Channels ``(input columns, output rows)`` of the synthesis plant, the objective first:
    (14) all of ``z``; (22) each row of ``augw``'s ``z`` alone, all driven by ``w``."""
    w = list(range(gp.nw))
    if formulation == "single":
        return [(w, list(range(gp.nz)))]
    return [(w, [i]) for i in range(gp.nz)]


def _problem(P: SS, L: np.ndarray, R: np.ndarray, channels: list, nw: int, robust: bool,
             gamma: float | None, eps: float, center: bool = False, decay: float = 0.0):
    """The cvxpy problem in the variables of Scherer et al. (1997) on the (balanced) data.

    ``gamma=None``: minimise γ. Fixed ``gamma`` and ``center``: maximise the common margin
    ``t ∈ [eps, 1]`` of all the inequalities (an interior point: well-conditioned ``I − X Y``).
    """
    nu, ny = 1, 1
    n, nz = P.nx, P.noutputs - ny
    A, B1, B2 = P.A, P.B[:, :nw], P.B[:, nw:]
    C1, C2 = P.C[:nz], P.C[nz:]
    D11, D12, D21 = P.D[:nz, :nw], P.D[:nz, nw:], P.D[nz:, :nw]
    V = dict(X=cp.Variable((n, n), symmetric=True), Y=cp.Variable((n, n), symmetric=True),
             Ah=cp.Variable((n, n)), Bh=cp.Variable((n, ny)), Ch=cp.Variable((nu, n)),
             Dh=cp.Variable((nu, ny)))
    X, Y, Ah, Bh, Ch, Dh = (V[k] for k in ("X", "Y", "Ah", "Bh", "Ch", "Dh"))
    I = np.eye(n)
    AA = cp.bmat([[A @ X + B2 @ Ch, A + B2 @ Dh @ C2], [Ah, Y @ A + Bh @ C2]])
    BB = cp.bmat([[B1 + B2 @ Dh @ D21], [Y @ B1 + Bh @ D21]])
    CC = cp.bmat([[C1 @ X + D12 @ Ch, C1 + D12 @ Dh @ C2]])
    DD = D11 + D12 @ Dh @ D21
    g = cp.Variable(nonneg=True) if gamma is None else float(gamma)
    eps_floor = eps
    t = cp.Variable() if center else eps
    XI = cp.bmat([[X, I], [I, Y]])
    cons = [_sym(XI) >> t * np.eye(2 * n)]
    for j, (cols, rows) in enumerate(channels):     # every inequality with margin t
        cons.append(_brl(AA, BB[:, cols], CC[rows, :], DD[rows, :][:, cols],
                         g if j == 0 else 1.0, t, XI, decay))
    if robust:      # (14d): w_Δ → z_Δ at level 1, with the same 𝒫
        BL = cp.bmat([[L], [Y @ L]])
        CR = cp.bmat([[R @ X, R]])
        cons.append(_brl(AA, BL, CR, np.zeros((1, 1)), 1.0, t, XI, decay))
    if center:
        cons += [t >= eps_floor, t <= 1.0]
    obj = cp.Minimize(g) if gamma is None else (cp.Maximize(t) if center else cp.Minimize(0))
    return cp.Problem(obj, cons), V, g


def _solve(prob: cp.Problem, solver: str, settings: dict | None = None) -> str:
    """Solve with a short ladder of settings (CLARABEL: one regularised retry); the final status.
    ``settings`` are added to every rung (e.g. tolerances)."""
    ladder = ({}, {"static_regularization_constant": 1e-7, "max_iter": 400}) if solver == "CLARABEL" else ({},)
    return solve_sdp(prob, solver, [{**rung, **(settings or {})} for rung in ladder])


def recover_controller(P: SS, X: np.ndarray, Y: np.ndarray, Ah: np.ndarray, Bh: np.ndarray,
                       Ch: np.ndarray, Dh: np.ndarray, nw: int, nz: int) -> SS:
    """``(A_K, B_K, C_K, D_K)`` from the variables of the change of variables (module doc).

    With ``I − X Y = U Σ Vᵀ``, ``M = U Σ^{1/2}``, ``N = V Σ^{1/2}``:
    ``N⁻¹ = Σ^{−1/2} Vᵀ`` and ``M⁻ᵀ = U Σ^{−1/2}``, so no general inverse is formed::

        D_K = D̂,  B_K = N⁻¹ (B̂ − Y B_u D_K),  C_K = (Ĉ − D_K C_y X) M⁻ᵀ,
        A_K = N⁻¹ (Â − N B_K C_y X − Y B_u C_K Mᵀ − Y (A + B_u D_K C_y) X) M⁻ᵀ.
    """
    A, B2, C2 = P.A, P.B[:, nw:], P.C[nz:]
    U, sv, Vt = np.linalg.svd(np.eye(P.nx) - X @ Y)
    r = np.sqrt(sv)
    M, N = U * r, Vt.T * r
    Ni = Vt / r[:, None]                       # N⁻¹ = Σ^{−1/2} Vᵀ
    Mti = U / r[None, :]                       # M⁻ᵀ = U Σ^{−1/2}
    Dk = Dh
    Bk = Ni @ (Bh - Y @ B2 @ Dk)
    Ck = (Ch - Dk @ C2 @ X) @ Mti
    Ak = Ni @ (Ah - N @ Bk @ C2 @ X - Y @ B2 @ Ck @ M.T - Y @ (A + B2 @ Dk @ C2) @ X) @ Mti
    return SS(Ak, Bk, Ck, Dk)


def _controller(P: SS, V: dict, nw: int, nz: int) -> SS:
    """:func:`recover_controller` from the cvxpy variables."""
    return recover_controller(P, V["X"].value, V["Y"].value, V["Ah"].value, V["Bh"].value,
                              V["Ch"].value, V["Dh"].value, nw, nz)


def _check_recovery(P: SS, Kt: SS, decay: float, what: str) -> float:
    """The largest real part of the poles of ``F_l(P̃, K̃)``; :class:`LmiRecoveryError` unless
    it is below ``−α/2`` (``α = decay``; below 0 for ``α = 0``)."""
    worst = float(np.max(poles(lft_lower(P, Kt, 1, 1)).real))
    if not (np.isfinite(worst) and worst < -0.5 * decay and worst < 0.0):
        raise LmiRecoveryError(
            f"LMI problem {what}: the recovered controller does not give the certified closed "
            f"loop (largest pole real part {worst:.3g}, certified below {-decay:.3g})")
    return worst


def _feasibility_bisection(feasible, hi: float, rel: float) -> tuple[float, int]:
    """The smallest level in ``[hi/2, hi]`` with ``feasible(level)`` (``hi`` assumed feasible), to
    the relative width ``rel`` (bisection in ``ln γ``); and the number of solves."""
    lo, n = 0.5 * hi, 0
    n += 1
    if feasible(lo):
        return lo, n
    while hi / lo > 1.0 + rel:
        mid = float(np.sqrt(lo * hi))
        n += 1
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi, n


def _coordinates(P: SS, Pfull: SS, n_joint: int, how: str):
    """``(T, T⁻¹)`` of the synthesis coordinates ``x = T x̄``."""
    if how == "riccati":
        T, Ti, _ = contragredient_coordinates(P, n_joint)
        return T, Ti
    d = ss_balance(Pfull)[1] if how == "tb01id" else np.ones(P.nx)
    return np.diag(d), np.diag(1.0 / d)       # tb01id scales A by D⁻¹ A D


# lmi_hinf_synthesis is ~85 lines: the LMIs of problem (14) written out in the order of the paper
def _checked_options(formulation: str, kappa: float | None, coordinates: str, gamma: float | None) -> float:
    """:func:`lmi_hinf_synthesis`'s options checked; returns κ (the seed's 0.75 when ``None``)."""
    if formulation not in FORMULATIONS:
        raise ValueError(f"formulation must be one of {FORMULATIONS}, got {formulation!r}")
    kappa = 0.75 if kappa is None else float(kappa)
    if not (0.0 < kappa <= 1.0):
        raise ValueError(f"need 0 < kappa <= 1, got {kappa}")
    if coordinates not in COORDINATES:
        raise ValueError(f"coordinates must be one of {COORDINATES}, got {coordinates!r}")
    if gamma is not None and not (np.isfinite(gamma) and gamma > 0):
        raise ValueError(f"gamma must be positive, got {gamma}")
    return kappa


def lmi_hinf_synthesis(gp: GeneralizedPlant004, *, robust: bool = True,
                       formulation: str = "single", kappa: float | None = None,
                       gamma: float | None = None, solver: str = "CLARABEL",
                       eps: float = 1e-6, coordinates: str = "riccati",
                       recenter: float | None = 0.02, decay: float = 0.0,
                       solver_settings: dict | None = None, bisect: float | None = None) -> LmiResult:
    """Full-order output-feedback controller of problem (14) or (22), optionally with (14d).

    Parameters
    ----------
    gp : GeneralizedPlant004
        The generalized plant with its uncertainty channel (:func:`.plant.generalized_plant`).
    robust : bool
        Add the robust-stability LMI (14d) (controller ``K``); ``False`` gives ``K̂``.
    formulation : {'single', 'mixed'}
        ``'single'``: problem (14c) on all of ``z`` (what the seed solves, Section 6);
        ``'mixed'``: problem (22).
    kappa : float, optional
        Scaling of ``L`` in (14d), ``0 < κ ≤ 1`` (default the seed's 0.75).
    gamma : float, optional
        Fixed γ: a feasibility problem instead of minimising γ.
    solver : str
        A cvxpy SDP solver (``'CLARABEL'``, ``'SCS'``).
    eps : float
        Margin of the strict inequalities.
    coordinates : {'riccati', 'tb01id', 'identity'}
        State coordinates of the LMIs (module doc).
    recenter : float, optional
        After minimising, solve again at the fixed level ``(1 + recenter) γ_min`` (or at the
        given ``gamma``) for the point of largest margin, ``≼ −t I`` and
        ``[[X, I], [I, Y]] ≽ t I`` with ``t`` maximised: the minimiser sits on the boundary
        where ``I − X Y`` is nearly singular and the recovered controller is useless
        (observed: closed loops unstable although the solver reports ``optimal``).
        ``None``: no re-centring.
    decay : float
        Required decay rate ``α ≥ 0`` of the closed loop (see :func:`_brl`).
    solver_settings : dict, optional
        Extra solver settings (e.g. tolerances), added to every rung of the ladder.
    bisect : float, optional
        When the minimisation of γ ends ``optimal_inaccurate`` (it stalls at a level that moves by
        tens of % with round-off in the data: measured on (14) with (14d)), replace ``γ_min`` by the
        smallest level the solver certifies strictly feasible (status ``optimal`` at fixed γ), found
        by bisection in ``ln γ`` on ``[γ_min/2, γ_min]`` to the relative width ``bisect``.

    Returns
    -------
    LmiResult
        The controller for ``u = K y`` (``y = e = w − q_m``): ``K = K̃ W_I``, ``K̃`` of the order of
        the synthesis plant.

    Raises
    ------
    ValueError
        Unknown formulation or coordinates, κ outside ``(0, 1]``, γ not positive.
    LmiInfeasibleError
        Infeasible problem or solver failure.
    LmiRecoveryError
        The recovered closed loop has a pole right of ``−α/2``.
    """
    kappa = _checked_options(formulation, kappa, coordinates, gamma)
    t0 = time.perf_counter()
    what = ("(14)" if formulation == "single" else "(22)") + (" with (14d)" if robust else "")
    sp = synthesis_plant(gp)
    P, channels, nw = sp.P, _channels(gp, formulation), gp.nw
    Pfull = SS(P.A, np.hstack([kappa * sp.L, P.B]), np.vstack([sp.R, P.C]),
               np.zeros((P.noutputs + 1, P.ninputs + 1)))
    T, Ti = _coordinates(P, Pfull, gp.G.nx, coordinates)
    # x = T x̄: Ā = T⁻¹ A T, B̄ = T⁻¹ B, C̄ = C T
    Pb = SS(Ti @ P.A @ T, Ti @ P.B, P.C @ T, P.D)
    Lb, Rb = Ti @ (kappa * sp.L), sp.R @ T
    prob, V, g = _problem(Pb, Lb, Rb, channels, nw, robust, gamma, eps, decay=decay)
    status = _solve(prob, solver, solver_settings)
    if status not in ("optimal", "optimal_inaccurate"):
        raise LmiInfeasibleError(f"LMI problem {what} infeasible or failed ({solver}): {status}"
                                 + (f" at fixed gamma = {gamma}" if gamma is not None else ""))
    g_min = float(g.value) if gamma is None else float(gamma)
    if gamma is None and status != "optimal" and bisect is not None:
        g_min, n_feas = _feasibility_bisection(
            lambda level: _solve(_problem(Pb, Lb, Rb, channels, nw, robust, level, eps, decay=decay)[0],
                                 solver, solver_settings) == "optimal", g_min, bisect)
        status = f"{status}; bisection on feasibility: {n_feas} solves"
    gs = g_min
    if recenter is not None:
        level = g_min * (1.0 + recenter) if gamma is None else g_min
        prob2, V2, _ = _problem(Pb, Lb, Rb, channels, nw, robust, level, eps, center=True,
                                decay=decay)
        st2 = _solve(prob2, solver, solver_settings)
        if st2 in ("optimal", "optimal_inaccurate"):
            V, gs, status = V2, level, f"{status}; centred: {st2}"
    # the controller's states are not affected by the plant's coordinates
    Kt = _controller(Pb, V, nw, Pb.noutputs - 1)
    worst = _check_recovery(Pb, Kt, decay, what)
    K = Kt if sp.W_I is None else series(sp.W_I, Kt)
    return LmiResult(K=K, K_tilde=Kt, max_pole_real=worst, gamma_solver=gs, gamma_min=g_min,
                     status=status, solver=solver, seconds=time.perf_counter() - t0,
                     robust=robust, formulation=formulation, kappa=kappa)
