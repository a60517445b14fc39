"""System norms: H∞ (Hamiltonian bisection/level-set and dense grid) and H2.

``hinf_norm`` is the two-step level-set algorithm of Boyd--Balakrishnan and
Bruinsma--Steinbuch (1990): a lower bound from frequency evaluations is raised until the
Hamiltonian of level ``(1 + tol) γ`` has no imaginary-axis eigenvalues.  Discrete-time systems
are mapped to continuous time by the norm-preserving bilinear map ``z = (1 + s)/(1 − s)``.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from ..errors import UarmError
from .lti import SS, is_stable, ss_balance

__all__ = ["hinf_norm", "hinf_norm_grid", "h2_norm", "sigma_max", "default_grid",
           "discrete_to_continuous_unit", "NormError"]


class NormError(UarmError, RuntimeError):
    """A norm is infinite or undefined (unstable system, improper H2 request...)."""


def default_grid(sys: SS, n: int = 4000, lo: float | None = None,
                 hi: float | None = None) -> np.ndarray:
    """Logarithmic frequency grid covering every mode of ``sys`` (rad/s).

    For discrete-time systems the grid stops at the Nyquist frequency ``π/dt``.
    """
    p = np.abs(np.linalg.eigvals(sys.A)) if sys.nx else np.array([1.0])
    if sys.is_discrete:
        p = np.abs(np.log(np.maximum(np.abs(np.linalg.eigvals(sys.A)), 1e-300)
                          + 0j)) / sys.dt if sys.nx else np.array([1.0])
    p = p[np.isfinite(p) & (p > 0)]
    if p.size == 0:
        p = np.array([1.0])
    lo = lo if lo is not None else min(1e-5, p.min() / 100)
    if sys.dt is not None:      # discrete
        nyq = np.pi / sys.dt
        hi = nyq if hi is None else min(hi, nyq)
        lo = min(lo, hi / 10)
        return np.concatenate([[0.0], np.logspace(np.log10(lo), np.log10(hi), n)])
    hi = hi if hi is not None else max(1e3, p.max() * 100)
    return np.concatenate([[0.0], np.logspace(np.log10(lo), np.log10(hi), n)])


def sigma_max(sys: SS, omega: np.ndarray) -> np.ndarray:
    """Largest singular value of the frequency response on ``omega``."""
    G = sys.freqresp(omega)
    return np.linalg.norm(G, ord=2, axis=(1, 2))


def hinf_norm_grid(sys: SS, omega: np.ndarray | None = None) -> tuple[float, float]:
    """Peak of ``σ̄(G)`` on a dense grid (no refinement).

    Returns
    -------
    (float, float)
        Peak value and the grid frequency where it occurs.
    """
    omega = default_grid(sys) if omega is None else np.asarray(omega, float)
    s = sigma_max(sys, omega)
    k = int(np.argmax(s))
    return float(s[k]), float(omega[k])


def discrete_to_continuous_unit(sys: SS) -> SS:
    """Bilinear map ``z = (1 + s)/(1 − s)`` (unit-frequency Tustin), norm and stability preserving."""
    n = sys.nx
    if n == 0:
        return SS(sys.A, sys.B, sys.C, sys.D, None)
    E = np.eye(n) + sys.A
    if np.linalg.cond(E) > 1e14:
        raise NormError("discrete system has a pole at z = -1")
    Ei = np.linalg.inv(E)
    A = Ei @ (sys.A - np.eye(n))
    B = np.sqrt(2.0) * Ei @ sys.B
    C = np.sqrt(2.0) * sys.C @ Ei
    D = sys.D - sys.C @ Ei @ sys.B
    return SS(A, B, C, D, None)


def _grid_refined_discrete(sys: SS, n: int = 20000) -> tuple[float, float]:
    """Fallback for a discrete system with a pole at ``z ≈ −1``: dense grid + golden section."""
    assert sys.dt is not None   # only called by hinf_norm for a discrete system
    nyq = np.pi / sys.dt
    w = np.concatenate([[0.0], np.logspace(np.log10(nyq) - 8, np.log10(nyq), n), [nyq]])
    s = sigma_max(sys, w)
    k = int(np.argmax(s))
    a, b = w[max(k - 1, 0)], w[min(k + 1, len(w) - 1)]
    g = (np.sqrt(5) - 1) / 2
    for _ in range(80):
        c, d = b - g * (b - a), a + g * (b - a)
        sc, sd = sigma_max(sys, np.array([c, d]))
        if sc > sd:
            b = d
        else:
            a = c
    wm = 0.5 * (a + b)
    sm = float(sigma_max(sys, np.array([wm]))[0])
    return (sm, wm) if sm >= s[k] else (float(s[k]), float(w[k]))


def _imag_axis_frequencies(sys: SS, gamma: float) -> np.ndarray:
    """Frequencies where ``σ(G(jω)) = γ`` for some singular value (Hamiltonian eigenvalues)."""
    A, B, C, D = sys.A, sys.B, sys.C, sys.D
    p, m = D.shape
    R = D.T @ D - gamma ** 2 * np.eye(m)
    S = D @ D.T - gamma ** 2 * np.eye(p)
    Ri = np.linalg.inv(R)
    Si = np.linalg.inv(S)
    H = np.block([[A - B @ Ri @ D.T @ C, -gamma * B @ Ri @ B.T],
                  [gamma * C.T @ Si @ C, -(A - B @ Ri @ D.T @ C).T]])
    ev = np.linalg.eigvals(H)
    scale = np.maximum(1.0, np.abs(ev))
    tol = 1e-8
    im = ev[(np.abs(ev.real) < tol * scale) & (ev.imag >= 0)].imag
    return np.sort(im)


def hinf_norm(sys: SS, rtol: float = 1e-7, max_iter: int = 60,
              return_frequency: bool = False):
    """H∞ norm of a stable system (continuous or discrete).

    Parameters
    ----------
    sys : SS
        Stable system.
    rtol : float
        Relative accuracy of the returned value (a lower bound within ``rtol``).
    max_iter : int
        Bound on the level-set iterations (never loops forever).
    return_frequency : bool
        Also return the peak frequency (rad/s; for discrete systems in ``[0, π/dt]``).

    Raises
    ------
    NormError
        If the system is unstable.
    """
    if not is_stable(sys):
        raise NormError("H-infinity norm of an unstable system is infinite")
    dt = sys.dt
    if sys.is_discrete:
        try:
            csys = discrete_to_continuous_unit(sys)
        except NormError:
            val, wg = _grid_refined_discrete(sys)
            return (val, wg) if return_frequency else val
    else:
        csys = sys
    if csys.nx == 0:
        val = float(np.linalg.norm(csys.D, 2))
        return (val, 0.0) if return_frequency else val
    csys, _ = ss_balance(csys)
    ev = np.linalg.eigvals(csys.A)
    cand = np.concatenate([[0.0], np.abs(ev), np.abs(ev.imag[ev.imag > 0])])
    cand = np.unique(np.concatenate([cand, np.logspace(-6, 8, 60) * max(1.0, 1.0)]))
    if not np.isfinite(cand).all():
        cand = cand[np.isfinite(cand)]
    s = sigma_max(csys, cand)
    k = int(np.argmax(s))
    glb, wpk = float(s[k]), float(cand[k])
    dinf = float(np.linalg.norm(csys.D, 2))
    if dinf > glb:
        glb, wpk = dinf, np.inf
    if glb == 0.0:
        return (0.0, 0.0) if return_frequency else 0.0
    for _ in range(max_iter):
        gam = (1.0 + 2.0 * rtol) * glb
        w = _imag_axis_frequencies(csys, gam)
        if w.size == 0:
            break
        mids = np.concatenate([w, 0.5 * (w[:-1] + w[1:])]) if w.size > 1 else w
        s = sigma_max(csys, mids)
        k = int(np.argmax(s))
        if s[k] <= glb:
            break
        glb, wpk = float(s[k]), float(mids[k])
    if dt is not None and np.isfinite(wpk):     # discrete
        wpk = 2.0 * np.arctan(wpk) / dt
    elif dt is not None:
        wpk = np.pi / dt
    return (glb, wpk) if return_frequency else glb


def h2_norm(sys: SS, strictly_proper_part: bool = True) -> float:
    """H2 norm.

    Continuous time: ``‖G‖₂² = tr(C W Cᵀ)``, ``A W + W Aᵀ + B Bᵀ = 0``; with a nonzero ``D`` the
    norm is infinite, so by default the strictly proper part ``G − G(∞)`` is measured.
    Discrete time: ``‖G‖₂² = tr(C W Cᵀ) [+ tr(D Dᵀ)]``, ``W = A W Aᵀ + B Bᵀ``; the default
    (strictly proper part) leaves out the ``k = 0`` term ``tr(D Dᵀ)``.

    Raises
    ------
    NormError
        Unstable system, or continuous ``D ≠ 0`` with ``strictly_proper_part=False``.
    """
    if not is_stable(sys):
        raise NormError("H2 norm of an unstable system is infinite")
    if not sys.is_discrete and not strictly_proper_part and np.any(sys.D != 0):
        raise NormError("continuous-time system with D != 0 has infinite H2 norm")
    if sys.nx == 0:
        return 0.0 if (strictly_proper_part or not sys.is_discrete) else \
            float(np.linalg.norm(sys.D, "fro"))
    bsys, _ = ss_balance(sys)
    if sys.is_discrete:
        W = sla.solve_discrete_lyapunov(bsys.A, bsys.B @ bsys.B.T)
        val = np.trace(bsys.C @ W @ bsys.C.T)
        if not strictly_proper_part:
            val += np.trace(bsys.D @ bsys.D.T)
    else:
        W = sla.solve_continuous_lyapunov(bsys.A, -bsys.B @ bsys.B.T)
        val = np.trace(bsys.C @ W @ bsys.C.T)
    return float(np.sqrt(max(val, 0.0)))
