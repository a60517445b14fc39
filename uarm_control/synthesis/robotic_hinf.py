"""The Chen–Lee–Feng design (seed 001, §3.2): an explicit global solution of the robotic H∞-control
problem.

Given the attenuation level γ (∞ allowed: Johansson's H2 design), the control weight ``R > 0`` and
the state weight factored as (eq. 47)

.. math:: Q = \\begin{bmatrix} Q_1^T Q_1 & Q_{12} \\\\ Q_{12}^T & Q_2^T Q_2 \\end{bmatrix} > 0,

the design algorithm (steps 1–3, Corollary 1) is

.. math:: R_1^T R_1 = (R^{-1} - \\gamma^{-2} I)^{-1}, \\qquad
          T_0 = \\begin{bmatrix} R_1^T Q_1 & R_1^T Q_2 \\\\ 0 & I \\end{bmatrix}, \\qquad
          K = \\tfrac12 (Q_1^T Q_2 + Q_2^T Q_1) - \\tfrac12 (Q_{12}^T + Q_{12})

(eqs. 52–54), valid when ``γ² I > R`` (56) and ``K > 0`` (55); then ``T_0`` and ``K`` solve the
algebraic equation (43)

.. math:: \\begin{bmatrix} 0 & K \\\\ K & 0 \\end{bmatrix} + Q
          - T_0^T B (R^{-1} - \\gamma^{-2} I) B^T T_0 = 0, \\qquad B = \\begin{bmatrix} I \\\\ 0 \\end{bmatrix},

whose residual is returned; the feedback is ``u* = −R⁻¹ Bᵀ T_0 x̃`` (eq. 58), ``x̃ = [q̃̇; q̃]``.
The law that applies it is :class:`uarm_control.laws.tracking.RoboticHinfLaw`. Pure numpy.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from .. import seed001
from ..contract import CHEN_HINF, SEED001
from ..errors import UarmError

__all__ = ["RoboticHinfError", "RoboticHinfDesign", "robotic_hinf_design", "weights_from_Q", "seed001_designs",
           "design_file_content", "load_design_case"]


class RoboticHinfError(UarmError, ValueError):
    """The weights or γ admit no design (the message says which condition fails)."""


@dataclass(frozen=True)
class RoboticHinfDesign:
    """A solution of eq. 43: ``T0``, ``K`` and how well they solve it.

    Attributes
    ----------
    gamma : float
        Attenuation level (``inf`` for the H2 design).
    R, Q : ndarray
        Control weight ``(n, n)`` and state weight ``(2n, 2n)``.
    R1 : ndarray
        Upper Cholesky factor of ``(R⁻¹ − γ⁻² I)⁻¹`` (eq. 52).
    T0 : ndarray
        ``(2n, 2n)``, eq. 53.
    K : ndarray
        ``(n, n)``, eq. 54.
    residual : float
        Largest absolute entry of the left-hand side of eq. 43.
    """

    gamma: float
    R: np.ndarray
    Q: np.ndarray
    R1: np.ndarray
    T0: np.ndarray
    K: np.ndarray
    residual: float

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.R.shape[0]

    @property
    def T11(self) -> np.ndarray:
        return self.T0[:self.n, :self.n]

    @property
    def T12(self) -> np.ndarray:
        return self.T0[:self.n, self.n:]

    @property
    def feedback_gain(self) -> np.ndarray:
        """``F`` of ``u* = F x̃``: ``−R⁻¹ Bᵀ T0`` (eq. 58), shape ``(n, 2n)``."""
        return -np.linalg.solve(self.R, self.T0[:self.n, :])

    def as_dict(self) -> dict:
        """JSON-ready (γ = ∞ as ``null``)."""
        return {"gamma": None if math.isinf(self.gamma) else self.gamma, "R": self.R.tolist(),
                "Q": self.Q.tolist(), "R1": self.R1.tolist(), "T0": self.T0.tolist(), "K": self.K.tolist(),
                "residual_eq43": self.residual}


def _symmetric_positive(name: str, M: np.ndarray) -> None:
    if M.ndim != 2 or M.shape[0] != M.shape[1] or not np.all(np.isfinite(M)):
        raise RoboticHinfError(f"{name} must be a finite square matrix, got shape {M.shape}")
    if not np.allclose(M, M.T, rtol=0.0, atol=1e-12 * max(1.0, np.abs(M).max())):
        raise RoboticHinfError(f"{name} must be symmetric")
    if np.linalg.eigvalsh(M).min() <= 0.0:
        raise RoboticHinfError(f"{name} must be positive definite (smallest eigenvalue "
                               f"{np.linalg.eigvalsh(M).min():.3g})")


def weights_from_Q(Q: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Q1, Q2, Q12)`` of eq. 47 for a symmetric positive definite ``Q``: the upper Cholesky
    factors of its diagonal blocks and its off-diagonal block.

    The factorization is not unique (``U Q1`` for any orthogonal ``U`` gives the same ``Q``); the
    design depends on it through ``T0`` and ``K``, so pass the factors to
    :func:`robotic_hinf_design` to choose them.
    """
    Q = np.asarray(Q, dtype=float)
    _symmetric_positive("Q", Q)
    if Q.shape[0] % 2:
        raise RoboticHinfError(f"Q must be 2n x 2n, got {Q.shape}")
    n = Q.shape[0] // 2
    return np.linalg.cholesky(Q[:n, :n]).T, np.linalg.cholesky(Q[n:, n:]).T, Q[:n, n:].copy()


def robotic_hinf_design(gamma: float, R: ArrayLike, *, Q: ArrayLike | None = None,
                        Q1: ArrayLike | None = None, Q2: ArrayLike | None = None,
                        Q12: ArrayLike | None = None, tolerance: float = 1e-9) -> RoboticHinfDesign:
    """Design steps 1–3 of seed 001 (Corollary 1).

    Parameters
    ----------
    gamma : float
        Desired attenuation level, ``> 0``; ``math.inf`` gives Johansson's H2 design (eq. 44).
    R : array_like
        Control weight, symmetric positive definite ``(n, n)``.
    Q : array_like, optional
        State weight ``(2n, 2n)``; its factors are taken by :func:`weights_from_Q`.
    Q1, Q2, Q12 : array_like, optional
        The factors of eq. 47 instead of ``Q`` (default, with neither: ``Q = I``).
    tolerance : float
        Largest admissible residual of eq. 43, relative to ``max(1, |Q|)``.

    Returns
    -------
    RoboticHinfDesign

    Raises
    ------
    RoboticHinfError
        ``γ² I > R`` (56) fails, ``K > 0`` (55) fails, ``Q`` or ``R`` is not symmetric positive
        definite, or the factors leave a residual of eq. 43 (``Q1ᵀQ2 − Q12`` must be symmetric
        for ``T0``, ``K`` of eqs. 53–54 to solve it).
    """
    R = np.atleast_2d(np.asarray(R, dtype=float))
    _symmetric_positive("R", R)
    n = R.shape[0]
    gamma = float(gamma)
    if not gamma > 0.0:
        raise RoboticHinfError(f"gamma must be > 0 (inf for the H2 design), got {gamma}")
    if Q is not None:
        if any(x is not None for x in (Q1, Q2, Q12)):
            raise RoboticHinfError("give Q or its factors Q1, Q2, Q12, not both")
        Q1, Q2, Q12 = weights_from_Q(Q)
    Q1 = np.eye(n) if Q1 is None else np.asarray(Q1, dtype=float)
    Q2 = np.eye(n) if Q2 is None else np.asarray(Q2, dtype=float)
    Q12 = np.zeros((n, n)) if Q12 is None else np.asarray(Q12, dtype=float)
    for name, M in (("Q1", Q1), ("Q2", Q2), ("Q12", Q12)):
        if M.shape != (n, n) or not np.all(np.isfinite(M)):
            raise RoboticHinfError(f"{name} must be a finite {n}x{n} matrix (R is {n}x{n}), got {M.shape}")
    Qfull = np.block([[Q1.T @ Q1, Q12], [Q12.T, Q2.T @ Q2]])
    _symmetric_positive("Q", Qfull)
    inverse_gamma2 = 0.0 if math.isinf(gamma) else 1.0 / gamma ** 2
    if np.linalg.eigvalsh(R).max() >= gamma ** 2:
        raise RoboticHinfError(f"gamma^2 I > R (eq. 56) fails: gamma^2 = {gamma ** 2:.6g}, "
                               f"largest eigenvalue of R = {np.linalg.eigvalsh(R).max():.6g}")
    X = np.linalg.inv(R) - inverse_gamma2 * np.eye(n)  # R^-1 - gamma^-2 I > 0 by (56)
    R1 = np.linalg.cholesky(np.linalg.inv(X)).T       # R1^T R1 = X^-1, eq. 52
    K = 0.5 * (Q1.T @ Q2 + Q2.T @ Q1) - 0.5 * (Q12.T + Q12)
    if np.linalg.eigvalsh(K).min() <= 0.0:
        raise RoboticHinfError(f"K = (Q1'Q2 + Q2'Q1)/2 - (Q12' + Q12)/2 must be positive definite (eq. 55); "
                               f"smallest eigenvalue {np.linalg.eigvalsh(K).min():.3g}")
    T0 = np.block([[R1.T @ Q1, R1.T @ Q2], [np.zeros((n, n)), np.eye(n)]])
    B = np.vstack([np.eye(n), np.zeros((n, n))])
    lhs = np.block([[np.zeros((n, n)), K], [K, np.zeros((n, n))]]) + Qfull - T0.T @ B @ X @ B.T @ T0
    residual = float(np.abs(lhs).max())
    if residual > tolerance * max(1.0, float(np.abs(Qfull).max())):
        raise RoboticHinfError(f"T0, K of eqs. 53-54 leave a residual {residual:.3g} in eq. 43: "
                               f"Q1'Q2 - Q12 must be symmetric")
    return RoboticHinfDesign(gamma, R, Qfull, R1, T0, K, residual)


# -- the design file of seed 001 -------------------------------------------------------------------------
#: ``format`` of every design file; ``seed`` tells seed 001's layout from seed 000's ``phases``.
DESIGN_FORMAT = "uarm_control-design"
DESIGN_FORMAT_VERSION = 1


def seed001_designs() -> dict[str, RoboticHinfDesign]:
    """The four cases of seed 001 (γ, R = r I₂, Q = I₄) and the Johansson reference (case 1's law)."""
    designs = {case: robotic_hinf_design(gamma, r * np.eye(2), Q=seed001.Q_DIAGONAL * np.eye(4))
               for case, gamma, r in seed001.CASES}
    designs[seed001.JOHANSSON_REFERENCE_CASE] = designs[seed001.CASES[0][0]]
    return designs


def design_file_content(designs: dict[str, RoboticHinfDesign]) -> dict:
    """The design file (JSON-ready): ``{format, format_version, seed, method, cases: {case: {gamma,
    R, Q, R1, T0, K, residual_eq43, printed_T0_diagonal}}, feedback}``."""
    cases = {}
    for case, design in designs.items():
        entry = design.as_dict()
        if case in seed001.PRINTED_T0_DIAGONAL:
            entry["printed_T0_diagonal"] = seed001.PRINTED_T0_DIAGONAL[case]
        cases[case] = entry
    return {"format": DESIGN_FORMAT, "format_version": DESIGN_FORMAT_VERSION, "seed": SEED001, "method": CHEN_HINF,
            "feedback": "u* = -R^-1 B' T0 x~, x~ = [qd - qd_r; q - q_r] (eq. 58); applied torque eq. 57 on the "
                        "nominal model", "cases": cases}


def load_design_case(path: str | Path, case: str) -> RoboticHinfDesign:
    """Case ``case`` of a seed-001 design file, re-derived from its γ, R, Q and checked against
    the stored ``T0`` (the file cannot carry a ``T0`` that does not solve eq. 43).

    Raises
    ------
    RoboticHinfError
        Unreadable file, another layout, a missing case, or stored matrices that differ from the
        design of the stored weights.
    """
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise RoboticHinfError(f"design file {path}: {error}") from None
    if not isinstance(data, dict) or data.get("format") != DESIGN_FORMAT or data.get("seed") != SEED001:
        raise RoboticHinfError(f"design file {path} is not a seed-001 design file (design --seed 001 --json PATH)")
    cases = data.get("cases", {})
    if case not in cases:
        raise RoboticHinfError(f"design file {path} has no case {case!r}; it has {sorted(cases)}")
    entry = cases[case]
    try:
        gamma = math.inf if entry["gamma"] is None else float(entry["gamma"])
        design = robotic_hinf_design(gamma, entry["R"], Q=entry["Q"])
        stored = np.asarray(entry["T0"], dtype=float)
    except (KeyError, TypeError, ValueError) as error:
        raise RoboticHinfError(f"design file {path}, case {case}: {error}") from None
    if stored.shape != design.T0.shape or not np.allclose(stored, design.T0, rtol=1e-9, atol=1e-12):
        raise RoboticHinfError(f"design file {path}, case {case}: its T0 is not the design of its gamma, R and Q")
    return design
