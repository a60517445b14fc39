"""Data of the mixed H2/H∞ problem (seed 000, eqs. 13--17): ``MixedProblem`` and its two plants.

Plant ``ẋ = A x + B1 w + B2 u``, ``y = C2 x + D21 w``; H2 output ``z2 = E1 x + E2 u`` and H∞
output ``z∞ = E1 x + β E2 u`` (see :mod:`uarm_control.synthesis.mixed`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import UarmError
from ..lti import SS

__all__ = ["MixedSynthesisError", "MixedProblem", "mixed_plant_h2", "mixed_plant_hinf"]


class MixedSynthesisError(UarmError, RuntimeError):
    """The coupled Riccati equations have no admissible solution at the requested γ."""


@dataclass(frozen=True)
class MixedProblem:
    """Data of the mixed H2/H∞ problem.

    Attributes
    ----------
    A, B1, B2, C2, D21 : ndarray
        Plant (from the generalized plant: disturbance ``w``, control ``u``, measurement ``y``).
    E1, E2 : ndarray
        H2 output ``z2 = E1 x + E2 u`` (``E1ᵀ E2 = 0``, ``E2ᵀ E2 > 0``).
    beta : float
        H∞ output ``z∞ = E1 x + β E2 u`` (``R1∞ = R1``, ``R2∞ = β² R2``).
    """

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C2: np.ndarray
    D21: np.ndarray
    E1: np.ndarray
    E2: np.ndarray
    beta: float

    def __post_init__(self):
        n = self.A.shape[0]
        if self.E1.shape[1] != n:
            raise ValueError(f"E1 must have {n} columns, has {self.E1.shape[1]}")
        if self.E2.shape != (self.E1.shape[0], self.B2.shape[1]):
            raise ValueError(f"E2 must be {self.E1.shape[0]}x{self.B2.shape[1]}, "
                             f"is {self.E2.shape[0]}x{self.E2.shape[1]}")
        if np.linalg.eigvalsh(self.E2.T @ self.E2).min() <= 0:
            raise ValueError("R2 = E2' E2 must be positive definite")
        V2 = self.D21 @ self.D21.T
        if np.linalg.eigvalsh(V2).min() <= 0:
            raise ValueError("V2 = D21 D21' must be positive definite")

    @property
    def n(self) -> int:
        """Plant order."""
        return self.A.shape[0]

    def similarity(self, d: np.ndarray) -> MixedProblem:
        """Problem in coordinates ``x = diag(d) x_b``."""
        T, Ti = np.diag(d), np.diag(1.0 / d)
        return MixedProblem(Ti @ self.A @ T, Ti @ self.B1, Ti @ self.B2, self.C2 @ T,
                            self.D21, self.E1 @ T, self.E2, self.beta)


def mixed_plant_h2(pb: MixedProblem) -> SS:
    """Generalized plant of the H2 channel ``w → z2 = E1 x + E2 u`` (inputs ``[w, u]``, outputs ``[z2, y]``)."""
    nw, nu, nz = pb.B1.shape[1], pb.B2.shape[1], pb.E1.shape[0]
    return SS(pb.A, np.hstack([pb.B1, pb.B2]), np.vstack([pb.E1, pb.C2]),
              np.block([[np.zeros((nz, nw)), pb.E2], [pb.D21, np.zeros((pb.C2.shape[0], nu))]]))


def mixed_plant_hinf(pb: MixedProblem) -> SS:
    """Generalized plant of the H∞ channel ``w → z∞ = E1 x + β E2 u``."""
    P = mixed_plant_h2(pb)
    D = P.D.copy()
    nz, nw = pb.E1.shape[0], pb.B1.shape[1]
    D[:nz, nw:] = pb.beta * pb.E2
    return SS(P.A, P.B, P.C, D)

