"""Structured singular value bounds and μ-synthesis by D-K iteration (seed 000, eqs. 18--19).

Block structure of seed 000's P: ``Δ = diag(Δ_u, Δ_p)``, ``Δ_u`` (``n × n`` full complex) the
input multiplicative uncertainty (``w1 = Δ_u z1``, ``z1 = W_Δ u``) and ``Δ_p`` (``n × n`` full
complex) the performance block (``w2 = Δ_p z2``).  The scalings commuting with Δ are
``D = diag(d I_n, I_n)``.

* :func:`mu_upper_bound` computes ``inf_d σ̄(D M D⁻¹)`` for two full blocks by golden-section
  search in ``t = ln d`` -- exact because ``σ̄(e^{tE} M e^{−tE})`` is log-convex in ``t``
  (Sezginer & Overton 1990), vectorised over frequency; for two (or three) full blocks the bound
  *equals* μ (Doyle 1982).
* :func:`mu_lower_bound` builds a structured ``Δ`` from the singular vectors of the optimally
  scaled matrix and returns ``ρ(M Δ₀)`` (a rigorous lower bound, equal to the upper bound at a
  smooth interior optimum).
* :func:`fit_dscale` fits ``|d(jω)|`` by a stable, minimum-phase ``d(s) = g ∏(s+z_i)/(s+p_i)``
  (log-magnitude least squares, ``z_i, p_i > 0``).
* :func:`dk_iteration` runs steps 1--6 of the seed; every accepted iteration has a μ peak no
  larger than the previous one (the best controller is kept).
"""
# Size (~420 lines, just over the ~400 guideline): the μ bounds, the D-scale fit and the D-K
# iteration share the private scaling helpers; not split in the layout change.
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np
import scipy.optimize as so

from .hinf import hinfsyn
from .lti import SS, is_stable, lft_lower, series

__all__ = ["regularized_dscale", "dscale_fit_weights", "mu_upper_bound", "mu_lower_bound", "mu_frequency_sweep",
           "fit_dscale", "DScaleFit", "dk_iteration", "DKResult", "DKIteration", "scaled_plant",
           "mu_grid"]

_GOLD = (np.sqrt(5.0) - 1.0) / 2.0


def _scaled_sigma(M: np.ndarray, n1: int, t: np.ndarray) -> np.ndarray:
    """``σ̄(D M D⁻¹)`` with ``D = diag(e^t I_{n1}, I)`` for a stack ``M`` (F, m, m)."""
    Ms = M.copy()
    e = np.exp(t)[:, None, None]
    Ms[:, :n1, n1:] *= e
    Ms[:, n1:, :n1] /= e
    if Ms.shape[1] == 2:  # closed form for 2x2: sigma_max^2 = (|M|_F^2 + sqrt(..))/2
        fro2 = np.sum(np.abs(Ms) ** 2, axis=(1, 2))
        det = np.abs(Ms[:, 0, 0] * Ms[:, 1, 1] - Ms[:, 0, 1] * Ms[:, 1, 0])
        return np.sqrt(0.5 * (fro2 + np.sqrt(np.maximum(fro2 ** 2 - 4 * det ** 2, 0.0))))
    H = np.conj(np.swapaxes(Ms, 1, 2)) @ Ms
    return np.sqrt(np.maximum(np.linalg.eigvalsh(H)[:, -1], 0.0))


def mu_upper_bound(M: np.ndarray, n1: int, t_range: float = 35.0,
                   iters: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Upper bound ``inf_d σ̄(diag(d I, I) M diag(d⁻¹ I, I))`` for two full complex blocks.

    Parameters
    ----------
    M : ndarray
        ``(m, m)`` or a stack ``(F, m, m)`` of complex matrices.
    n1 : int
        Size of the first block (the second has ``m − n1``).
    t_range : float
        Search interval ``ln d ∈ [−t_range, t_range]``.
    iters : int
        Golden-section iterations (interval shrinks by 0.618 each).

    Returns
    -------
    (ndarray, ndarray)
        The bound and the optimal ``d`` per matrix.
    """
    M = np.asarray(M, complex)
    single = M.ndim == 2
    if single:
        M = M[None]
    F = M.shape[0]
    a = np.full(F, -t_range)
    b = np.full(F, t_range)
    for _ in range(iters):
        c = b - _GOLD * (b - a)
        d = a + _GOLD * (b - a)
        left = _scaled_sigma(M, n1, c) < _scaled_sigma(M, n1, d)
        b = np.where(left, d, b)
        a = np.where(left, a, c)
    t = 0.5 * (a + b)
    ub = _scaled_sigma(M, n1, t)
    dval = np.exp(t)
    if single:
        return ub[0], dval[0]
    return ub, dval


def regularized_dscale(M: np.ndarray, n1: int, d_opt: np.ndarray, mu: np.ndarray,
                       rel: float = 0.01, iters: int = 50) -> np.ndarray:
    """Scaling closest to the identity among the near-optimal ones.

    For each matrix, the ``d`` with smallest ``|ln d|`` such that
    ``σ̄(D M D⁻¹) ≤ (1 + rel) μ̄``.  The near-optimal set is an interval in ``ln d``
    (log-convexity), found by bisection between ``ln d_opt`` and 0.  Where μ does not depend on
    ``d`` (e.g. at high frequency, where only the performance block matters) this keeps ``d``
    away from the extreme values that would let the next controller grow without bound in a
    channel μ ignores.
    """
    M = np.asarray(M, complex)
    t_opt = np.log(np.asarray(d_opt, float))
    target = (1 + rel) * np.asarray(mu, float)
    f0 = _scaled_sigma(M, n1, np.zeros_like(t_opt))
    ok0 = f0 <= target
    a = t_opt.copy()          # feasible end
    b = np.zeros_like(t_opt)  # infeasible end (unless ok0)
    for _ in range(iters):
        m = 0.5 * (a + b)
        fm = _scaled_sigma(M, n1, m) <= target
        a = np.where(fm, m, a)
        b = np.where(fm, b, m)
    return np.exp(np.where(ok0, 0.0, a))


def mu_lower_bound(M: np.ndarray, n1: int, d: float) -> float:
    """Rigorous lower bound ``ρ(M Δ₀)`` with ``Δ₀`` built from the scaled singular vectors.

    With ``M̃ = D M D⁻¹ = Σ σ_i u_i v_iᴴ``, ``Δ₀ = diag(v¹ u¹ᴴ/‖u¹‖‖v¹‖, v² u²ᴴ/‖u²‖‖v²‖)`` (blocks
    of the top singular vectors) has ``σ̄(Δ₀) = 1`` and lies in the block structure, so
    ``μ(M) ≥ ρ(M Δ₀)`` (``Δ₀`` commutes with ``D``).
    """
    M = np.asarray(M, complex)
    m = M.shape[0]
    D = np.diag(np.concatenate([np.full(n1, d), np.ones(m - n1)]))
    Mt = D @ M @ np.linalg.inv(D)
    U, s, Vh = np.linalg.svd(Mt)
    u, v = U[:, 0], Vh[0].conj()
    Delta = np.zeros((m, m), complex)
    for sl in (slice(0, n1), slice(n1, m)):
        nu_, nv_ = np.linalg.norm(u[sl]), np.linalg.norm(v[sl])
        if nu_ > 1e-300 and nv_ > 1e-300:
            Delta[sl, sl] = np.outer(v[sl], u[sl].conj()) / (nu_ * nv_)
    return float(np.max(np.abs(np.linalg.eigvals(M @ Delta))))


def mu_grid(sys: SS, n: int = 260, lo: float = 1e-5, hi: float = 1e8) -> np.ndarray:
    """Default μ frequency grid (rad/s, log spaced; for discrete systems up to Nyquist)."""
    if sys.dt is not None:      # discrete
        hi = min(hi, np.pi / sys.dt)
    return np.logspace(np.log10(lo), np.log10(hi), n)


def mu_frequency_sweep(N: SS, n1: int, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """μ upper bound and optimal ``d`` of the closed loop ``N`` on ``omega``."""
    return mu_upper_bound(N.freqresp(omega), n1)


@dataclass(frozen=True)
class DScaleFit:
    """A fitted D-scale ``d(s) = g ∏(s + z_i)/(s + p_i)`` (stable, minimum phase)."""

    gain: float
    zeros: tuple[float, ...]
    poles: tuple[float, ...]
    rms_log_error: float

    @property
    def order(self) -> int:
        """Number of poles."""
        return len(self.poles)

    def magnitude(self, omega: np.ndarray) -> np.ndarray:
        """``|d(jω)|``."""
        s = 1j * np.asarray(omega, float)
        val = np.full(s.shape, self.gain, complex)
        for z, p in zip(self.zeros, self.poles):
            val *= (s + z) / (s + p)
        return np.abs(val)

    def ss(self, inverse: bool = False) -> SS:
        """Realisation of ``d(s)`` (or ``d(s)⁻¹``) as a cascade of first-order sections."""
        zs, ps, g = (self.poles, self.zeros, 1.0 / self.gain) if inverse else \
            (self.zeros, self.poles, self.gain)
        sys = SS(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[g]])
        for z, p in zip(zs, ps):
            # (s + z)/(s + p) = 1 + (z − p)/(s + p)
            sec = SS([[-p]], [[1.0]], [[z - p]], [[1.0]])
            sys = series(sys, sec)
        return sys


def fit_dscale(omega: np.ndarray, d: np.ndarray, order: int,
               weight: np.ndarray | None = None, bounds=(1e-6, 1e8)) -> DScaleFit:
    """Least-squares fit of ``ln|d(jω)|`` by a stable minimum-phase rational function.

    Parameters
    ----------
    omega, d : ndarray
        Frequencies (rad/s) and target magnitudes (> 0).
    order : int
        Number of real pole/zero pairs (0 = constant).
    weight : ndarray, optional
        Nonnegative weights per frequency.
    bounds : (float, float)
        Range of the pole and zero locations (rad/s).

    Returns
    -------
    DScaleFit
    """
    omega = np.asarray(omega, float)
    ld = np.log(np.asarray(d, float))
    w = np.ones_like(omega) if weight is None else np.asarray(weight, float)
    sw = np.sqrt(w / w.sum())
    if order == 0:
        g = float(np.exp(np.sum(w * ld) / np.sum(w)))
        err = float(np.sqrt(np.sum(w * (ld - np.log(g)) ** 2) / np.sum(w)))
        return DScaleFit(g, (), (), err)
    lo, hi = np.log(bounds[0]), np.log(bounds[1])
    w2 = omega[:, None] ** 2

    # ln|d(jω)| = ln g + ½ Σ ln(ω² + z_i²) − ½ Σ ln(ω² + p_i²), parameters x = [ln g, ln z, ln p]
    def res(x):
        z2, p2 = np.exp(2 * x[1:order + 1]), np.exp(2 * x[order + 1:])
        val = x[0] + 0.5 * (np.log(w2 + z2).sum(1) - np.log(w2 + p2).sum(1))
        return sw * (val - ld)

    def jac(x):
        z2, p2 = np.exp(2 * x[1:order + 1]), np.exp(2 * x[order + 1:])
        J = np.empty((omega.size, 2 * order + 1))
        J[:, 0] = 1.0
        J[:, 1:order + 1] = z2 / (w2 + z2)
        J[:, order + 1:] = -p2 / (w2 + p2)
        return sw[:, None] * J

    best = None
    lw = np.log(omega)
    # initial guesses: corners spread over the frequency range where the fit weight is large
    wq = np.cumsum(w) / np.sum(w)
    starts = []
    for spread in ((0.15, 0.85),):
        qs = np.linspace(spread[0], spread[1], 2 * order)
        corners = np.interp(qs, wq, lw)
        starts.append(np.concatenate([[np.mean(ld)], corners[0::2], corners[1::2]]))
        starts.append(np.concatenate([[np.mean(ld)], corners[1::2], corners[0::2]]))
    lb = np.array([-60.0] + [lo] * 2 * order)
    ub = np.array([60.0] + [hi] * 2 * order)
    for x0 in starts:
        x0 = np.clip(x0, lb + 1e-9, ub - 1e-9)
        sol = so.least_squares(res, x0, jac=jac, bounds=(lb, ub), max_nfev=40 * (order + 1),
                               ftol=1e-7, xtol=1e-7, gtol=1e-9, x_scale="jac")
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None     # starts holds two initial guesses
    x = best.x
    err = float(np.sqrt(2 * best.cost))
    return DScaleFit(float(np.exp(x[0])), tuple(np.exp(x[1:order + 1])),
                     tuple(np.exp(x[order + 1:])), err)


def dscale_fit_weights(G: np.ndarray, n1: int, d: np.ndarray, mu: np.ndarray,
                       peak: float, spread: float = np.log(3.0)) -> np.ndarray:
    """Fit weights: large where μ is near its peak *and* sensitive to ``d``.

    The sensitivity is the relative rise of ``σ̄(D M D⁻¹)`` when ``d`` is multiplied or divided
    by ``e^spread``; where μ does not depend on ``d`` (one block inactive) the value of ``d``
    is irrelevant and the weight is small, so the fit is not forced to follow ``d → 0`` or
    ``d → ∞`` asymptotes that would make the scaled plant singular.
    """
    t = np.log(d)
    f0 = _scaled_sigma(G, n1, t)
    fp = _scaled_sigma(G, n1, t + spread)
    fm = _scaled_sigma(G, n1, t - spread)
    sens = np.maximum(fp + fm - 2 * f0, 0.0) / np.maximum(f0, 1e-300)
    sens = sens / max(sens.max(), 1e-300)
    return (0.01 + sens) * (mu / peak) ** 2


def _blockdiag_ss(systems: list[SS]) -> SS:
    A = _bd([s.A for s in systems])
    B = _bd([s.B for s in systems])
    C = _bd([s.C for s in systems])
    D = _bd([s.D for s in systems])
    return SS(A, B, C, D, systems[0].dt)


def _bd(mats):
    r = sum(m.shape[0] for m in mats)
    c = sum(m.shape[1] for m in mats)
    out = np.zeros((r, c))
    i = j = 0
    for m in mats:
        out[i:i + m.shape[0], j:j + m.shape[1]] = m
        i += m.shape[0]
        j += m.shape[1]
    return out


def scaled_plant(P: SS, fit: DScaleFit, n: int, nw2: int, nu: int, nz2: int,
                 ny: int) -> SS:
    """``P̂ = diag(d I_n, I, I) P diag(d⁻¹ I_n, I, I)`` (seed step 3).

    ``d`` scales the uncertainty channel (``z1``, ``w1``); the performance channel and ``y``,
    ``u`` are left unscaled.
    """
    dss, diss = fit.ss(False), fit.ss(True)

    def one(k):
        return SS(np.zeros((0, 0)), np.zeros((0, k)), np.zeros((k, 0)), np.eye(k))

    Din = _blockdiag_ss([diss] * n + [one(nw2 + nu)])
    Dout = _blockdiag_ss([dss] * n + [one(nz2 + ny)])
    return series(series(Din, P), Dout)


@dataclass
class DKIteration:
    """One D-K iteration: the H∞ level of the scaled problem and the μ peak of the result."""

    index: int
    gamma: float
    mu_peak: float
    mu_peak_frequency: float
    dscale_order: int
    dscale_fit_rms: float
    scaled_fit_peak: float
    controller_order: int
    accepted: bool
    seconds: float


@dataclass
class DKResult:
    """Result of :func:`dk_iteration` (``K`` = best accepted controller)."""

    K: SS
    iterations: list[DKIteration]
    best_index: int
    omega: np.ndarray
    mu: np.ndarray
    dscale: DScaleFit | None
    seconds: float = 0.0

    @property
    def peaks(self) -> list[float]:
        """μ peaks of the accepted iterations (non-increasing)."""
        return [it.mu_peak for it in self.iterations if it.accepted]

    @property
    def gammas(self) -> list[float]:
        """Scaled-problem H∞ levels of the accepted iterations."""
        return [it.gamma for it in self.iterations if it.accepted]


def dk_iteration(P: SS, n: int, nw2: int, nu: int, nz2: int, ny: int, *,
                 max_iter: int = 4, max_order: int = 4, rel_improvement: float = 5e-3,
                 omega: np.ndarray | None = None, fit_tolerance: float = 0.02,
                 margin: float = 1e-2, rtol: float = 1e-4,
                 dscale_rel: float = 0.01,
                 on_iteration: Callable[[DKIteration], None] | None = None) -> DKResult:
    """μ-synthesis by D-K iteration (seed 000 steps 1--6).

    Iteration 1 is the H∞ design with ``D = I`` (so its level equals the H∞ γ); each further
    iteration fits the pointwise optimal ``d(ω)`` of the current closed loop by the lowest order
    (0..``max_order``) whose scaled closed-loop peak is within ``fit_tolerance`` of the μ peak,
    re-synthesises on the scaled plant, and is accepted only if the μ peak does not increase.
    Stops after ``max_iter`` iterations, on rejection, or when the relative improvement is below
    ``rel_improvement``.  The pointwise scalings fitted are those closest to the identity within
    ``dscale_rel`` of the optimum (:func:`regularized_dscale`; 0 = the exact minimisers).
    ``on_iteration`` receives each iteration as it ends (progress; it changes nothing).
    """
    t0 = time.perf_counter()
    omega = mu_grid(P) if omega is None else np.asarray(omega, float)
    its: list[DKIteration] = []
    t1 = time.perf_counter()
    r = hinfsyn(P, ny, nu, rtol=rtol, margin=margin)
    K = r.K
    N = lft_lower(P, K, ny, nu)
    mu, dd = mu_frequency_sweep(N, n, omega)
    k = int(np.argmax(mu))
    its.append(DKIteration(1, r.gamma, float(mu[k]), float(omega[k]), 0, 0.0, r.gamma,
                           K.nx, True, time.perf_counter() - t1))
    if on_iteration is not None:
        on_iteration(its[-1])
    best: tuple[SS, np.ndarray, np.ndarray, DScaleFit | None, int] = (K, mu, dd, None, 0)
    fit_used = None
    for i in range(2, max_iter + 1):
        t1 = time.perf_counter()
        Kb, mub, ddb, _, _ = best
        peak = float(mub.max())
        Nb = lft_lower(P, Kb, ny, nu)
        G = Nb.freqresp(omega)
        if dscale_rel > 0:
            ddb = regularized_dscale(G, n, ddb, mub, rel=dscale_rel)
        wfit = dscale_fit_weights(G, n, ddb, mub, peak)
        chosen = None
        for order in range(0, max_order + 1):
            fit = fit_dscale(omega, ddb, order, weight=wfit)
            dm = fit.magnitude(omega)
            sfit = _scaled_sigma(G, n, np.log(dm))
            ratio = float(np.max(sfit / mub))
            sp = float(sfit.max())
            if chosen is None or ratio < chosen[2] * (1 - 1e-3):
                chosen = (fit, sp, ratio)
            if ratio <= 1 + fit_tolerance:
                chosen = (fit, sp, ratio)
                break
        # max_order >= 0: the loop ran and set ``chosen`` (a cast, so that a negative
        # max_order still fails here as before)
        fit, sp, _ = cast(tuple[DScaleFit, float, float], chosen)
        Ph = scaled_plant(P, fit, n, nw2, nu, nz2, ny)
        try:
            r = hinfsyn(Ph, ny, nu, rtol=rtol, margin=margin)
        except Exception:  # noqa: BLE001 - a failed scaled synthesis ends the iteration
            break
        Kn = r.K
        Nn = lft_lower(P, Kn, ny, nu)
        if not is_stable(Nn):
            break
        mun, ddn = mu_frequency_sweep(Nn, n, omega)
        kk = int(np.argmax(mun))
        acc = bool(mun[kk] <= peak)
        its.append(DKIteration(i, r.gamma, float(mun[kk]), float(omega[kk]), fit.order,
                               fit.rms_log_error, sp, Kn.nx, acc, time.perf_counter() - t1))
        if on_iteration is not None:
            on_iteration(its[-1])
        if not acc:
            break
        best = (Kn, mun, ddn, fit, i)
        fit_used = fit
        if peak - mun[kk] < rel_improvement * peak:
            break
    K, mu, _, _, bi = best
    return DKResult(K=K, iterations=its, best_index=bi if bi else 1, omega=omega, mu=mu,
                    dscale=fit_used, seconds=time.perf_counter() - t0)
