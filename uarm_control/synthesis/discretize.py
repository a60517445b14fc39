"""Discretisation of plants and controllers, and the sampled-data evaluation.

* :func:`c2d_zoh` -- exact zero-order-hold equivalent (matrix exponential).
* :func:`c2d_tustin` / :func:`d2c_tustin` -- bilinear map ``s = c (z − 1)/(z + 1)``,
  ``c = ω_p / tan(ω_p T/2)`` (pre-warped at ``ω_p``; ``c = 2/T`` without pre-warping).  The map
  sends the imaginary axis onto the unit circle, so stability and H∞ norms are preserved
  exactly: ``K_d(e^{jωT}) = K(jΩ)``, ``Ω = c tan(ωT/2)``.
* :func:`residualize_states` -- singular perturbation of selected states (``ẋ_f := 0``).
* :func:`discrete_design_plant` -- the discrete generalized plant: ``W_Δ`` (pole at
  ``ω_bc/ε₁ = 10⁶ rad/s``, far above the Nyquist frequency) is replaced by its
  singular-perturbation approximation ``W_Δ(0) = 1/M_u``, then the plant is discretised with a
  zero-order hold on all inputs (see ``docs/assumptions.md``, *Synthesis*).
* :func:`sampled_data_norms` -- stability and norms of ``F_l(P_d, K_d)``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
import scipy.linalg as sla

from .generalized_plant import GeneralizedPlant
from .lti import SS, is_stable, lft_lower
from .norms import h2_norm, hinf_norm

__all__ = ["c2d_zoh", "c2d_tustin", "d2c_tustin", "tustin_constant", "residualize_states",
           "discrete_design_plant", "sampled_data_norms", "SampledDataNorms",
           "weight_band_error"]


def c2d_zoh(G: SS, dt: float) -> SS:
    """Zero-order-hold discretisation: ``A_d = e^{A T}``, ``B_d = ∫₀ᵀ e^{Aτ} dτ B``."""
    n, m = G.nx, G.ninputs
    M = np.zeros((n + m, n + m))
    M[:n, :n] = G.A * dt
    M[:n, n:] = G.B * dt
    E = sla.expm(M)
    return SS(E[:n, :n], E[:n, n:], G.C, G.D, dt)


def tustin_constant(dt: float, prewarp: float | None = None) -> float:
    """``c`` of ``s = c (z − 1)/(z + 1)``: ``2/T``, or ``ω_p / tan(ω_p T/2)`` when pre-warped."""
    if prewarp is None or prewarp <= 0:
        return 2.0 / dt
    if prewarp * dt / 2 >= np.pi / 2:
        raise ValueError("pre-warp frequency must be below the Nyquist frequency")
    return float(prewarp / np.tan(prewarp * dt / 2))


def c2d_tustin(G: SS, dt: float, prewarp: float | None = None) -> SS:
    """Bilinear (Tustin) discretisation, optionally pre-warped at ``prewarp`` rad/s."""
    c = tustin_constant(dt, prewarp)
    n = G.nx
    if n == 0:
        return SS(G.A, G.B, G.C, G.D, dt)
    E = c * np.eye(n) - G.A
    Ei = np.linalg.inv(E)
    Ad = Ei @ (c * np.eye(n) + G.A)
    Bd = np.sqrt(2 * c) * Ei @ G.B
    Cd = np.sqrt(2 * c) * G.C @ Ei
    Dd = G.D + G.C @ Ei @ G.B
    return SS(Ad, Bd, Cd, Dd, dt)


def d2c_tustin(Gd: SS, prewarp: float | None = None) -> SS:
    """Inverse of :func:`c2d_tustin` (requires no pole at ``z = −1``)."""
    dt = Gd.dt
    # Gd is discrete (a continuous Gd still fails in tustin_constant, as before)
    c = tustin_constant(cast(float, dt), prewarp)
    n = Gd.nx
    if n == 0:
        return SS(Gd.A, Gd.B, Gd.C, Gd.D, None)
    F = np.eye(n) + Gd.A
    Fi = np.linalg.inv(F)
    A = c * Fi @ (Gd.A - np.eye(n))
    B = np.sqrt(2 * c) * Fi @ Gd.B
    C = np.sqrt(2 * c) * Gd.C @ Fi
    D = Gd.D - Gd.C @ Fi @ Gd.B
    return SS(A, B, C, D, None)


def residualize_states(G: SS, idx) -> SS:
    """Singular perturbation of the states ``idx`` (their derivatives set to zero)."""
    idx = np.asarray(idx, int)
    keep = np.setdiff1d(np.arange(G.nx), idx)
    A11, A12 = G.A[np.ix_(keep, keep)], G.A[np.ix_(keep, idx)]
    A21, A22 = G.A[np.ix_(idx, keep)], G.A[np.ix_(idx, idx)]
    B1, B2 = G.B[keep], G.B[idx]
    C1, C2 = G.C[:, keep], G.C[:, idx]
    X = np.linalg.solve(A22, np.hstack([A21, B2]))
    nk = len(keep)
    return SS(A11 - A12 @ X[:, :nk], B1 - A12 @ X[:, nk:], C1 - C2 @ X[:, :nk],
              G.D - C2 @ X[:, nk:], G.dt)


def weight_band_error(plant: GeneralizedPlant, dt: float) -> float:
    """Largest relative magnitude error of ``W_Δ ≈ W_Δ(0)`` on ``[0, π/T]``."""
    n = plant.nu
    idx = np.arange(2 * n, 3 * n)
    Ad = plant.A[np.ix_(idx, idx)]
    Bd = plant.B[idx][:, plant.nw:]
    Cd = plant.C[:plant.nz1][:, idx]
    Dd = plant.D[:plant.nz1, plant.nw:]
    w = np.linspace(0.0, np.pi / dt, 2001)
    W = SS(Ad, Bd, Cd, Dd).freqresp(w)
    W0 = Dd - Cd @ np.linalg.solve(Ad, Bd)
    mag = np.abs(W[:, 0, 0])
    return float(np.max(np.abs(mag - abs(W0[0, 0])) / mag))


def discrete_design_plant(plant: GeneralizedPlant, dt: float) -> GeneralizedPlant:
    """Discrete generalized plant used for the digital controllers.

    The ``W_Δ`` states (``x_WΔ``) are residualised -- at 1 kHz the weight is its DC value
    ``1/M_u`` to within :func:`weight_band_error` in magnitude over the whole Nyquist band --
    and the remaining plant (error dynamics and ``W_e``) is discretised exactly for
    piecewise-constant ``w`` and ``u`` (zero-order hold).
    """
    n = plant.nu
    idx = np.arange(2 * n, 3 * n)
    Pr = residualize_states(SS(plant.A, plant.B, plant.C, plant.D), idx)
    Pd = c2d_zoh(Pr, dt)
    names = [s for i, s in enumerate(plant.state_names) if i not in set(idx.tolist())]
    return GeneralizedPlant(Pd.A, Pd.B, Pd.C, Pd.D, plant.nw1, plant.nw2, plant.nu,
                            plant.nz1, plant.nz2, plant.ny, dt, tuple(names))


@dataclass
class SampledDataNorms:
    """Stability and norms of a discrete closed loop ``F_l(P_d, K_d)``.

    ``h2`` is the continuous-equivalent H2 norm of the strictly proper part,
    ``sqrt(Σ_{k≥1} ‖g_k‖_F² / T)`` (``w`` a zero-order-held white noise of unit intensity);
    it tends to the continuous strictly-proper H2 norm as ``T → 0``.
    """

    stable: bool
    spectral_radius: float
    hinf: float
    hinf_frequency: float
    h2: float


def sampled_data_norms(Pd: SS, Kd: SS, ny: int, nu: int) -> SampledDataNorms:
    """Closed loop of the discrete plant and controller: stability, H∞ and H2 norms."""
    cl = lft_lower(Pd, Kd, ny, nu)
    rho = float(np.max(np.abs(np.linalg.eigvals(cl.A)))) if cl.nx else 0.0
    if not is_stable(cl):
        return SampledDataNorms(False, rho, np.inf, np.nan, np.inf)
    hinf, wpk = hinf_norm(cl, return_frequency=True)
    h2 = h2_norm(cl, strictly_proper_part=True) / np.sqrt(cast(float, Pd.dt))    # Pd is discrete
    return SampledDataNorms(True, rho, float(hinf), float(wpk), float(h2))
