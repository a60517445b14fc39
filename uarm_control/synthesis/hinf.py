"""H∞ synthesis: γ-bisection and the central controller (Glover--Doyle 1988 general formulas).

The plant is first normalised (Safonov, Limebeer and Chiang 1989): orthogonal changes of
``w`` and ``z`` and invertible changes of ``u`` and ``y`` bring it to ``D12 = [0; I]``,
``D21 = [0, I]`` without changing the closed-loop norm.  For a level ``γ`` the controller exists
iff (Zhou, Doyle, Glover 1996, ch. 17, general case)

1. ``γ > max(σ̄[D1111, D1112], σ̄[D1111ᵀ, D1121ᵀ])``,
2. ``H∞ ∈ dom(Ric)`` and ``X∞ = Ric(H∞) ≥ 0``,
3. ``J∞ ∈ dom(Ric)`` and ``Y∞ = Ric(J∞) ≥ 0``,
4. ``ρ(X∞ Y∞) < γ²``,

and the central controller is ``M∞`` of eq. 12 of seed 000 with ``Q = 0``.  Everything is
plain dense linear algebra with bounded iteration counts, so a design cannot hang; an
ill-posed plant is rejected up front by :func:`check_hinf_assumptions` with a clear message.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import cast

import numpy as np
import scipy.linalg as sla
from slycot import ab08nd

from ..errors import UarmError
from .lti import SS, ss_balance
from .riccati import RiccatiError, ric

__all__ = ["IllPosedPlantError", "HinfResult", "NormalizedPlant", "check_hinf_assumptions",
           "normalize_plant", "hinf_feasible", "hinf_optimal_gamma", "hinf_central",
           "hinfsyn", "invariant_zeros"]


class IllPosedPlantError(UarmError, ValueError):
    """The generalized plant violates an assumption of the Riccati-based H2/H∞ theory."""


def invariant_zeros(A, B, C, D) -> np.ndarray:
    """Invariant zeros of ``[[A − sI, B], [C, D]]`` (SLICOT ``AB08ND``, any shape)."""
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    out = ab08nd(n, m, p, A.copy(), B.copy(), C.copy(), D.copy())
    nu, Af, Bf = out[0], out[8], out[9]
    if nu == 0:
        return np.zeros(0, complex)
    ev = sla.eigvals(Af[:nu, :nu], Bf[:nu, :nu])
    return ev[np.isfinite(ev)]


def _pbh_uncontrollable(A, B, tol) -> list[complex]:
    bad = []
    for lam in np.linalg.eigvals(A):
        if lam.real >= -tol * max(1.0, abs(lam)):
            M = np.hstack([A - lam * np.eye(A.shape[0]), B])
            s = np.linalg.svd(M, compute_uv=False)
            if s[-1] <= 1e-10 * max(1.0, s[0]):
                bad.append(lam)
    return bad


def check_hinf_assumptions(P: SS, ny: int, nu: int, *, tol: float = 1e-9) -> None:
    """Check the standard assumptions (A1)--(A4) of the H2/H∞ output-feedback problem.

    (A1) ``(A, B2)`` stabilisable and ``(C2, A)`` detectable; (A2) ``D12`` full column rank and
    ``D21`` full row rank; (A3)/(A4) no invariant zero of ``(A, B2, C1, D12)`` or of
    ``(A, B1, C2, D21)`` on the imaginary axis (unit circle in discrete time is not handled
    here: discrete plants are synthesised through the bilinear map).

    Raises
    ------
    IllPosedPlantError
        Naming the violated assumption.
    """
    if P.is_discrete:
        raise IllPosedPlantError("check_hinf_assumptions expects a continuous-time plant")
    nw, nz = P.ninputs - nu, P.noutputs - ny
    if nu <= 0 or ny <= 0 or nw <= 0 or nz <= 0:
        raise IllPosedPlantError(f"bad partition: nw={nw}, nu={nu}, nz={nz}, ny={ny}")
    A, B1, B2 = P.A, P.B[:, :nw], P.B[:, nw:]
    C1, C2 = P.C[:nz], P.C[nz:]
    D12, D21 = P.D[:nz, nw:], P.D[nz:, :nw]
    for name, M, axis in (("D12", D12, "column"), ("D21", D21, "row")):
        s = np.linalg.svd(M, compute_uv=False)
        k = M.shape[1] if axis == "column" else M.shape[0]
        # a float either way (np.float64 subclasses float); mypy's max() of float and
        # np.floating infers a comparison protocol
        scale = cast(float, max(1.0, np.linalg.norm(np.hstack([C1, D12]) if name == "D12"
                                                    else np.vstack([B1, D21]), 2)))
        # numerically zero, or rank deficient relative to its own size
        if s.size < k or s[k - 1] <= 1e-13 * scale or s[k - 1] <= tol * s[0]:
            smin = 0.0 if s.size < k else s[k - 1]
            raise IllPosedPlantError(
                f"{name} is not full {axis} rank (sigma_min = {smin:.3e}); the problem is "
                f"singular: add a {'control' if name == 'D12' else 'measurement-noise'} "
                f"weight with a direct feedthrough")
    bad = _pbh_uncontrollable(A, B2, tol)
    if bad:
        raise IllPosedPlantError(f"(A, B2) is not stabilisable: uncontrollable modes {bad}")
    bad = _pbh_uncontrollable(A.T, C2.T, tol)
    if bad:
        raise IllPosedPlantError(f"(C2, A) is not detectable: unobservable modes {bad}")
    for name, zs in (("(A, B2, C1, D12)", invariant_zeros(A, B2, C1, D12)),
                     ("(A, B1, C2, D21)", invariant_zeros(A, B1, C2, D21))):
        on_axis = zs[np.abs(zs.real) <= 1e-7 * np.maximum(1.0, np.abs(zs))]
        if on_axis.size:
            raise IllPosedPlantError(
                f"{name} has invariant zeros on the imaginary axis {on_axis}: the jω-axis "
                f"rank condition fails (a weight with a pole/zero on the axis, e.g. a pure "
                f"integrator, must be moved slightly into the left half-plane)")


@dataclass(frozen=True)
class NormalizedPlant:
    """Plant with ``D12 = [0; I]``, ``D21 = [0, I]`` and the maps back to the original.

    ``z̃ = Uᵀ z``, ``w = V w̃``, ``ũ = Ru u``, ``ỹ = Ry⁻¹ y`` (``Ry = R21ᵀ``); the original
    controller is ``K = Ru⁻¹ K̃ Ry⁻¹`` (applied after removing ``D22``).
    """

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D11: np.ndarray
    D22: np.ndarray
    Ru: np.ndarray
    Ry: np.ndarray
    T: np.ndarray  # state scaling: x_original = T x_balanced

    @property
    def dims(self) -> tuple[int, int, int, int, int]:
        """``(n, m1, m2, p1, p2)``."""
        return (self.A.shape[0], self.B1.shape[1], self.B2.shape[1], self.C1.shape[0],
                self.C2.shape[0])


def normalize_plant(P: SS, ny: int, nu: int, balance: bool = True) -> NormalizedPlant:
    """Normalise ``D12``, ``D21``, then balance the state (see :class:`NormalizedPlant`).

    Balancing (SLICOT ``TB01ID``) is applied *after* the input/output normalisation, because
    the change ``ũ = R12 u`` can rescale ``B2`` by orders of magnitude (D-scaled plants).
    """
    nw, nz = P.ninputs - nu, P.noutputs - ny
    A, B1, B2 = P.A, P.B[:, :nw], P.B[:, nw:]
    C1, C2 = P.C[:nz], P.C[nz:]
    D11, D12, D21, D22 = P.D[:nz, :nw], P.D[:nz, nw:], P.D[nz:, :nw], P.D[nz:, nw:]
    Qf, Rf = np.linalg.qr(D12, mode="complete")
    R12 = Rf[:nu, :nu]
    U = np.hstack([Qf[:, nu:], Qf[:, :nu]])
    Qg, Rg = np.linalg.qr(D21.T, mode="complete")
    R21 = Rg[:ny, :ny]
    V = np.hstack([Qg[:, ny:], Qg[:, :ny]])
    R12i = np.linalg.inv(R12)
    Ryi = np.linalg.inv(R21.T)
    B1n, B2n, C1n, C2n = B1 @ V, B2 @ R12i, U.T @ C1, Ryi @ C2
    T = np.eye(P.nx)
    if balance and P.nx:
        Sb, d = ss_balance(SS(A, np.hstack([B1n, B2n]), np.vstack([C1n, C2n]),
                              np.zeros((nz + ny, nw + nu))))
        A = Sb.A
        B1n, B2n = Sb.B[:, :nw], Sb.B[:, nw:]
        C1n, C2n = Sb.C[:nz], Sb.C[nz:]
        T = np.diag(d)
    return NormalizedPlant(A=A, B1=B1n, B2=B2n, C1=C1n, C2=C2n,
                           D11=U.T @ D11 @ V, D22=Ryi @ D22 @ R12i, Ru=R12, Ry=R21.T, T=T)


@dataclass
class _Level:
    ok: bool
    reason: str
    X: np.ndarray | None = None
    Y: np.ndarray | None = None
    F: np.ndarray | None = None
    L: np.ndarray | None = None


def _d11_bound(N: NormalizedPlant) -> float:
    n, m1, m2, p1, p2 = N.dims
    D = N.D11
    D1111, D1112 = D[:p1 - m2, :m1 - p2], D[:p1 - m2, m1 - p2:]
    D1121 = D[p1 - m2:, :m1 - p2]
    a = np.linalg.norm(np.hstack([D1111, D1112]), 2) if p1 > m2 else 0.0
    b = np.linalg.norm(np.vstack([D1111, D1121]), 2) if m1 > p2 else 0.0
    return float(max(a, b))


def _level(N: NormalizedPlant, gamma: float, psd_tol: float = 1e-8) -> _Level:
    """Riccati conditions 1--4 at level ``gamma``."""
    n, m1, m2, p1, p2 = N.dims
    if gamma <= _d11_bound(N) * (1 + 1e-12):
        return _Level(False, "gamma below the D11 bound")
    A, B1, B2, C1, C2, D11 = N.A, N.B1, N.B2, N.C1, N.C2, N.D11
    B = np.hstack([B1, B2])
    C = np.vstack([C1, C2])
    D1d = np.hstack([D11, np.vstack([np.zeros((p1 - m2, m2)), np.eye(m2)])])
    Dd1 = np.vstack([D11, np.hstack([np.zeros((p2, m1 - p2)), np.eye(p2)])])
    Rm = D1d.T @ D1d - sla.block_diag(gamma ** 2 * np.eye(m1), np.zeros((m2, m2)))
    Rt = Dd1 @ Dd1.T - sla.block_diag(gamma ** 2 * np.eye(p1), np.zeros((p2, p2)))
    try:
        Rmi, Rti = np.linalg.inv(Rm), np.linalg.inv(Rt)
    except np.linalg.LinAlgError:
        return _Level(False, "R or R~ singular")
    # X: (A - B Rm^-1 D1d' C1)' X + X (...) - X B Rm^-1 B' X + C1'(I - D1d Rm^-1 D1d') C1 = 0
    Ax = A - B @ Rmi @ D1d.T @ C1
    try:
        rx = ric(Ax, -B @ Rmi @ B.T, C1.T @ (np.eye(p1) - D1d @ Rmi @ D1d.T) @ C1)
    except RiccatiError as exc:
        return _Level(False, f"X: {exc}")
    Ay = A - B1 @ Dd1.T @ Rti @ C
    try:
        ry = ric(Ay.T, -C.T @ Rti @ C, B1 @ (np.eye(m1) - Dd1.T @ Rti @ Dd1) @ B1.T)
    except RiccatiError as exc:
        return _Level(False, f"Y: {exc}")
    X, Y = rx.X, ry.X
    sx, sy = np.linalg.eigvalsh(X), np.linalg.eigvalsh(Y)
    if sx.min() < -psd_tol * max(1.0, sx.max()):
        return _Level(False, f"X not PSD (min eig {sx.min():.2e})")
    if sy.min() < -psd_tol * max(1.0, sy.max()):
        return _Level(False, f"Y not PSD (min eig {sy.min():.2e})")
    rho = float(np.max(np.abs(np.linalg.eigvals(X @ Y))))
    if rho >= gamma ** 2 * (1 - 1e-9):
        return _Level(False, f"rho(XY) = {rho:.4g} >= gamma^2 = {gamma ** 2:.4g}")
    F = -Rmi @ (D1d.T @ C1 + B.T @ X)
    L = -(B1 @ Dd1.T + Y @ C.T) @ Rti
    return _Level(True, "ok", X, Y, F, L)


def hinf_feasible(N: NormalizedPlant, gamma: float) -> tuple[bool, str]:
    """Whether a controller with ``‖F_l(P, K)‖∞ < γ`` exists (conditions 1--4)."""
    lv = _level(N, gamma)
    return lv.ok, lv.reason


def _central_from_level(N: NormalizedPlant, gamma: float, lv: _Level) -> SS:
    """Central controller of the normalised plant (seed 000 eq. 12 with ``Q = 0``)."""
    n, m1, m2, p1, p2 = N.dims
    A, B1, B2, C2, D11 = N.A, N.B1, N.B2, N.C2, N.D11
    B = np.hstack([B1, B2])
    X, Y, F, L = lv.X, lv.Y, lv.F, lv.L
    # callers pass an admissible level (lv.ok), for which _level sets all four
    assert X is not None and Y is not None and F is not None and L is not None
    a, b = p1 - m2, m1 - p2
    D1111, D1112 = D11[:a, :b], D11[:a, b:]
    D1121, D1122 = D11[a:, :b], D11[a:, b:]
    F1, F2 = F[:m1], F[m1:]
    F12 = F1[b:]
    L1, L2 = L[:, :p1], L[:, p1:]
    L12 = L1[:, a:]
    g2 = gamma ** 2
    Ia = np.eye(a)
    Ib = np.eye(b)
    if a and b:
        D11h = -D1121 @ D1111.T @ np.linalg.solve(g2 * Ia - D1111 @ D1111.T, D1112) - D1122
        M12 = np.eye(m2) - D1121 @ np.linalg.solve(g2 * Ib - D1111.T @ D1111, D1121.T)
        M21 = np.eye(p2) - D1112.T @ np.linalg.solve(g2 * Ia - D1111 @ D1111.T, D1112)
    else:
        D11h = -D1122
        M12 = np.eye(m2) - (D1121 @ D1121.T / g2 if b else 0.0)
        M21 = np.eye(p2) - (D1112.T @ D1112 / g2 if a else 0.0)
    D12h = np.linalg.cholesky(0.5 * (M12 + M12.T))
    D21h = np.linalg.cholesky(0.5 * (M21 + M21.T)).T
    Z = np.linalg.inv(np.eye(n) - Y @ X / g2)
    B2h = Z @ (B2 + L12) @ D12h
    C2h = -D21h @ (C2 + F12)
    B1h = -Z @ L2 + B2h @ np.linalg.solve(D12h, D11h)
    C1h = F2 + D11h @ np.linalg.solve(D21h, C2h)
    Ah = A + B @ F + B1h @ np.linalg.solve(D21h, C2h)
    return SS(Ah, B1h, C1h, D11h)


def _denormalize(N: NormalizedPlant, Kt: SS) -> SS:
    """Controller of the original plant from that of the normalised one."""
    # Remove D22 (designed for D22 = 0): u~ = K~ (y~ - D22~ u~)
    if np.any(N.D22 != 0):
        M = np.linalg.inv(np.eye(Kt.noutputs) + Kt.D @ N.D22)
        Kt = SS(Kt.A - Kt.B @ N.D22 @ M @ Kt.C, Kt.B - Kt.B @ N.D22 @ M @ Kt.D,
                M @ Kt.C, M @ Kt.D)
    Rui, Ryi = np.linalg.inv(N.Ru), np.linalg.inv(N.Ry)
    return SS(Kt.A, Kt.B @ Ryi, Rui @ Kt.C, Rui @ Kt.D @ Ryi)


@dataclass
class HinfResult:
    """Result of :func:`hinfsyn`.

    Attributes
    ----------
    K : SS
        Central controller at level ``gamma`` (``u = K y``).
    gamma : float
        Level the controller is built for (``‖F_l(P, K)‖∞ ≤ gamma``).
    gamma_opt : float
        Bisection estimate of the optimal level (feasible end of the final bracket).
    gamma_lower : float
        Infeasible end of the final bracket (``γ_opt ∈ (gamma_lower, gamma_opt]``).
    iterations : int
        Number of feasibility tests.
    X, Y : ndarray
        Riccati solutions at ``gamma`` (normalised, balanced coordinates).
    """

    K: SS
    gamma: float
    gamma_opt: float
    gamma_lower: float
    iterations: int
    X: np.ndarray
    Y: np.ndarray
    log: list = field(default_factory=list)


def hinf_optimal_gamma(N: NormalizedPlant, rtol: float = 1e-4, gamma_max: float = 1e8,
                       max_iter: int = 200) -> tuple[float, float, int]:
    """Bisection (geometric) on γ to relative tolerance ``rtol``.

    Returns
    -------
    (float, float, int)
        Feasible upper end, infeasible lower end, number of tests.

    Raises
    ------
    IllPosedPlantError
        If no level up to ``gamma_max`` is feasible.
    """
    lo = max(_d11_bound(N), 1e-12)
    hi = max(2.0 * lo, 1.0)
    its = 0
    while not hinf_feasible(N, hi)[0]:
        its += 1
        lo, hi = hi, hi * 4.0
        if hi > gamma_max or its > max_iter:
            raise IllPosedPlantError(f"no admissible H-infinity level up to {gamma_max:g}: "
                                     f"{hinf_feasible(N, gamma_max)[1]}")
    while hi / lo > 1 + rtol and its < max_iter:
        its += 1
        mid = np.sqrt(lo * hi)
        if hinf_feasible(N, mid)[0]:
            hi = mid
        else:
            lo = mid
    return float(hi), float(lo), its


def hinf_central(P: SS, ny: int, nu: int, gamma: float, *,
                 N: NormalizedPlant | None = None) -> SS:
    """Central H∞ controller at level ``gamma`` for the original plant ``P``.

    Raises
    ------
    ValueError
        If ``gamma`` is not admissible.
    """
    N = normalize_plant(P, ny, nu) if N is None else N
    lv = _level(N, gamma)
    if not lv.ok:
        raise ValueError(f"gamma = {gamma:g} is not admissible: {lv.reason}")
    return _denormalize(N, _central_from_level(N, gamma, lv))


def hinfsyn(P: SS, ny: int, nu: int, *, gamma: float | None = None, rtol: float = 1e-4,
            margin: float = 1e-2, check: bool = True) -> HinfResult:
    """H∞ synthesis: optimal level by bisection, central controller at ``(1 + margin) γ_opt``.

    Parameters
    ----------
    P : SS
        Continuous-time generalized plant (last ``nu`` inputs = ``u``, last ``ny`` outputs = ``y``).
    ny, nu : int
        Numbers of measurements and controls.
    gamma : float, optional
        Fixed level (no bisection).
    rtol : float
        Relative tolerance of the bisection.
    margin : float
        The central controller is computed at ``(1 + margin) γ_opt``: at the optimum itself
        ``I − γ⁻² Y∞ X∞`` is singular and the controller has a pole at infinity.
    check : bool
        Run :func:`check_hinf_assumptions` first.

    Raises
    ------
    IllPosedPlantError
        If an assumption fails or no finite level is admissible.
    """
    if check:
        check_hinf_assumptions(P, ny, nu)
    N = normalize_plant(P, ny, nu)
    if gamma is None:
        g_opt, g_lo, its = hinf_optimal_gamma(N, rtol=rtol)
        g = g_opt * (1.0 + margin)
    else:
        ok, why = hinf_feasible(N, gamma)
        if not ok:
            raise ValueError(f"gamma = {gamma:g} is not admissible: {why}")
        g_opt, g_lo, its, g = gamma, np.nan, 1, gamma
    lv = _level(N, g)
    if not lv.ok:
        raise IllPosedPlantError(f"level {g:g} became inadmissible: {lv.reason}")
    Kt = _central_from_level(N, g, lv)
    K = _denormalize(N, Kt)
    assert lv.X is not None and lv.Y is not None    # lv.ok: _level set them
    return HinfResult(K=K, gamma=float(g), gamma_opt=float(g_opt), gamma_lower=float(g_lo),
                      iterations=its, X=lv.X, Y=lv.Y)
