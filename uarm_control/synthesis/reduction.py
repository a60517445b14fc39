"""Controller order reduction with a priori error bounds.

* :func:`hankel_singular_values` -- ``σ_i = sqrt(λ_i(W_c W_o))`` of a stable system.
* :func:`balanced_truncation` / :func:`balanced_residualization` -- square-root balancing
  (Laub et al. 1987); both satisfy ``‖G − G_r‖∞ ≤ 2 Σ_{i>r} σ_i`` (Glover 1984;
  Liu & Anderson 1989 for singular perturbation).
* :func:`modal_split` -- additive decomposition ``G = G_slow + G_fast`` by the modes with
  ``|λ| ≤ ω_c`` and ``|λ| > ω_c`` (ordered Schur form and a Sylvester equation).
* :func:`reduce_for_sampling` -- what the digital controllers use: the fast part (modes above the
  cut-off, not representable at the sampling rate) is replaced by its balanced
  singular-perturbation approximation of order 0, i.e. its DC gain, with bound
  ``2 Σ σ_i(G_fast)``; the slow part keeps every state whose Hankel singular value is above
  ``hsv_tol · σ_1`` (truncated states add ``2 Σ`` of theirs to the bound).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..errors import UarmError
from .lti import SS, is_stable, parallel
from .norms import hinf_norm

__all__ = ["hankel_singular_values", "balanced_truncation", "balanced_residualization",
           "modal_split", "reduce_for_sampling", "ReductionResult", "ReductionError"]


class ReductionError(UarmError, RuntimeError):
    """A reduction step is not applicable (e.g. an unstable mode above the cut-off)."""


def _gramians(G: SS) -> tuple[np.ndarray, np.ndarray]:
    if not is_stable(G):
        raise ReductionError("Gramians need a stable system")
    Wc = sla.solve_continuous_lyapunov(G.A, -G.B @ G.B.T)
    Wo = sla.solve_continuous_lyapunov(G.A.T, -G.C.T @ G.C)
    return 0.5 * (Wc + Wc.T), 0.5 * (Wo + Wo.T)


def hankel_singular_values(G: SS) -> np.ndarray:
    """Hankel singular values of a stable continuous-time system, descending."""
    if G.nx == 0:
        return np.zeros(0)
    Wc, Wo = _gramians(G)
    ev = np.linalg.eigvals(Wc @ Wo).real
    return np.sort(np.sqrt(np.maximum(ev, 0.0)))[::-1]


def _psd_factor(W: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(W)
    w = np.maximum(w, 0.0)
    return V * np.sqrt(w)


def _balance(G: SS) -> tuple[SS, np.ndarray]:
    """Square-root balanced realisation restricted to the nonzero Hankel singular values."""
    Wc, Wo = _gramians(G)
    R = _psd_factor(Wc)
    L = _psd_factor(Wo)
    U, s, Vh = np.linalg.svd(L.T @ R)
    keep = s > s[0] * 1e-14 if s.size and s[0] > 0 else np.zeros(0, bool)
    U, s, Vh = U[:, keep], s[keep], Vh[keep]
    Si = np.diag(1.0 / np.sqrt(s))
    T = R @ Vh.T @ Si          # x = T x_b
    Ti = Si @ U.T @ L.T        # x_b = Ti x
    return SS(Ti @ G.A @ T, Ti @ G.B, G.C @ T, G.D, G.dt), s


def balanced_truncation(G: SS, order: int) -> tuple[SS, np.ndarray, float]:
    """Balanced truncation to ``order`` states.

    Returns
    -------
    (SS, ndarray, float)
        Reduced system, Hankel singular values, bound ``2 Σ_{i > order} σ_i``.
    """
    Gb, s = _balance(G)
    r = min(order, Gb.nx)
    Gr = SS(Gb.A[:r, :r], Gb.B[:r], Gb.C[:, :r], Gb.D, G.dt)
    return Gr, s, float(2.0 * s[r:].sum())


def balanced_residualization(G: SS, order: int) -> tuple[SS, np.ndarray, float]:
    """Balanced singular-perturbation approximation (matches the DC gain).

    Returns
    -------
    (SS, ndarray, float)
        Reduced system, Hankel singular values, bound ``2 Σ_{i > order} σ_i``.
    """
    Gb, s = _balance(G)
    r = min(order, Gb.nx)
    A11, A12, A21, A22 = Gb.A[:r, :r], Gb.A[:r, r:], Gb.A[r:, :r], Gb.A[r:, r:]
    B1, B2 = Gb.B[:r], Gb.B[r:]
    C1, C2 = Gb.C[:, :r], Gb.C[:, r:]
    if Gb.nx - r == 0:
        return SS(A11, B1, C1, Gb.D, G.dt), s, 0.0
    X = np.linalg.solve(A22, np.hstack([A21, B2]))
    Ar = A11 - A12 @ X[:, :r]
    Br = B1 - A12 @ X[:, r:]
    Cr = C1 - C2 @ X[:, :r]
    Dr = Gb.D - C2 @ X[:, r:]
    return SS(Ar, Br, Cr, Dr, G.dt), s, float(2.0 * s[r:].sum())


def modal_split(G: SS, cutoff: float) -> tuple[SS, SS]:
    """``G = G_slow + G_fast``: modes with ``|λ| ≤ cutoff`` in ``G_slow`` (which keeps ``D``)."""
    n = G.nx
    if n == 0:
        return G, SS(np.zeros((0, 0)), np.zeros((0, G.ninputs)), np.zeros((G.noutputs, 0)),
                     np.zeros_like(G.D))
    T, Z, k = sla.schur(G.A, output="real", sort=lambda x, y=None: abs(complex(x, y or 0.0)
                                                                          if y is not None
                                                                          else x) <= cutoff)
    if k in (0, n):
        empty = SS(np.zeros((0, 0)), np.zeros((0, G.ninputs)), np.zeros((G.noutputs, 0)),
                   np.zeros_like(G.D))
        if k == n:
            return G, empty
        return SS(np.zeros((0, 0)), np.zeros((0, G.ninputs)), np.zeros((G.noutputs, 0)),
                  G.D), SS(G.A, G.B, G.C, np.zeros_like(G.D), G.dt)
    T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
    # T11 X - X T22 = -T12 decouples the blocks: [[I, X], [0, I]]^-1 T [[I, X], [0, I]]
    X = sla.solve_sylvester(T11, -T22, -T12)
    B = Z.T @ G.B
    C = G.C @ Z
    Bs = B[:k] - X @ B[k:]
    Cf = C[:, :k] @ X + C[:, k:]
    slow = SS(T11, Bs, C[:, :k], G.D, G.dt)
    fast = SS(T22, B[k:], Cf, np.zeros_like(G.D), G.dt)
    return slow, fast


@dataclass
class ReductionResult:
    """Result of :func:`reduce_for_sampling`.

    Attributes
    ----------
    K : SS
        Reduced controller.
    bound : float
        A priori bound on ``‖K − K_r‖∞``.
    error : float
        Computed ``‖K − K_r‖∞`` (``nan`` if ``K`` is unstable: then the error of the stable
        part that was reduced is reported).
    fast_hsv, slow_hsv : ndarray
        Hankel singular values of the residualised fast part and of the slow part.
    removed_fast : int
        Number of fast states replaced by their DC gain.
    truncated_slow : int
        Number of slow states removed by balanced truncation.
    cutoff : float
        Modal cut-off (rad/s).
    """

    K: SS
    bound: float
    error: float
    fast_hsv: np.ndarray
    slow_hsv: np.ndarray
    removed_fast: int
    truncated_slow: int
    cutoff: float


def reduce_for_sampling(K: SS, cutoff: float, hsv_tol: float = 1e-9) -> ReductionResult:
    """Remove controller modes faster than ``cutoff`` and negligible slow states.

    Parameters
    ----------
    K : SS
        Continuous-time controller.
    cutoff : float
        Modes with ``|λ| > cutoff`` (rad/s) are residualised (replaced by their DC gain).
    hsv_tol : float
        Slow states with Hankel singular value below ``hsv_tol · σ_1`` are truncated.

    Raises
    ------
    ReductionError
        If an unstable mode lies above the cut-off.
    """
    slow, fast = modal_split(K, cutoff)
    fast_hsv = np.zeros(0)
    bound = 0.0
    if fast.nx:
        if not is_stable(fast):
            raise ReductionError("controller has an unstable mode above the cut-off")
        fast_hsv = hankel_singular_values(fast)
        bound += 2.0 * float(fast_hsv.sum())
        Dfast = fast.D - fast.C @ np.linalg.solve(fast.A, fast.B)   # DC gain
    else:
        Dfast = np.zeros_like(K.D)
    slow_hsv = np.zeros(0)
    truncated = 0
    if slow.nx and is_stable(slow):
        slow_hsv = hankel_singular_values(slow)
        keep = int(np.sum(slow_hsv > hsv_tol * max(slow_hsv[0], 1e-300)))
        if keep < slow.nx:
            slow, _, b = balanced_truncation(slow, keep)
            bound += b
            truncated = len(slow_hsv) - keep
    Kr = SS(slow.A, slow.B, slow.C, slow.D + Dfast, K.dt)
    err = np.nan
    if is_stable(K) and is_stable(Kr):
        diff = parallel(K, SS(Kr.A, Kr.B, -Kr.C, -Kr.D, K.dt))
        err = hinf_norm(diff) if diff.nx else float(np.linalg.norm(diff.D, 2))
    return ReductionResult(K=Kr, bound=bound, error=float(err), fast_hsv=fast_hsv,
                           slow_hsv=slow_hsv, removed_fast=fast.nx, truncated_slow=truncated,
                           cutoff=float(cutoff))
