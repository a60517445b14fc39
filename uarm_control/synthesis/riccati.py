"""Algebraic Riccati equations through the Hamiltonian ``Ric(H)`` map (Zhou, Doyle, Glover 1996, §13).

``Ric(H)`` is the stabilising solution ``X`` of ``Aᵀ X + X A + X R X + Q = 0`` for the
Hamiltonian ``H = [[A, R], [−Q, −Aᵀ]]`` (``R``, ``Q`` symmetric, sign-indefinite allowed):
``H ∈ dom(Ric)`` iff ``H`` has no imaginary-axis eigenvalue and the stable invariant subspace
is complementary to ``[0; I]``.  The solution is computed from an ordered real Schur form.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..errors import UarmError

__all__ = ["RiccatiError", "RicResult", "ric", "care", "lyap", "riccati_residual"]


class RiccatiError(UarmError, np.linalg.LinAlgError):
    """The Hamiltonian is not in dom(Ric) (imaginary-axis eigenvalues or no graph subspace)."""


@dataclass(frozen=True)
class RicResult:
    """Result of :func:`ric`.

    Attributes
    ----------
    X : ndarray
        Stabilising solution (symmetrised).
    closed_loop_eigs : ndarray
        Eigenvalues of ``A + R X`` (the stable half of ``eig(H)``).
    min_real_distance : float
        ``min |Re λ(H)| / max(1, |λ|)``: distance of the spectrum from the imaginary axis.
    residual : float
        Relative residual ``‖Aᵀ X + X A + X R X + Q‖ / (1 + ‖X‖ ‖A‖ + ‖X‖² ‖R‖ + ‖Q‖)``.
    """

    X: np.ndarray
    closed_loop_eigs: np.ndarray
    min_real_distance: float
    residual: float


def riccati_residual(A, R, Q, X) -> float:
    """Relative residual of ``Aᵀ X + X A + X R X + Q = 0``."""
    res = A.T @ X + X @ A + X @ R @ X + Q
    nx = np.linalg.norm(X, 2)
    den = 1.0 + 2 * nx * np.linalg.norm(A, 2) + nx ** 2 * np.linalg.norm(R, 2) + \
        np.linalg.norm(Q, 2)
    return float(np.linalg.norm(res, 2) / den)


def ric(A, R, Q, imag_tol: float = 1e-9, cond_tol: float = 1e12,
        residual_tol: float = 1e-7) -> RicResult:
    """Stabilising solution of ``Aᵀ X + X A + X R X + Q = 0`` (``H = [[A, R], [−Q, −Aᵀ]]``).

    Parameters
    ----------
    A, R, Q : ndarray
        ``n × n``; ``R`` and ``Q`` symmetric.
    imag_tol : float
        Eigenvalues with ``|Re λ| ≤ imag_tol · max(1, |λ|)`` count as imaginary.
    cond_tol : float
        Largest accepted condition number of ``U11``.
    residual_tol : float
        Largest accepted relative residual.

    Raises
    ------
    RiccatiError
        If ``H ∉ dom(Ric)`` or the solution is numerically unreliable.
    """
    A = np.asarray(A, float)
    n = A.shape[0]
    R = 0.5 * (np.asarray(R, float) + np.asarray(R, float).T)
    Q = 0.5 * (np.asarray(Q, float) + np.asarray(Q, float).T)
    H = np.block([[A, R], [-Q, -A.T]])
    if not np.isfinite(H).all():
        raise RiccatiError("Hamiltonian has non-finite entries")
    T, U, sdim = sla.schur(H, output="real", sort="lhp")
    ev = np.linalg.eigvals(T)
    dist = float(np.min(np.abs(ev.real) / np.maximum(1.0, np.abs(ev))))
    if dist <= imag_tol or sdim != n:
        raise RiccatiError(f"Hamiltonian has eigenvalues on the imaginary axis "
                           f"(distance {dist:.2e}, {sdim} stable of {2 * n})")
    U11, U21 = U[:n, :n], U[n:, :n]
    c = np.linalg.cond(U11)
    if not np.isfinite(c) or c > cond_tol:
        raise RiccatiError(f"stable subspace is not a graph (cond(U11) = {c:.2e})")
    X = np.linalg.solve(U11.T, U21.T).T
    X = 0.5 * (X + X.T)
    res = riccati_residual(A, R, Q, X)
    if res > residual_tol:
        raise RiccatiError(f"Riccati residual too large ({res:.2e})")
    cl = np.linalg.eigvals(A + R @ X)
    return RicResult(X, cl, dist, res)


def care(A, B, Q, R, S=None, **kw) -> RicResult:
    """Stabilising solution of ``Aᵀ X + X A − (X B + S) R⁻¹ (Bᵀ X + Sᵀ) + Q = 0``.

    ``R`` only needs to be nonsingular (indefinite ``R`` arises in H∞ problems).
    """
    A, B = np.asarray(A, float), np.asarray(B, float)
    S = np.zeros_like(B) if S is None else np.asarray(S, float)
    Ri = np.linalg.inv(np.asarray(R, float))
    Ar = A - B @ Ri @ S.T
    return ric(Ar, -B @ Ri @ B.T, np.asarray(Q, float) - S @ Ri @ S.T, **kw)


def lyap(A, Q) -> np.ndarray:
    """Solution ``X`` of ``A X + X Aᵀ + Q = 0``."""
    X = sla.solve_continuous_lyapunov(np.asarray(A, float), -np.asarray(Q, float))
    return 0.5 * (X + X.T)
