"""State coordinates in which the LMIs of seed 004 are numerically solvable.

With the seed's ``W_P`` (DC gain 3.75·10⁷, Hankel singular values up to 2.3·10⁷) every
Lyapunov certificate of problem (14) is ill conditioned: the blocks ``Y = 𝒫₁₁`` and
``X = (𝒫⁻¹)₁₁`` of the change of variables need ``λ_max(X Y) ≈ 10¹⁰`` (an invariant of the state
coordinates). A diagonal (``tb01id``) scaling leaves ``X`` and ``Y`` spread over ~15 decades and the
SDP solvers fail. Here the plant is put in the *contragredient* coordinates of a reference
design: ``x = T x̄`` with ``Tᵀ Y T = T⁻¹ X T⁻ᵀ = Σ`` diagonal (like a balanced realization, with
``X``, ``Y`` in place of the Gramians), so that ``X`` and ``Y`` each span only ``√λ(X Y)``.

The reference design is the central H∞ controller of :func:`..hinf.hinfsyn` for problem (14)
without (14d), computed on the plant with the joint block shifted by ``−ε I`` (the rigid-body
pole at 0 is not excited by ``w``, so the Riccati route needs the shift; assumptions F9); its
closed loop with the *unshifted* plant gives ``𝒫`` by the bounded-real Riccati equation. Only
the coordinates are taken from it: the LMI is solved on the true plant.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from ..hinf import hinfsyn
from ..lti import SS, lft_lower
from ..norms import hinf_norm

__all__ = ["shifted_plant", "bounded_real_lyapunov", "contragredient_coordinates"]

#: the shift ``ε`` of the joint's poles used only for the Riccati reference design
RICCATI_SHIFT: float = 1e-4


def shifted_plant(P: SS, n_joint: int, eps: float = RICCATI_SHIFT) -> SS:
    """``P`` with the first ``n_joint`` states' block ``A₁₁ − ε I`` (``s → s + ε`` for the joint)."""
    A = P.A.copy()
    A[:n_joint, :n_joint] -= eps * np.eye(n_joint)
    return SS(A, P.B, P.C, P.D)


def bounded_real_lyapunov(cl: SS, gamma: float) -> np.ndarray:
    """Stabilising solution ``𝒫`` of the bounded-real Riccati equation of ``cl`` at level ``γ``.

    ``𝒫`` satisfies (8) with equality on the boundary, in the normalisation of (8)
    (``−γ I`` blocks): ``Q = γ 𝒫`` solves ``AᵀQ + QA + CᵀC + (QB + CᵀD)(γ²I − DᵀD)⁻¹(·)ᵀ = 0``.

    Raises
    ------
    numpy.linalg.LinAlgError
        If the Hamiltonian has no stable invariant subspace of full rank.
    """
    A, B, C, D = cl.A, cl.B, cl.C, cl.D
    Ri = np.linalg.inv(gamma ** 2 * np.eye(B.shape[1]) - D.T @ D)
    Ab = A + B @ Ri @ D.T @ C
    H = np.block([[Ab, B @ Ri @ B.T], [-(C.T @ C + C.T @ D @ Ri @ D.T @ C), -Ab.T]])
    ev, V = sla.eig(H)
    n = A.shape[0]
    U = V[:, np.argsort(ev.real)[:n]]
    Q = np.real(U[n:] @ np.linalg.inv(U[:n]))
    return (Q + Q.T) / (2.0 * gamma)


def contragredient_coordinates(P: SS, n_joint: int, ny: int = 1, nu: int = 1
                               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(T, T⁻¹, Σ)`` with ``Tᵀ Y T = T⁻¹ X T⁻ᵀ = Σ`` for the reference design (module doc).

    Raises
    ------
    numpy.linalg.LinAlgError
        If no level gives positive definite ``X``, ``Y``.
    """
    ref = hinfsyn(shifted_plant(P, n_joint), ny, nu, check=False, margin=0.05)
    cl = lft_lower(P, ref.K, ny, nu)
    g_cl, nx = hinf_norm(cl), P.nx
    for factor in (1.07, 1.15, 1.3, 1.6, 2.0):
        try:
            Pm = bounded_real_lyapunov(cl, factor * g_cl)
            Y, X = Pm[:nx, :nx], np.linalg.inv(Pm)[:nx, :nx]
            Lx, Ly = np.linalg.cholesky(X), np.linalg.cholesky(Y)
            break
        except np.linalg.LinAlgError:
            continue
    else:
        raise np.linalg.LinAlgError("no level of the reference design gave X, Y > 0")
    U, s, Vt = np.linalg.svd(Ly.T @ Lx)
    T = Lx @ Vt.T @ np.diag(s ** -0.5)
    Ti = np.diag(s ** -0.5) @ U.T @ Ly.T
    return T, Ti, s
