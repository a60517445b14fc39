"""Structured singular values of seed 004 with the stiffness uncertainty δ **real**.

The stiffness ``k(δ) = k + k̄δ`` is a real parameter (eq. 1, ``δ ∈ [−1, 1] ⊂ ℝ``); the complex
bound of :mod:`.analysis` (``|N₁₁|``) treats it as a complex disc and over-states the risk.

* RS, exact: for one real scalar ``δ`` the loop ``1 − δ N₁₁(jω)`` can vanish only where
  ``N₁₁(jω)`` is real, so ``μ_ℝ(N₁₁(jω)) = |N₁₁(jω)|`` there and 0 elsewhere; the peak is the
  largest ``|N₁₁|`` over the *phase crossings* ``Im N₁₁(jω) = 0`` (``ω = 0`` included), and the
  destabilising ``δ`` is ``1/N₁₁(jω_c)`` (:func:`real_rs_peak`).
* RP, an upper bound: real ``δ`` and the complex ``1×4`` performance block, the D–G scaling bound
  of Fan, Tits & Doyle (1991): ``μ ≤ β`` if for some ``d > 0``, ``g ∈ ℝ``
  ``Mᴴ D_L M + j g (Mᴴ E_zᵀ E_w − E_wᵀ E_z M) ≼ β² D_R``, ``D_L = diag(d, I₄)``,
  ``D_R = diag(d, 1)``, ``E_z``, ``E_w`` picking ``z_Δ`` and ``w_Δ``. Everything is 2×2 and in
  closed form; ``g = 0`` is the complex bound (:func:`mixed_mu_upper_bound`).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.optimize as so

__all__ = ["RealRsPeak", "real_rs_peak", "mixed_mu_upper_bound"]

_GOLD = (np.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class RealRsPeak:
    """The real-δ robust-stability peak and where it is.

    ``peak = |N₁₁(jω_c)|`` (0 if no crossing), ``omega`` its frequency, ``delta = 1/N₁₁(jω_c)`` the
    destabilising real δ of smallest magnitude (``inf`` if none), ``crossings`` all phase-crossing
    frequencies found.
    """

    peak: float
    omega: float
    delta: float
    crossings: tuple[float, ...]


def real_rs_peak(n11: Callable[[np.ndarray], np.ndarray], omega: np.ndarray,
                 n11_dc: complex | None = None) -> RealRsPeak:
    """Exact real-δ μ peak of the scalar ``N₁₁`` (module doc).

    Parameters
    ----------
    n11 : callable
        ``ω ↦ N₁₁(jω)`` on an array of frequencies.
    omega : ndarray
        Ascending grid; every sign change of ``Im N₁₁`` between two neighbours is refined by
        Brent's method (a crossing between two grid points without a sign change is missed:
        the grid must be dense where ``N₁₁`` turns fast).
    n11_dc : complex, optional
        ``N₁₁(0)`` (the crossing at ``ω = 0``), e.g. ``−R A⁻¹ L`` of the closed loop.
    """
    omega = np.asarray(omega, float)
    im = np.imag(n11(omega))
    found: list[tuple[float, complex]] = []
    if n11_dc is not None and np.isfinite(n11_dc):
        found.append((0.0, complex(n11_dc)))
    for i in np.nonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0)[0]:
        w_c = so.brentq(lambda w: float(np.imag(n11(np.array([w]))[0])), omega[i], omega[i + 1],
                        xtol=1e-14, rtol=1e-13)
        found.append((w_c, complex(n11(np.array([w_c]))[0])))
    if not found:
        return RealRsPeak(0.0, float("nan"), float("inf"), ())
    w_c, v = max(found, key=lambda f: abs(f[1]))
    peak = abs(v)
    return RealRsPeak(peak, w_c, (1.0 / v.real) if peak > 0 else float("inf"),
                      tuple(f[0] for f in found))


def _pencil_terms(M: np.ndarray) -> tuple[np.ndarray, ...]:
    """The ``d``- and ``g``-independent pieces of ``H(d, g)`` for a stack ``M`` (F, m, 2)."""
    p = np.abs(M) ** 2
    return (p[:, 0, 0], p[:, 1:, 0].sum(axis=1), p[:, 0, 1], p[:, 1:, 1].sum(axis=1),
            np.conj(M[:, 0, 0]) * M[:, 0, 1], np.sum(np.conj(M[:, 1:, 0]) * M[:, 1:, 1], axis=1),
            2.0 * M[:, 0, 0].imag, -1j * M[:, 0, 1])


def _lambda_max(terms: tuple[np.ndarray, ...], t: np.ndarray, g: np.ndarray) -> np.ndarray:
    """``λ_max(D_R^{−1/2} H(d, g) D_R^{−1/2})``, ``d = e^t``, ``H = Mᴴ D_L M + j g (·)``, closed form."""
    a0, a1, c0, c1, b0, b1, ga, gb = terms
    d = np.exp(t)
    a = (d * a0 + a1 + g * ga) / d
    c = d * c0 + c1
    b = (d * b0 + b1 + g * gb) / np.sqrt(d)
    return 0.5 * (a + c) + np.sqrt((0.5 * (a - c)) ** 2 + np.abs(b) ** 2)


def _golden(f: Callable[[np.ndarray], np.ndarray], lo: np.ndarray, hi: np.ndarray,
            iters: int) -> np.ndarray:
    """Vectorised golden-section minimiser of unimodal ``f`` on ``[lo, hi]``."""
    a, b = lo.copy(), hi.copy()
    for _ in range(iters):
        c = b - _GOLD * (b - a)
        e = a + _GOLD * (b - a)
        left = f(c) < f(e)
        b = np.where(left, e, b)
        a = np.where(left, a, c)
    return 0.5 * (a + b)


def mixed_mu_upper_bound(M: np.ndarray, t_range: float = 30.0, iters: int = 32) -> np.ndarray:
    """D–G upper bound of μ for ``Δ = diag(δ ∈ ℝ, Δ_P ∈ ℂ^{1×(m−1)})`` (module doc).

    ``M`` is a stack ``(F, m, 2)``: inputs ``[w_Δ, w]``, outputs ``[z_Δ, z]``. The bound is
    ``inf_{d, g} √max(λ_max, 0)``: for fixed ``d`` the largest eigenvalue is convex in ``g``
    (searched through ``g = s tan θ``), and its minimum over ``g`` is quasi-convex in ``ln d``
    (partial minimum of a quasi-convex function); both by golden sections.
    """
    M = np.asarray(M, complex)
    F = M.shape[0]
    terms = _pencil_terms(M)
    scale = np.sum(np.abs(M) ** 2, axis=(1, 2)) + 1e-300
    lever = np.abs(M[:, 0, 0].imag) + np.abs(M[:, 0, 1]) + 1e-300

    def best_g(t: np.ndarray) -> np.ndarray:
        s = scale * np.exp(np.minimum(t, 0.0)) / lever
        th = _golden(lambda th: _lambda_max(terms, t, s * np.tan(th)),
                     np.full(F, -0.5 * np.pi + 1e-9), np.full(F, 0.5 * np.pi - 1e-9), iters)
        return s * np.tan(th)

    def inner(t: np.ndarray) -> np.ndarray:
        return _lambda_max(terms, t, best_g(t))

    t = _golden(inner, np.full(F, -t_range), np.full(F, t_range), iters)
    lam = np.minimum(inner(t), _lambda_max(terms, t, np.zeros(F)))
    return np.sqrt(np.maximum(lam, 0.0))
