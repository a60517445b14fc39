"""Small state-space helpers: a plain ``(A, B, C, D, dt)`` container, balancing, LFTs.

The synthesis code works on explicit matrices (``numpy``) rather than on
``control.StateSpace`` objects, so that every formula is visible; ``to_control`` converts.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg as sla

if TYPE_CHECKING:
    import control
    from numpy.typing import ArrayLike

__all__ = ["SS", "ss_balance", "lft_lower", "is_stable", "poles", "to_control", "series",
           "parallel", "feedthrough_zeroed"]


@dataclass(frozen=True)
class SS:
    """A state-space system ``x' = A x + B u``, ``y = C x + D u`` (``dt=None``: continuous)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float | None = None

    if TYPE_CHECKING:
        # The constructor takes anything ``np.asarray`` accepts (``__post_init__`` converts it
        # to 2-D float arrays); the fields are arrays. Seen by mypy only: at run time the
        # dataclass generates ``__init__`` as before.
        def __init__(self, A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike,
                     dt: float | None = None) -> None: ...

    def __post_init__(self):
        for name in "ABCD":
            object.__setattr__(self, name, np.atleast_2d(np.asarray(getattr(self, name),
                                                                    dtype=float)))
        n = self.A.shape[0]
        if self.A.size == 0:
            n = 0
            object.__setattr__(self, "A", np.zeros((0, 0)))
            object.__setattr__(self, "B", np.zeros((0, self.D.shape[1])))
            object.__setattr__(self, "C", np.zeros((self.D.shape[0], 0)))
        if self.A.shape != (n, n) or self.B.shape[0] != n or self.C.shape[1] != n or \
                self.D.shape != (self.C.shape[0], self.B.shape[1]):
            raise ValueError(f"inconsistent state-space dimensions A{self.A.shape} "
                             f"B{self.B.shape} C{self.C.shape} D{self.D.shape}")

    @property
    def nx(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    @property
    def ninputs(self) -> int:
        """Number of inputs."""
        return self.B.shape[1]

    @property
    def noutputs(self) -> int:
        """Number of outputs."""
        return self.C.shape[0]

    @property
    def is_discrete(self) -> bool:
        """True for a discrete-time system."""
        return self.dt is not None

    def freqresp(self, omega: np.ndarray) -> np.ndarray:
        """Frequency response ``G(jω)`` (or ``G(e^{jωdt})``), shape ``(len(ω), p, m)``."""
        omega = np.atleast_1d(np.asarray(omega, float))
        s = np.exp(1j * omega * self.dt) if self.is_discrete else 1j * omega
        if self.nx == 0:
            return np.broadcast_to(self.D.astype(complex), (len(omega),) + self.D.shape).copy()
        # Hessenberg form makes the batched solves well conditioned and cheap.
        H, Q = sla.hessenberg(self.A, calc_q=True)
        Bq, Cq = Q.T @ self.B, self.C @ Q
        eye = np.eye(self.nx)
        M = s[:, None, None] * eye[None] - H[None]
        X = np.linalg.solve(M, np.broadcast_to(Bq.astype(complex), (len(s),) + Bq.shape))
        return Cq[None] @ X + self.D[None]

    def evaluate(self, s: complex) -> np.ndarray:
        """Transfer matrix at one complex point ``s`` (``z`` in discrete time)."""
        return self.C @ np.linalg.solve(s * np.eye(self.nx) - self.A, self.B) + self.D \
            if self.nx else self.D.astype(complex)

    def similarity(self, T: np.ndarray) -> SS:
        """Realisation in coordinates ``x' = T^{-1} x`` (``A' = T^{-1} A T``)."""
        Ti = np.linalg.inv(T)
        return SS(Ti @ self.A @ T, Ti @ self.B, self.C @ T, self.D, self.dt)

    def as_dict(self) -> dict:
        """JSON-ready ``{A, B, C, D[, dt]}`` with nested lists."""
        out = {k: getattr(self, k).tolist() for k in "ABCD"}
        if self.dt is not None:
            out["dt"] = float(self.dt)
        return out


def to_control(sys: SS) -> control.StateSpace:
    """Convert to ``control.StateSpace`` (``dt=0`` for continuous time)."""
    import control  # here, not at the top: python-control brings matplotlib (≈1.5 s), which the
    # nodes that read a design file through this module never need
    return control.ss(sys.A, sys.B, sys.C, sys.D, 0 if sys.dt is None else sys.dt)


def poles(sys: SS) -> np.ndarray:
    """Eigenvalues of ``A``."""
    return np.linalg.eigvals(sys.A) if sys.nx else np.zeros(0, complex)


def is_stable(sys: SS, margin: float = 0.0) -> bool:
    """Asymptotic stability (``Re λ < -margin`` or ``|λ| < 1 - margin``)."""
    p = poles(sys)
    if p.size == 0:
        return True
    if sys.is_discrete:
        return bool(np.max(np.abs(p)) < 1.0 - margin)
    return bool(np.max(p.real) < -margin)


def ss_balance(sys: SS) -> tuple[SS, np.ndarray]:
    """Diagonal similarity that balances ``[[A, B], [C, 0]]`` (SLICOT ``TB01ID``).

    Returns
    -------
    (SS, ndarray)
        Balanced system and the scaling vector ``d`` with ``A_b = D^{-1} A D``.
    """
    if sys.nx == 0:
        return sys, np.ones(0)
    from slycot import tb01id  # (as control in to_control)
    _, A, B, C, scale = tb01id(sys.nx, sys.ninputs, sys.noutputs, 10.0, sys.A.copy(),
                               sys.B.copy(), sys.C.copy(), job="A")
    return SS(A, B, C, sys.D, sys.dt), np.asarray(scale, float)


def lft_lower(P: SS, K: SS, ny: int, nu: int) -> SS:
    """Lower linear fractional transformation ``F_l(P, K)``.

    ``P`` has its last ``nu`` inputs as controls ``u`` and its last ``ny`` outputs as
    measurements ``y``; the loop is closed with ``u = K y``:
    ``F_l(P, K) = P11 + P12 K (I − P22 K)^{-1} P21``.
    The closed-loop state is ``[x_P, x_K]``.
    """
    if (P.dt is None) != (K.dt is None) or (P.dt is not None and K.dt is not None and
                                            not np.isclose(P.dt, K.dt)):
        raise ValueError("P and K must share the time domain")
    nw, nz = P.ninputs - nu, P.noutputs - ny
    if K.ninputs != ny or K.noutputs != nu:
        raise ValueError(f"K must be {nu}x{ny}, got {K.noutputs}x{K.ninputs}")
    A, B1, B2 = P.A, P.B[:, :nw], P.B[:, nw:]
    C1, C2 = P.C[:nz], P.C[nz:]
    D11, D12, D21, D22 = P.D[:nz, :nw], P.D[:nz, nw:], P.D[nz:, :nw], P.D[nz:, nw:]
    Ak, Bk, Ck, Dk = K.A, K.B, K.C, K.D
    Q = np.linalg.inv(np.eye(nu) - Dk @ D22)          # u = Q (Dk C2 x + Ck xk + Dk D21 w)
    Ru = Q @ np.hstack([Dk @ C2, Ck])
    Rw = Q @ Dk @ D21
    # y = C2 x + D21 w + D22 u
    Cy = np.hstack([C2, np.zeros((ny, K.nx))]) + D22 @ Ru
    Dy = D21 + D22 @ Rw
    top = np.hstack([A, np.zeros((P.nx, K.nx))]) + B2 @ Ru
    bottom = np.hstack([np.zeros((K.nx, P.nx)), Ak]) + Bk @ Cy
    Acl = np.vstack([top, bottom])
    Bcl = np.vstack([B1 + B2 @ Rw, Bk @ Dy])
    Ccl = np.hstack([C1, np.zeros((nz, K.nx))]) + D12 @ Ru
    Dcl = D11 + D12 @ Rw
    return SS(Acl, Bcl, Ccl, Dcl, P.dt)


def series(G1: SS, G2: SS) -> SS:
    """``G2 · G1`` (``G1`` first)."""
    A = np.block([[G1.A, np.zeros((G1.nx, G2.nx))], [G2.B @ G1.C, G2.A]])
    B = np.vstack([G1.B, G2.B @ G1.D])
    C = np.hstack([G2.D @ G1.C, G2.C])
    return SS(A, B, C, G2.D @ G1.D, G1.dt)


def parallel(G1: SS, G2: SS) -> SS:
    """``G1 + G2``."""
    A = np.block([[G1.A, np.zeros((G1.nx, G2.nx))], [np.zeros((G2.nx, G1.nx)), G2.A]])
    return SS(A, np.vstack([G1.B, G2.B]), np.hstack([G1.C, G2.C]), G1.D + G2.D, G1.dt)


def feedthrough_zeroed(sys: SS) -> SS:
    """The strictly proper part (``D := 0``)."""
    return SS(sys.A, sys.B, sys.C, np.zeros_like(sys.D), sys.dt)
