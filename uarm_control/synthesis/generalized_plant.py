"""Generalized plant P(s) of seed 000 (the 7-block-row matrix after eq. 25).

States ``x = [e, ė, x_WΔ, x_We]``, inputs ``[w1, w2, u]``, outputs ``[z1, z2, y]``, every block
``n``-dimensional, ``e = q_d − q``::

    ė      = ė
    ë      = −Kp e − Kv ė + w1 + u
    ẋ_WΔ   = A_WΔ x_WΔ + B_WΔ u
    ẋ_We   = A_We x_We + B_We (e + w2)
    z1     = C_WΔ x_WΔ + D_WΔ u          (= W_Δ u)
    z2     = C_We x_We + D_We (e + w2)   (= W_e y)
    y      = e + w2

Sign convention: ``u`` enters as ``ë = −Kp e − Kv ė + u`` and the measurement is ``y = e``
(plus ``w2``); the loop is ``u = K y`` (no minus sign).  With the computed-torque law
``τ' = q̈_d + Kv ė + Kp e + v`` the robust term is ``v = −u``.
"""
from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from .weights import (
    PhaseParameters,
    diagonal_weight_ss,
    performance_weight_ss,
    uncertainty_weight_ss,
)

__all__ = ["GeneralizedPlant", "build_generalized_plant", "error_dynamics"]


@dataclass(frozen=True)
class GeneralizedPlant:
    """A generalized plant with its partition ``w = [w1, w2]``, ``z = [z1, z2]``.

    Attributes
    ----------
    A, B, C, D : ndarray
        Realisation, ``B = [B1 B2]``, ``C = [C1; C2]``.
    nw1, nw2, nu, nz1, nz2, ny : int
        Partition sizes (``nw = nw1 + nw2`` columns of ``B1``, ``nu`` of ``B2``, ...).
    dt : float or None
        ``None`` for continuous time, the sampling period for discrete time.
    state_names : tuple of str
        Names of the states, for the design file.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    nw1: int
    nw2: int
    nu: int
    nz1: int
    nz2: int
    ny: int
    dt: float | None = None
    state_names: tuple[str, ...] = ()

    @property
    def nx(self) -> int:
        """State dimension."""
        return self.A.shape[0]

    @property
    def nw(self) -> int:
        """Number of exogenous inputs."""
        return self.nw1 + self.nw2

    @property
    def nz(self) -> int:
        """Number of regulated outputs."""
        return self.nz1 + self.nz2

    def blocks(self) -> dict[str, np.ndarray]:
        """``A, B1, B2, C1, C2, D11, D12, D21, D22`` of the partition (eq. 9 of seed 000)."""
        nw, nz = self.nw, self.nz
        return dict(A=self.A, B1=self.B[:, :nw], B2=self.B[:, nw:], C1=self.C[:nz],
                    C2=self.C[nz:], D11=self.D[:nz, :nw], D12=self.D[:nz, nw:],
                    D21=self.D[nz:, :nw], D22=self.D[nz:, nw:])

    def ss(self) -> control.StateSpace:
        """The plant as a ``control.StateSpace`` (``dt=0`` when continuous)."""
        return control.ss(self.A, self.B, self.C, self.D, 0 if self.dt is None else self.dt)

    def partition(self) -> dict[str, int]:
        """Partition sizes as a dictionary (design-file ``partition``)."""
        return dict(nw1=self.nw1, nw2=self.nw2, nu=self.nu, nz1=self.nz1, nz2=self.nz2,
                    ny=self.ny, nx=self.nx)


def error_dynamics(Kp, Kv) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 8 / 20--23 of seed 000: ``[ė; ë] = [[0, I], [−Kp, −Kv]] [e; ė] + [0; I] u``, ``y = e``."""
    Kp = np.diag(np.atleast_1d(np.asarray(Kp, float)))
    Kv = np.diag(np.atleast_1d(np.asarray(Kv, float)))
    n = Kp.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Kp, -Kv]])
    B = np.vstack([np.zeros((n, n)), np.eye(n)])
    C = np.hstack([np.eye(n), np.zeros((n, n))])
    return A, B, C, np.zeros((n, n))


def build_generalized_plant(params: PhaseParameters) -> GeneralizedPlant:
    """Assemble P(s) of seed 000 from ``Kp, Kv`` and the weights of ``params``.

    Parameters
    ----------
    params : PhaseParameters
        Phase data (Tables 2--4).

    Returns
    -------
    GeneralizedPlant
        8 block rows/columns exactly as printed after eq. 25 (``4n`` states, inputs
        ``[w1 (n), w2 (n), u (n)]``, outputs ``[z1 (n), z2 (n), y (n)]``).
    """
    n = params.n
    if len(params.Kv) != n:
        raise ValueError("Kp and Kv must have the same length")
    if min(params.Kp) <= 0 or min(params.Kv) <= 0:
        raise ValueError("Kp and Kv must be positive")
    Ad, Bd, Cd, Dd = diagonal_weight_ss(uncertainty_weight_ss(params.Mu, params.wbc,
                                                              params.eps1), n)
    Ae, Be, Ce, De = diagonal_weight_ss(performance_weight_ss(params.Ms, params.wb,
                                                              params.eps), n)
    I, Z = np.eye(n), np.zeros((n, n))
    Kp, Kv = np.diag(params.Kp), np.diag(params.Kv)
    A = np.block([[Z, I, Z, Z],
                  [-Kp, -Kv, Z, Z],
                  [Z, Z, Ad, Z],
                  [Be, Z, Z, Ae]])
    B = np.block([[Z, Z, Z],
                  [I, Z, I],
                  [Z, Z, Bd],
                  [Z, Be, Z]])
    C = np.block([[Z, Z, Cd, Z],
                  [De, Z, Z, Ce],
                  [I, Z, Z, Z]])
    D = np.block([[Z, Z, Dd],
                  [Z, De, Z],
                  [Z, I, Z]])
    names = ([f"e{i+1}" for i in range(n)] + [f"edot{i+1}" for i in range(n)]
             + [f"x_WDelta{i+1}" for i in range(n)] + [f"x_We{i+1}" for i in range(n)])
    return GeneralizedPlant(A, B, C, D, n, n, n, n, n, n, None, tuple(names))
