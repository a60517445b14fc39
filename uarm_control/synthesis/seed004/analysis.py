"""Seed 004's designs ``K`` (problem (14) with (14d)) and ``K̂`` (without), and their analysis.

Every number here is recomputed from the controller, never taken from the solver:
the closed loop ``F_l(P, K)``, its H∞ and H2 norms, and the structured singular values of the
closed loop ``N`` from ``[w_Δ; w]`` to ``[z_Δ; z]`` (eq. 4 with ``δ ∈ [−1, 1]``, ``L`` unscaled):

* RS: ``μ_Δ(N₁₁) = |N₁₁(jω)|`` (one complex scalar: exact);
* NP: ``μ_{Δ_P}(N₂₂) = σ̄(N₂₂(jω))`` (one full 1×4 block: exact);
* RP: ``μ`` of ``N`` for ``diag(δ, Δ_P)``, upper bound ``inf_d σ̄(diag(d, I) N diag(d⁻¹, 1))``
  (:func:`..mu.mu_upper_bound`; two complex blocks, so the D-scale bound is exact too).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ... import seed004
from ...contract import LMI_HINF, LMI_HINF_NOMINAL
from ..lti import SS, is_stable, lft_lower
from ..mu import mu_upper_bound
from ..norms import NormError, h2_norm, hinf_norm
from .lmi import LmiInfeasibleError, LmiResult, lmi_hinf_synthesis
from .plant import GeneralizedPlant004, Weights, generalized_plant, linearized_joint

__all__ = ["Seed004Design", "design_seed004", "mu_curves", "closed_loop_response", "regulation_loop", "DECAY",
           "RECENTER", "default_omega", "try_mixed_formulation"]

#: required closed-loop decay rate of the LMIs (1/s), far below the slowest weight pole 0.01
DECAY: float = 1e-4
#: re-centring level of the LMI solution, ``(1 + RECENTER) γ_min``
RECENTER: float = 0.02


def default_omega(n: int = 2000) -> np.ndarray:
    """The dense analysis grid, 10⁻⁵ … 10⁵ rad/s (log spaced)."""
    return np.logspace(-5, 5, n)


@dataclass
class Seed004Design:
    """One controller of seed 004 with its recomputed figures of merit."""

    method: str
    gp: GeneralizedPlant004
    lmi: LmiResult
    gamma: float
    h2_norm: float | None
    peaks: dict = field(default_factory=dict)

    @property
    def K(self) -> SS:
        """The controller, ``u = K y``, ``y = e = w − q_m``."""
        return self.lmi.K


def closed_loop_response(gp: GeneralizedPlant004, K: SS, omega: np.ndarray) -> np.ndarray:
    """``N(jω)`` from ``[w_Δ; w]`` to ``[z_Δ; z]``, shape ``(n_ω, 5, 2)``, by loop formulas.

    The 14-state closed loop's own frequency response loses all digits below ~0.1 rad/s
    (states from 10⁻² to 10⁴ rad/s, gains 10⁷); the SISO pieces do not. With
    ``S = 1/(1 + G K)``, ``G_Δ· / G_·Δ`` the joint's transfers from ``w_Δ`` / to ``z_Δ``:
    ``N₁₁ = G_ΔΔ − G_Δu K S G_yΔ``, ``N₁₂ = G_Δu K S``,
    ``N₂₁ = S G_yΔ (−W_P, −M_S, −W_u K, W_T)ᵀ``, ``N₂₂ = (W_P S, M_S S, W_u K S, W_T G K S)ᵀ``.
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


def mu_curves(gp: GeneralizedPlant004, K: SS, omega: np.ndarray) -> dict[str, np.ndarray]:
    """``{'RS', 'NP', 'RP'}`` over ``omega`` (module doc)."""
    F = closed_loop_response(gp, K, omega)     # (n_ω, 1 + 4, 1 + 1)
    rs = np.abs(F[:, 0, 0])
    np_ = np.linalg.norm(F[:, 1:, 1:], axis=(1, 2), ord=2)
    rp, _ = mu_upper_bound(F, 1)
    return {"RS": rs, "NP": np_, "RP": np.asarray(rp)}


def _peaks(curves: dict, omega: np.ndarray) -> dict:
    out = {}
    for name, v in curves.items():
        i = int(np.argmax(v))
        out[name] = {"peak": float(v[i]), "peak_db": float(20 * np.log10(v[i])),
                     "omega": float(omega[i])}
    return out


def regulation_loop(K: SS, k: float) -> SS:
    """The joint linearised at ``k`` (eq. 18) in the loop ``u = K(w − q_m)``: ``w → q_m``."""
    G = linearized_joint(k)
    P = SS(G.A, np.hstack([np.zeros((G.nx, 1)), G.B]), np.vstack([G.C, -G.C]),
           np.array([[0.0, 0.0], [1.0, 0.0]]))
    return lft_lower(P, K, 1, 1)


def _evaluate(method: str, gp: GeneralizedPlant004, res: LmiResult,
              omega: np.ndarray) -> Seed004Design:
    cl = lft_lower(gp.P, res.K, 1, 1)
    if not is_stable(cl):
        raise NormError(f"{method}: the closed loop with the LMI controller is unstable")
    try:
        h2 = h2_norm(cl, strictly_proper_part=False)
    except NormError:
        h2 = None                                   # D_cl ≠ 0: ‖·‖₂ = ∞
    d = Seed004Design(method, gp, res, gamma=hinf_norm(cl), h2_norm=h2)
    d.peaks = _peaks(mu_curves(gp, res.K, omega), omega)
    return d


def design_seed004(slow_pole: float | None = seed004.W_P_SLOW_POLE_LMI, *,
                   omega: np.ndarray | None = None, solver: str = "CLARABEL",
                   log=None) -> dict[str, Seed004Design]:
    """``K`` (:data:`LMI_HINF`) and ``K̂`` (:data:`LMI_HINF_NOMINAL`) of problem (14).

    Parameters
    ----------
    slow_pole : float, optional
        The double pole of ``W_P`` (default the deviation 0.01, assumptions F9; ``None``: the
        seed's 0.001, which the solvers here do not solve).
    omega : ndarray, optional
        Analysis grid (:func:`default_omega`).
    """
    omega = default_omega() if omega is None else omega
    gp = generalized_plant(weights=Weights.seed(slow_pole))
    out = {}
    for method, robust in ((LMI_HINF, True), (LMI_HINF_NOMINAL, False)):
        t0 = time.perf_counter()
        res = lmi_hinf_synthesis(gp, robust=robust, formulation="single",
                                 kappa=seed004.KAPPA, solver=solver, decay=DECAY,
                                 recenter=RECENTER)
        out[method] = _evaluate(method, gp, res, omega)
        if log:
            log(f"{method}: gamma {out[method].gamma:.4f} (solver {res.gamma_solver:.4f}), "
                f"{time.perf_counter() - t0:.2f} s")
    return out


def try_mixed_formulation(gp: GeneralizedPlant004, *, solver: str = "CLARABEL",
                          omega: np.ndarray | None = None) -> list[dict]:
    """Problem (22) (``formulation="mixed"``) with and without (14d), as attempted by ``study --seed 004``.

    Returns one record per attempt: ``{robust_lmi_14d, solver, solved, error, seconds}`` and, when
    solved, ``gamma`` and the μ ``ssv`` peaks recomputed from the controller. Measured here with
    W_P's pole at 0.01: CLARABEL fails in < 1 s on both, SCS reports them infeasible (inaccurate)
    after ≈ 16 s (docs/seed004.md).
    """
    omega = default_omega() if omega is None else omega
    out = []
    for robust in (True, False):
        t0 = time.perf_counter()
        record: dict = {"robust_lmi_14d": robust, "solver": solver, "solved": False, "error": None}
        try:
            res = lmi_hinf_synthesis(gp, robust=robust, formulation="mixed", kappa=seed004.KAPPA,
                                     solver=solver, decay=DECAY, recenter=RECENTER)
            d = _evaluate(f"problem (22), 14d={robust}", gp, res, omega)
            record.update(solved=True, gamma=d.gamma, ssv=d.peaks)
        except (LmiInfeasibleError, NormError) as error:
            record["error"] = str(error)
        record["seconds"] = round(time.perf_counter() - t0, 3)
        out.append(record)
    return out
