"""Seed 004's designs — ``K`` (with the robust-stability LMI 14d) and ``K̂`` (without) of problems
(14) and (22) — and their analysis.

Every number here is recomputed from the controller, never taken from the solver:
the closed loop ``F_l(P, K)`` on ``augw``'s plant with the seed's ``W_P``, its H∞ norm (and each
row's, :func:`loop_norms`), and the structured singular values of the closed loop ``N`` from ``[w_Δ; w]`` to
``[z_Δ; z]`` (eq. 4 with ``δ ∈ [−1, 1]``, ``L`` unscaled):

* RS, δ complex: ``μ(N₁₁) = |N₁₁(jω)|`` (one complex scalar: exact) — ``ssv.rs_peak``;
* RS, δ real (the stiffness is real): ``|N₁₁|`` at the phase crossings of ``N₁₁`` (exact,
  :func:`.ssv.real_rs_peak`) — ``ssv.rs_real_peak``; checked by the eigenvalues of the loop over
  ``k`` (:func:`stiffness_interval`);
* NP: ``σ̄(N₂₂(jω))`` (one full 1×4 block: exact);
* RP, δ complex: ``inf_d σ̄(diag(d, I) N diag(d⁻¹, 1))`` (:func:`..mu.mu_upper_bound`; two complex
  blocks, so exact); RP, δ real: the D–G upper bound (:func:`.ssv.mixed_mu_upper_bound`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.optimize as so

from ... import seed004
from ...contract import LMI_HINF, LMI_HINF_NOMINAL
from ..lti import SS, lft_lower, poles
from ..mu import mu_upper_bound
from ..norms import NormError, h2_norm
from .lmi import LmiInfeasibleError, LmiRecoveryError, LmiResult, lmi_hinf_synthesis
from .plant import (
    GeneralizedPlant004,
    JointParameters,
    StiffnessUncertainty,
    Weights,
    generalized_plant,
    linearized_joint,
)
from .ssv import mixed_mu_upper_bound, real_rs_peak

__all__ = ["Seed004Design", "design_seed004", "design_problem_22", "mu_curves", "ssv_peaks", "loop_norms",
           "closed_loop_response", "uncertainty_loop", "regulation_loop", "stiffness_interval", "DECAY",
           "RECENTER", "BISECT", "default_omega", "METHOD_ROBUST"]

#: required closed-loop decay rate of the LMIs (1/s), a tenth of W_P's slow pole 0.001; the
#: recovered closed loop must have every pole left of −DECAY/2 (:mod:`.lmi`)
DECAY: float = 1e-4
#: re-centring level of the LMI solution, ``(1 + RECENTER) γ_min``
RECENTER: float = 0.02
#: relative width of the bisection on strict feasibility that replaces an inaccurate γ_min
#: (:func:`.lmi.lmi_hinf_synthesis`, ``bisect``)
BISECT: float = 0.01
#: the two designs of each problem: with (14d) (``K``) and without (``K̂``)
METHOD_ROBUST: dict[str, bool] = {LMI_HINF: True, LMI_HINF_NOMINAL: False}


def default_omega(n: int = 2000) -> np.ndarray:
    """The dense analysis grid, 10⁻⁵ … 10⁵ rad/s (log spaced)."""
    return np.logspace(-5, 5, n)


@dataclass
class Seed004Design:
    """One controller of seed 004 with its recomputed figures of merit.

    ``channels``: ``‖·‖∞`` of each row of ``F_l(P, K)`` (``W_P S``, ``M_S S``, ``W_u K S``,
    ``W_T T``); ``peaks``: :func:`ssv_peaks`; ``problem``: ``"14"`` or ``"22"``.
    """

    method: str
    gp: GeneralizedPlant004
    lmi: LmiResult
    gamma: float
    h2_norm: float | None
    channels: dict = field(default_factory=dict)
    peaks: dict = field(default_factory=dict)
    problem: str = "14"

    @property
    def K(self) -> SS:
        """The controller, ``u = K y``, ``y = e = w − q_m``."""
        return self.lmi.K


def closed_loop_response(gp: GeneralizedPlant004, K: SS, omega: np.ndarray) -> np.ndarray:
    """``N(jω)`` from ``[w_Δ; w]`` to ``[z_Δ; z]``, shape ``(n_ω, 5, 2)``, by loop formulas.

    With ``S = 1/(1 + G K)``, ``G_Δ· / G_·Δ`` the joint's transfers from ``w_Δ`` / to ``z_Δ``:
    ``N₁₁ = G_ΔΔ − G_Δu K S G_yΔ``, ``N₁₂ = G_Δu K S``,
    ``N₂₁ = S G_yΔ (−W_P, −M_S, −W_u K, W_T)ᵀ``, ``N₂₂ = (W_P S, M_S S, W_u K S, W_T G K S)ᵀ``
    (SISO pieces: no loss of digits from the weight's 10⁷ gain below 0.1 rad/s).
    """
    G0, wt = gp.G, gp.weights
    Lt, Rt = gp.L[:G0.nx], gp.R[:, :G0.nx]
    J = SS(G0.A, np.hstack([Lt, G0.B]), np.vstack([Rt, G0.C]), np.zeros((2, 2))).freqresp(omega)
    Gdd, Gdu, Gyd, G = J[:, 0, 0], J[:, 0, 1], J[:, 1, 0], J[:, 1, 1]
    Kw = K.freqresp(omega)[:, 0, 0]
    Wp = wt.W_P.freqresp(omega)[:, 0, 0]
    S = 1.0 / (1.0 + G * Kw)
    N = np.empty((len(omega), 5, 2), complex)
    N[:, 0, 0] = Gdd - Gdu * Kw * S * Gyd
    N[:, 0, 1] = Gdu * Kw * S
    col = np.stack([Wp * S, wt.M_S * S, wt.W_u * Kw * S, wt.W_T * G * Kw * S], -1)
    N[:, 1:, 1] = col
    N[:, 1:, 0] = (S * Gyd)[:, None] * np.stack([-Wp, -wt.M_S + 0 * Wp, -wt.W_u * Kw,
                                                  wt.W_T + 0 * Wp], -1)
    return N


def _sweep_peak(f, omega: np.ndarray) -> float:
    """``max_ω f(ω)`` of a nonnegative ``f`` on the grid, every local maximum refined by a bounded
    scalar search in ``ln ω`` between its neighbours."""
    v = f(omega)
    best = float(np.max(v))
    inner = np.nonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:]))[0] + 1
    for i in inner[np.argsort(v[inner])[::-1][:8]]:
        r = so.minimize_scalar(lambda t: -float(f(np.array([np.exp(t)]))[0]), method="bounded",
                               bounds=(np.log(omega[i - 1]), np.log(omega[i + 1])),
                               options={"xatol": 1e-10})
        best = max(best, -float(r.fun))
    return best


#: the frequency sweep of :func:`loop_norms`
NORM_GRID = np.logspace(-6, 5, 20000)


def loop_norms(gp: GeneralizedPlant004, K: SS) -> tuple[float, dict[str, float]]:
    """``(‖F_l(P, K)‖∞, {row: ‖row‖∞})`` as the peaks of the loop formulas
    (:func:`closed_loop_response`) on :data:`NORM_GRID`, refined at the local maxima.

    The state-space methods lose the low-frequency plateau of ``W_P S`` (W_P's 10⁷ gain, poles
    from 10⁻³ to 10⁴ rad/s): measured on these loops, SLICOT's AB13DD up to 5 % low on the ``W_P S``
    row, the level-set iteration of :func:`..norms.hinf_norm` 0.2 % low on problem (22)'s ``K̂``.
    """
    def rows(w: np.ndarray) -> np.ndarray:
        return closed_loop_response(gp, K, w)[:, 1:, 1]

    gamma = _sweep_peak(lambda w: np.linalg.norm(rows(w), axis=1), NORM_GRID)
    per_row = {name: _sweep_peak(lambda w, i=i: np.abs(rows(w)[:, i]), NORM_GRID)
               for i, name in enumerate(gp.z_names)}
    return gamma, per_row


def uncertainty_loop(gp: GeneralizedPlant004, K: SS) -> SS:
    """``N₁₁`` as a state-space system: ``w_Δ → z_Δ`` of the joint (``L`` unscaled) in the loop
    ``u = K(−q_m)``; ``A + L δ R`` of this realization is the loop at ``k(δ)``."""
    G0 = gp.G
    P = SS(G0.A, np.hstack([gp.L[:G0.nx], G0.B]), np.vstack([gp.R[:, :G0.nx], -G0.C]), np.zeros((2, 2)))
    return lft_lower(P, K, 1, 1)


def regulation_loop(K: SS, k: float) -> SS:
    """The joint linearised at ``k`` (eq. 18) in the loop ``u = K(w − q_m)``: ``w → q_m``."""
    G = linearized_joint(k)
    P = SS(G.A, np.hstack([np.zeros((G.nx, 1)), G.B]), np.vstack([G.C, -G.C]),
           np.array([[0.0, 0.0], [1.0, 0.0]]))
    return lft_lower(P, K, 1, 1)


def stiffness_interval(gp: GeneralizedPlant004, K: SS, span: float = 20.0,
                       tol: float = 1e-9) -> tuple[float, float]:
    """``(δ₋, δ₊)``: the loop at ``k(δ)`` is stable for ``δ₋ < δ < δ₊`` (eigenvalues only).

    Bisection on ``max Re λ(A + L δ R)`` of :func:`uncertainty_loop` from the nominal ``δ = 0``
    (which must be stable) out to ``±span``; an end that stays stable is returned as ``±inf``.
    """
    N = uncertainty_loop(gp, K)
    LR = N.B @ N.C

    def stable(delta: float) -> bool:
        return bool(np.max(np.linalg.eigvals(N.A + delta * LR).real) < 0.0)

    if not stable(0.0):
        raise LmiRecoveryError("the nominal loop is unstable")
    ends = []
    for sign in (-1.0, 1.0):
        if stable(sign * span):
            probe = np.linspace(0.0, span, 401)[1:]
            bad = [x for x in probe if not stable(sign * x)]
            if not bad:
                ends.append(sign * np.inf)
                continue
            hi = bad[0]
        else:
            probe = np.linspace(0.0, span, 401)[1:]
            hi = next(x for x in probe if not stable(sign * x))
        lo = 0.0
        while hi - lo > tol * max(1.0, hi):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if stable(sign * mid) else (lo, mid)
        ends.append(sign * 0.5 * (lo + hi))
    return ends[0], ends[1]


def mu_curves(gp: GeneralizedPlant004, K: SS, omega: np.ndarray) -> dict[str, np.ndarray]:
    """``{'RS', 'NP', 'RP', 'RP_real'}`` over ``omega`` (module doc; RS is the complex bound)."""
    F = closed_loop_response(gp, K, omega)     # (n_ω, 1 + 4, 1 + 1)
    rs = np.abs(F[:, 0, 0])
    np_ = np.linalg.norm(F[:, 1:, 1:], axis=(1, 2), ord=2)
    rp, _ = mu_upper_bound(F, 1)
    rp_real = np.minimum(mixed_mu_upper_bound(F), rp)
    return {"RS": rs, "NP": np_, "RP": np.asarray(rp), "RP_real": rp_real}


def _peak(v: np.ndarray, omega: np.ndarray) -> dict:
    i = int(np.argmax(v))
    return {"peak": float(v[i]), "peak_db": float(20 * np.log10(v[i])), "omega": float(omega[i])}


def ssv_peaks(gp: GeneralizedPlant004, K: SS, omega: np.ndarray) -> dict:
    """The SSV peaks of ``K`` (module doc), the ``results.json`` record.

    ``{RS, NP, RP, RP_real: {peak, peak_db, omega}, RS_real: {peak, peak_db, omega, delta, k,
    crossings}, rs_peak, rs_real_peak, stiffness_interval: {delta, k}}``; ``RS_real.delta`` is the
    destabilising real δ, ``stiffness_interval`` the stable δ (and k) range from the eigenvalues.
    """
    curves = mu_curves(gp, K, omega)
    out: dict[str, Any] = {name: _peak(v, omega) for name, v in curves.items()}
    N = uncertainty_loop(gp, K)
    dc = complex((-N.C @ np.linalg.solve(N.A, N.B) + N.D)[0, 0])
    real = real_rs_peak(lambda w: closed_loop_response(gp, K, w)[:, 0, 0], omega, dc)
    p, unc = JointParameters(), StiffnessUncertainty()
    k_of = lambda d: unc.nominal(p) + unc.spread(p) * d          # noqa: E731
    out["RS_real"] = {"peak": real.peak, "peak_db": float(20 * np.log10(real.peak)) if real.peak > 0 else None,
                      "omega": real.omega, "delta": real.delta,
                      "k": k_of(real.delta) if np.isfinite(real.delta) else None,
                      "crossings": list(real.crossings)}
    lo, hi = stiffness_interval(gp, K)
    out["stiffness_interval"] = {"delta": [lo, hi], "k": [k_of(lo), k_of(hi)]}
    out["rs_peak"], out["rs_real_peak"] = out["RS"]["peak"], real.peak
    return out


def _evaluate(method: str, problem: str, gp: GeneralizedPlant004, res: LmiResult,
              omega: np.ndarray) -> Seed004Design:
    cl = lft_lower(gp.P, res.K, 1, 1)
    worst = float(np.max(poles(cl).real))
    if not worst < -0.5 * DECAY:
        raise LmiRecoveryError(f"{method}, problem ({problem}): the closed loop with the LMI controller is "
                               f"not stable with margin (largest pole real part {worst:.3g} ≥ {-0.5 * DECAY:.3g})")
    try:
        h2 = h2_norm(cl, strictly_proper_part=False)
    except NormError:
        h2 = None                                   # D_cl ≠ 0: ‖·‖₂ = ∞
    gamma, rows = loop_norms(gp, res.K)
    d = Seed004Design(method, gp, res, gamma=gamma, h2_norm=h2, channels=rows, problem=problem)
    d.peaks = ssv_peaks(gp, res.K, omega)
    return d


def _design(gp: GeneralizedPlant004, formulation: str, robust: bool, solver: str,
            solver_settings: dict | None) -> LmiResult:
    return lmi_hinf_synthesis(gp, robust=robust, formulation=formulation, kappa=seed004.KAPPA,
                              solver=solver, decay=DECAY, recenter=RECENTER,
                              solver_settings=solver_settings, bisect=BISECT)


def design_seed004(slow_pole: float | None = None, *, omega: np.ndarray | None = None,
                   solver: str = "CLARABEL", log=None, gp: GeneralizedPlant004 | None = None,
                   solver_settings: dict | None = None) -> dict[str, Seed004Design]:
    """``K`` (:data:`LMI_HINF`) and ``K̂`` (:data:`LMI_HINF_NOMINAL`) of problem (14).

    Parameters
    ----------
    slow_pole : float, optional
        The double pole of ``W_P`` (``None``: the seed's 0.001; other values for comparisons).
    omega : ndarray, optional
        Analysis grid (:func:`default_omega`).
    gp : GeneralizedPlant004, optional
        The generalized plant (default: the seed's, :func:`.plant.generalized_plant`).
    solver_settings : dict, optional
        Extra solver settings (tolerances), see :func:`.lmi.lmi_hinf_synthesis`.

    Raises
    ------
    LmiInfeasibleError, LmiRecoveryError
        The solver fails, or the recovered closed loop is not stable with the margin.
    """
    omega = default_omega() if omega is None else omega
    gp = gp or generalized_plant(weights=Weights.seed(slow_pole))
    out = {}
    for method, robust in METHOD_ROBUST.items():
        t0 = time.perf_counter()
        res = _design(gp, "single", robust, solver, solver_settings)
        out[method] = _evaluate(method, "14", gp, res, omega)
        if log:
            log(f"{method}: gamma {out[method].gamma:.4f} (solver {res.gamma_solver:.4f}), "
                f"{time.perf_counter() - t0:.2f} s")
    return out


def design_problem_22(gp: GeneralizedPlant004, *, solver: str = "CLARABEL", omega: np.ndarray | None = None,
                      log=None) -> tuple[list[dict], dict[str, Seed004Design]]:
    """Problem (22) with (14d) (``K``) and without (``K̂``): ``(attempts, designs)``.

    One attempt record each: ``{method, robust_lmi_14d, solver, solved, error, seconds, gamma,
    gamma_min_solver, channels, ssv}`` (``gamma`` = the recomputed ``‖F_l(P, K)‖∞``, the objective's
    own norm is ``channels['W_P S']``; null when not solved); ``designs`` holds the solved ones.
    """
    omega = default_omega() if omega is None else omega
    attempts, designs = [], {}
    for method, robust in METHOD_ROBUST.items():
        t0 = time.perf_counter()
        record: dict = {"method": method, "robust_lmi_14d": robust, "solver": solver, "solved": False,
                        "error": None, "gamma": None}
        try:
            d = _evaluate(method, "22", gp, _design(gp, "mixed", robust, solver, None), omega)
            designs[method] = d
            record.update(solved=True, gamma=d.gamma, gamma_min_solver=d.lmi.gamma_min, channels=d.channels,
                          ssv=d.peaks)
        except (LmiInfeasibleError, LmiRecoveryError) as error:
            record["error"] = str(error)
        record["seconds"] = round(time.perf_counter() - t0, 3)
        attempts.append(record)
        if log:
            log(f"problem (22), 14d {'on' if robust else 'off'}: "
                + (f"‖W_P S‖ {record['channels']['W_P S']:.4f} (solver {record['gamma_min_solver']:.4f}), "
                   f"gamma {record['gamma']:.4f}" if record["solved"] else f"not solved ({record['error']})")
                + f", {record['seconds']:.2f} s")
    return attempts, designs
