"""Compiled kernels (numba) of the two hot paths: one plant period of the UArm II, and the control law.

Each kernel is the same arithmetic as its pure-Python reference, written over flat float64
arrays so that numba can compile it (``@njit(cache=True)``: the machine code is written beside
this file, in ``__pycache__``, and later processes load it instead of compiling again):

* :func:`rig_period` — ``nsub`` substeps of :class:`uarm_control.sim.rig.RigSimulator` for the
  three-link relative-angle planar chain (mass matrix and bias of
  :meth:`PlanarChain._mass_bias_3r`, the constrained Cholesky solve of ``solve_spd`` over the
  moving joints, RK4, stick–slip friction with the stuck-joint search of ``_contact_state`` and
  the located velocity reversals of ``_substep``, the drive's torque lag), then the encoder
  (noise row, quantization) and the velocity filter, then the state check;
* :func:`computed_torque_3r` — :func:`uarm_control.laws.computed_torque.computed_torque` for the
  UArm II's two cases of the APA experiment (one active joint driving one passive one; active
  joints only);
* :func:`state_space_step` — one sample ``u = C x + D y``, ``x ← A x + B y`` of a discrete
  controller.

Everything with events stays in Python (brake events, the emergency stop, the noise generator,
the drive's delay line): the kernels take the state and return it. This module imports nothing
of the package, so every kernel lives in one file and numba's cache, which is keyed on this
file's time stamp and size, is invalidated as a whole when it changes.

Without numba the functions below are plain Python (correct but slow); :data:`AVAILABLE` says
which, and the rig and the law then use their own pure-Python paths.
"""
from __future__ import annotations

import math

import numpy as np

try:  # numba is a pinned dependency; without it every caller falls back to its Python path
    import numba
except ImportError as _error:  # pragma: no cover - exercised only on an install without numba
    numba = None  # type: ignore[assignment]  # mypy types the name as the module; None marks it missing
    IMPORT_ERROR = f"{type(_error).__name__}: {_error}"
else:
    IMPORT_ERROR = ""

__all__ = ["AVAILABLE", "IMPORT_ERROR", "KERNELS", "resolve_kernel", "rig_period", "computed_torque_3r",
           "state_space_step", "warm_up"]

#: Whether numba imported (the kernels are compiled).
AVAILABLE = numba is not None
#: Values of the ``kernel`` setting: ``auto`` is ``compiled`` when numba imports, else ``python``.
AUTO, PYTHON, COMPILED = "auto", "python", "compiled"
KERNELS = (AUTO, PYTHON, COMPILED)


def resolve_kernel(kernel: str) -> str:
    """``python`` or ``compiled`` for the setting ``kernel``.

    Raises ``ValueError`` for an unknown setting, or for ``compiled`` when numba is missing.
    """
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {', '.join(KERNELS)}, got {kernel!r}")
    if kernel == AUTO:
        return COMPILED if AVAILABLE else PYTHON
    if kernel == COMPILED and not AVAILABLE:
        raise ValueError(f"kernel 'compiled' needs numba, which did not import ({IMPORT_ERROR}); "
                         f"use kernel 'python' or 'auto'")
    return kernel


def _jit(function):
    return numba.njit(cache=True)(function) if AVAILABLE else function


# -- the UArm II's dynamics ----------------------------------------------------------------------
#: Layout of the model constants ``k`` (PlanarChain.kernel_constants): a11, a22, a33, h12, h13,
#: h23, gravity, h1, h2, h3, zero_angle.
MODEL_CONSTANTS = 11


@_jit
def mass_bias_3r(k, q, qd, M, b):
    """``PlanarChain._mass_bias_3r`` into ``M`` (3×3) and ``b`` (3), the same expressions."""
    a11, a22, a33, h12, h13, h23 = k[0], k[1], k[2], k[3], k[4], k[5]
    q2, q3 = q[1], q[2]
    c2, s2, c3, s3 = math.cos(q2), math.sin(q2), math.cos(q3), math.sin(q3)
    c23, s23 = c2 * c3 - s2 * s3, s2 * c3 + c2 * s3
    a12, a13, a23 = h12 * c2, h13 * c23, h23 * c3
    w1 = qd[0]
    w2 = w1 + qd[1]
    w3 = w2 + qd[2]
    w1, w2, w3 = w1 * w1, w2 * w2, w3 * w3
    g1 = -h12 * s2 * w2 - h13 * s23 * w3
    g2 = h12 * s2 * w1 - h23 * s3 * w3
    g3 = h13 * s23 * w1 + h23 * s3 * w2
    g = k[6]
    if g != 0.0:
        t1 = q[0] + k[10]
        t2 = t1 + q2
        g1 += g * k[7] * math.cos(t1)
        g2 += g * k[8] * math.cos(t2)
        g3 += g * k[9] * math.cos(t2 + q3)
    m33 = a33
    m23 = a23 + a33
    m13 = a13 + m23
    m22 = a22 + a23 + m23
    m12 = a12 + a13 + m22
    m11 = a11 + a22 + a33 + 2.0 * (a12 + a13 + a23)
    b3 = g3
    b2 = g2 + g3
    M[0, 0], M[0, 1], M[0, 2] = m11, m12, m13
    M[1, 0], M[1, 1], M[1, 2] = m12, m22, m23
    M[2, 0], M[2, 1], M[2, 2] = m13, m23, m33
    b[0], b[1], b[2] = g1 + b2, b2, b3


@_jit
def solve_subset(M, rhs, idx, m, x):
    """``solve_spd`` of ``M[idx, idx] x = rhs[idx]`` for the first ``m`` (1–3) indices; False if
    the matrix is not positive definite (``solve_spd`` raises then)."""
    if m == 1:
        a = M[idx[0], idx[0]]
        if not a > 0.0:
            return False
        x[0] = rhs[idx[0]] / a
        return True
    if m == 2:
        i, j = idx[0], idx[1]
        a, c, d = M[i, i], M[i, j], M[j, j]
        det = a * d - c * c
        if not (a > 0.0 and det > 0.0):
            return False
        b0, b1 = rhs[i], rhs[j]
        x[0] = (d * b0 - c * b1) / det
        x[1] = (a * b1 - c * b0) / det
        return True
    i, j, l = idx[0], idx[1], idx[2]
    a11, a12, a13 = M[i, i], M[i, j], M[i, l]
    a22, a23, a33 = M[j, j], M[j, l], M[l, l]
    if not a11 > 0.0:
        return False
    l11 = math.sqrt(a11)
    l21, l31 = a12 / l11, a13 / l11
    d22 = a22 - l21 * l21
    if not d22 > 0.0:
        return False
    l22 = math.sqrt(d22)
    l32 = (a23 - l31 * l21) / l22
    d33 = a33 - l31 * l31 - l32 * l32
    if not d33 > 0.0:
        return False
    l33 = math.sqrt(d33)
    y1 = rhs[i] / l11
    y2 = (rhs[j] - l21 * y1) / l22
    y3 = (rhs[l] - l31 * y1 - l32 * y2) / l33
    x3 = y3 / l33
    x2 = (y2 - l32 * x3) / l22
    x[0] = (y1 - l21 * x2 - l31 * x3) / l11
    x[1] = x2
    x[2] = x3
    return True


# -- one plant period ------------------------------------------------------------------------------
#: Layout of the rig's parameters ``p`` (sim/compiled.py fills it).
P_K = 0                 # 11 model constants
P_VISCOUS, P_COULOMB, P_STATIC, P_LEVEL, P_STICKS, P_WATCH = 11, 14, 17, 20, 23, 26
P_STRIBECK, P_FRICTION_ON, P_DECAY, P_WEIGHT, P_CONSTANT, P_H = 29, 30, 31, 32, 33, 34
P_RESOLUTION, P_NOISE_ON, P_FROM_ENCODER, P_ALPHA, P_INV_PERIOD, P_MAX_VELOCITY, P_HAS_WATCH = (
    35, 36, 37, 38, 39, 40, 41)
P_SIZE = 42
#: Layout of the state ``s``: true q, qd; lagged torque; filter's previous reading and estimate;
#: measured position, velocity; sum of the substeps' torques; the fastest joint speed.
S_Q, S_QD, S_LAG, S_PREV, S_EST, S_POS, S_VEL, S_APPLIED, S_FASTEST = 0, 3, 6, 9, 12, 15, 18, 21, 24
S_SIZE = 25
#: Layout of the inputs ``u``: target torque, external torque, whether there is an external torque.
U_TARGET, U_EXTERNAL, U_HAS_EXTERNAL = 0, 3, 6
U_SIZE = 7
#: ``rig_period`` modes (bits) and results.
INTEGRATE, SENSE, CHECK = 1, 2, 4
OK, NOT_POSITIVE_DEFINITE, READING_NAN, READING_INFINITE, NON_FINITE_STATE, TOO_FAST = 0, 1, 2, 3, 4, 5


@_jit
def _net_torque(p, force, b, qd, direction, out):
    """``force − b − τ_f``: friction of every joint sliding in its substep direction."""
    if p[P_FRICTION_ON] == 0.0:
        for i in range(3):
            out[i] = force[i] - b[i]
        return
    vs = p[P_STRIBECK]
    for i in range(3):
        fc, fs, v = p[P_COULOMB + i], p[P_STATIC + i], qd[i]
        level = fc + (fs - fc) * math.exp(-(v / vs) ** 2) if fs > fc else fc
        out[i] = force[i] - b[i] - (direction[i] * level + p[P_VISCOUS + i] * v)


@_jit
def _acceleration(p, q, qd, force, moving, direction, M, b, rhs, idx, x, qdd):
    """``RigSimulator._acceleration`` into ``qdd``; False if the moving block is not positive definite."""
    m = 0
    for i in range(3):
        qdd[i] = 0.0
        if moving[i]:
            idx[m] = i
            m += 1
    if m == 0:
        return True
    mass_bias_3r(p[P_K:P_K + MODEL_CONSTANTS], q, qd, M, b)
    _net_torque(p, force, b, qd, direction, rhs)
    if not solve_subset(M, rhs, idx, m, x):
        return False
    for k in range(m):
        qdd[idx[k]] = x[k]
    return True


@_jit
def _contact_state(p, q, qd, force, held, moving, direction, M, b, rhs, idx, x):
    """``RigSimulator._contact_state``: which free joints stick, and the sliding joints' directions."""
    for i in range(3):
        moving[i] = not held[i]
    if p[P_FRICTION_ON] == 0.0:
        return True
    any_candidate = False
    stuck = np.zeros(3, dtype=np.bool_)
    for i in range(3):
        direction[i] = 0.0 if qd[i] == 0.0 else math.copysign(1.0, qd[i])
        if not held[i] and qd[i] == 0.0 and p[P_STICKS + i] != 0.0:
            stuck[i] = True
            any_candidate = True
    if not any_candidate:
        return True
    mass_bias_3r(p[P_K:P_K + MODEL_CONSTANTS], q, qd, M, b)
    while True:
        m = 0
        for i in range(3):
            moving[i] = not held[i] and not stuck[i]
            if moving[i]:
                idx[m] = i
                m += 1
        _net_torque(p, force, b, qd, direction, rhs)
        if m > 0 and not solve_subset(M, rhs, idx, m, x):
            return False
        worst, worst_excess, worst_sign = -1, 0.0, 0.0
        for j in range(3):
            if not stuck[j]:
                continue
            inertial = 0.0
            for k in range(m):
                inertial += M[j, idx[k]] * x[k]
            hold = force[j] - b[j] - inertial
            excess = abs(hold) - p[P_LEVEL + j]
            if excess > worst_excess:
                worst, worst_excess, worst_sign = j, excess, math.copysign(1.0, hold)
        if worst < 0:
            return True
        stuck[worst] = False
        direction[worst] = worst_sign


@_jit
def _switching(p, qd, moving, direction, out):
    """``direction·q̇`` of each watched sliding joint (1 for the others), in joint order."""
    n = 0
    for i in range(3):
        if p[P_WATCH + i] != 0.0:
            out[n] = direction[i] * qd[i] if direction[i] != 0.0 and moving[i] else 1.0
            n += 1
    return n


@_jit
def _rk4(p, q, qd, force, h, moving, direction, W, M, idx):
    """``RigSimulator._rk4`` in place on ``q``, ``qd`` (``W``, ``M``, ``idx``: work arrays); False on a
    failed solve."""
    b, rhs, x, a1, a2, a3, a4, v2, v3, v4, qs = W[0], W[1], W[2], W[3], W[4], W[5], W[6], W[7], W[8], W[9], W[10]
    hh = 0.5 * h
    if not _acceleration(p, q, qd, force, moving, direction, M, b, rhs, idx, x, a1):
        return False
    for i in range(3):
        v2[i] = qd[i] + hh * a1[i]
        qs[i] = q[i] + hh * qd[i]
    if not _acceleration(p, qs, v2, force, moving, direction, M, b, rhs, idx, x, a2):
        return False
    for i in range(3):
        v3[i] = qd[i] + hh * a2[i]
        qs[i] = q[i] + hh * v2[i]
    if not _acceleration(p, qs, v3, force, moving, direction, M, b, rhs, idx, x, a3):
        return False
    for i in range(3):
        v4[i] = qd[i] + h * a3[i]
        qs[i] = q[i] + h * v3[i]
    if not _acceleration(p, qs, v4, force, moving, direction, M, b, rhs, idx, x, a4):
        return False
    h6 = h / 6.0
    for i in range(3):
        if moving[i]:
            q[i] = q[i] + h6 * (qd[i] + 2.0 * (v2[i] + v3[i]) + v4[i])
            qd[i] = qd[i] + h6 * (a1[i] + 2.0 * (a2[i] + a3[i]) + a4[i])
        else:  # held (brake or stiction): position untouched to the bit, velocity 0
            qd[i] = 0.0
    return True


@_jit
def _substep(p, q, qd, force, h, held, moving, direction, W, M, idx):
    """``RigSimulator._substep`` (its tail recursion as a loop): stiction decided at the start; split
    where a sliding joint stops, whose velocity is then exactly zero. Returns False on a failed solve."""
    s0, s1 = np.empty(3), np.empty(3)
    q0, qd0 = np.empty(3), np.empty(3)
    depth = 0
    while True:
        if not _contact_state(p, q, qd, force, held, moving, direction, M, W[0], W[1], idx, W[2]):
            return False
        if p[P_HAS_WATCH] == 0.0:
            return _rk4(p, q, qd, force, h, moving, direction, W, M, idx)
        ns = _switching(p, qd, moving, direction, s0)
        q0[:] = q
        qd0[:] = qd
        if not _rk4(p, q, qd, force, h, moving, direction, W, M, idx):
            return False
        _switching(p, qd, moving, direction, s1)
        index, fraction = -1, 0.0
        for i in range(ns):
            a, c = s0[i], s1[i]
            if (a < 0.0) != (c < 0.0) and a != c:
                f = a / (a - c)
                if index < 0 or f < fraction:
                    index, fraction = i, f
        if index < 0 or depth >= 8:
            return True
        a = s0[index]
        for _ in range(4):  # secant refinement of the crossing time of that switch
            q[:] = q0
            qd[:] = qd0
            if not _rk4(p, q, qd, force, fraction * h, moving, direction, W, M, idx):
                return False
            _switching(p, qd, moving, direction, s1)
            at = s1[index]
            if abs(at) < 1e-14 or a == at:
                break
            f = fraction * a / (a - at)
            f = f if f > 1e-6 else 1e-6
            fraction = f if f < 1.0 else 1.0
        joint = -1
        for i in range(3):  # the index-th watched joint stopped here: at rest exactly
            if p[P_WATCH + i] != 0.0:
                joint += 1
                if joint == index:
                    qd[i] = 0.0
                    break
        h = (1.0 - fraction) * h
        depth += 1


@_jit
def rig_period(s, u, p, held, noise, row, nsub, mode):
    """``nsub`` substeps (mode INTEGRATE), then the sensors (SENSE), then the state check (CHECK).

    ``s`` (state), ``u`` (inputs) and ``p`` (parameters) have the layouts above; ``held`` the
    brakes; ``noise[row]`` is the encoder noise of this reading. Adds the substeps' torques to
    ``s[S_APPLIED:]``. Returns OK or what failed (the rig raises the reference's exception for it).
    """
    q, qd = s[S_Q:S_Q + 3], s[S_QD:S_QD + 3]
    if mode & INTEGRATE:
        W, M, idx = np.zeros((11, 3)), np.zeros((3, 3)), np.zeros(3, dtype=np.int64)
        moving = np.zeros(3, dtype=np.bool_)
        direction = np.zeros(3)
        torque, force = np.empty(3), np.empty(3)
        target, lag = u[U_TARGET:U_TARGET + 3], s[S_LAG:S_LAG + 3]
        constant, decay, weight = p[P_CONSTANT] != 0.0, p[P_DECAY], p[P_WEIGHT]
        for _ in range(nsub):
            for i in range(3):
                t = target[i]
                if constant:
                    torque[i] = t
                elif decay == 0.0:
                    lag[i] = t
                    torque[i] = t
                else:
                    previous = lag[i]
                    lag[i] = t + (previous - t) * decay
                    torque[i] = t + (previous - t) * weight
                if not constant:
                    s[S_APPLIED + i] = s[S_APPLIED + i] + torque[i]
                force[i] = torque[i] + u[U_EXTERNAL + i] if u[U_HAS_EXTERNAL] != 0.0 else torque[i]
            if not _substep(p, q, qd, force, p[P_H], held, moving, direction, W, M, idx):
                return NOT_POSITIVE_DEFINITE
    if mode & SENSE:
        reading = np.empty(3)
        for i in range(3):
            reading[i] = q[i] + noise[row, i] if p[P_NOISE_ON] != 0.0 else q[i]
        resolution = p[P_RESOLUTION]
        if resolution > 0.0:
            for i in range(3):  # round() fails on the first non-finite count, before any change
                counts = reading[i] / resolution
                if math.isnan(counts):
                    return READING_NAN
                if math.isinf(counts):
                    return READING_INFINITE
            for i in range(3):
                s[S_POS + i] = np.rint(reading[i] / resolution) * resolution
        else:
            for i in range(3):
                s[S_POS + i] = reading[i]
        if p[P_FROM_ENCODER] != 0.0:
            alpha, inv = p[P_ALPHA], p[P_INV_PERIOD]
            beta = 1.0 - alpha
            for i in range(3):
                y = s[S_POS + i]
                s[S_EST + i] = alpha * s[S_EST + i] + beta * (y - s[S_PREV + i]) * inv
                s[S_PREV + i] = y
                s[S_VEL + i] = s[S_EST + i]
        else:
            for i in range(3):
                s[S_VEL + i] = qd[i]
    if mode & CHECK:
        for i in range(3):
            if not (math.isfinite(q[i]) and math.isfinite(qd[i])):
                return NON_FINITE_STATE
        fastest = 0.0
        for i in range(3):
            speed = abs(qd[i])
            if i == 0 or speed > fastest:
                fastest = speed
        s[S_FASTEST] = fastest
        if fastest > p[P_MAX_VELOCITY]:
            return TOO_FAST
    return OK


# -- the control law -------------------------------------------------------------------------------
#: ``computed_torque_3r`` cases: the reduced fully actuated model (``active`` only), and eq. 3 with
#: one active and one passive joint.
CT_ACTIVE, CT_ONE_PASSIVE = 0, 1


@_jit
def computed_torque_3r(k, q, qd, case, active, passive, ref, gains, v, has_v, floor, out):
    """``computed_torque`` on the nominal UArm II (constants ``k``), its two APA cases.

    ``active`` (1 or 2 joints) and ``passive`` (0 or 1) are joint indices; ``ref`` holds the
    controlled joints' q_d, q̇_d, q̈_d (three blocks of ``len(controlled)``), ``gains`` their Kp then
    Kv, ``v`` the robust term. ``out`` receives the torque (3), the error, the error rate (one
    entry per controlled joint each) and the guard flag (last entry). Returns False when the
    coupling ``M_ua`` is exactly zero and unguarded (the reference raises then).
    """
    qd_free = np.zeros(3)
    for i in active:
        qd_free[i] = qd[i]
    for i in passive:
        qd_free[i] = qd[i]
    M, b = np.empty((3, 3)), np.empty(3)
    mass_bias_3r(k, q, qd_free, M, b)
    controlled = passive if passive.size else active
    nc = controlled.size
    tau_prime = np.empty(nc)
    for c in range(nc):
        i = controlled[c]
        e = ref[c] - q[i]
        e_rate = ref[nc + c] - qd_free[i]
        out[3 + c] = e
        out[3 + nc + c] = e_rate
        tp = ref[2 * nc + c] + gains[nc + c] * e_rate + gains[c] * e
        tau_prime[c] = tp + v[c] if has_v else tp
    for i in range(3):
        out[i] = 0.0
    guarded = 0.0
    if case == CT_ACTIVE:
        for i in active:
            acc = 0.0
            for c in range(nc):
                acc += M[i, active[c]] * tau_prime[c]
            out[i] = acc + b[i]
    else:
        a, w = active[0], passive[0]
        coupling = M[w, a]
        if floor > 0.0 and abs(coupling) < floor:
            coupling = math.copysign(floor, coupling)
            guarded = 1.0
        elif coupling == 0.0:
            return False
        ratio = M[a, a] / coupling
        out[a] = (M[a, w] - ratio * M[w, w]) * tau_prime[0] + b[a] - ratio * b[w]
    out[3 + 2 * nc] = guarded
    return True


@_jit
def state_space_step(A, B, C, D, x, y, u):
    """``u = C x + D y`` and ``x ← A x + B y`` (in place), the products summed in index order."""
    nx, ny, nu = x.size, y.size, u.size
    for r in range(nu):
        acc = 0.0
        for c in range(nx):
            acc += C[r, c] * x[c]
        acc2 = 0.0
        for c in range(ny):
            acc2 += D[r, c] * y[c]
        u[r] = acc + acc2
    x_new = np.empty(nx)
    for r in range(nx):
        acc = 0.0
        for c in range(nx):
            acc += A[r, c] * x[c]
        acc2 = 0.0
        for c in range(ny):
            acc2 += B[r, c] * y[c]
        x_new[r] = acc + acc2
    x[:] = x_new


_warm = False


def warm_up() -> None:
    """Call every kernel once (loads them from numba's cache, or compiles and caches them); later
    calls in the same process do nothing."""
    global _warm
    if not AVAILABLE or _warm:
        return
    k = np.zeros(MODEL_CONSTANTS)
    k[:3] = 1.0
    p = np.zeros(P_SIZE)
    p[P_K:P_K + MODEL_CONSTANTS] = k
    p[P_STRIBECK], p[P_H], p[P_MAX_VELOCITY], p[P_CONSTANT] = 1.0, 1e-3, 1.0, 1.0
    rig_period(np.zeros(S_SIZE), np.zeros(U_SIZE), p, np.zeros(3, dtype=np.bool_), np.zeros((1, 3)), 0, 1,
               INTEGRATE | SENSE | CHECK)
    computed_torque_3r(k, np.zeros(3), np.zeros(3), CT_ACTIVE, np.array([0, 2]), np.zeros(0, dtype=np.int64),
                       np.zeros(6), np.ones(4), np.zeros(2), True, 0.0, np.zeros(8))
    state_space_step(np.eye(2), np.ones((2, 2)), np.ones((2, 2)), np.ones((2, 2)), np.zeros(2), np.ones(2),
                     np.zeros(2))
    _warm = True
