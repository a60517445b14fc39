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
  controller;
* :func:`apa_segment` — the three above fused with the APA stage's references and the drive: a
  stretch of quiet rows of :func:`uarm_control.experiment.run_loop` in one call
  (:mod:`uarm_control.fused_loop` says which rows).

Everything with events stays in Python (brake events, the emergency stop, the noise generator's
refills, the APA stage changes): the kernels take the state and return it. This module imports nothing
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
           "state_space_step", "apa_segment", "warm_up"]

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



# -- the fused experiment loop -----------------------------------------------------------------------
#: ``apa_segment`` laws: phase 1 (joint 1 drives passive joint 2, robust term on joint 2's error);
#: joint 1 alone while joint 3's release is confirmed; phase 2 (joints 1 and 3, robust term on both).
LAW_PHASE1, LAW_JOINT1, LAW_PHASE2 = 0, 1, 2
#: ``apa_segment`` outcomes: every row up to ``k1`` run; or the row returned must be run by the
#: Python loop (its law or the rig failed there: nothing of that row was kept).
SEGMENT_DONE, SEGMENT_HANDOFF = 0, 1
#: Layout of a quintic in ``apa_segment``'s ``traj`` rows: t0, t1, then c0..c5 (one joint).
Q_T0, Q_T1, Q_C = 0, 1, 2


@_jit
def _quintic(c, t):
    """``QuinticSegment.evaluate(t)`` of one joint (row ``c``: t0, t1, c0..c5): ``(q, q̇)``, the
    reference's expressions in the reference's order."""
    t0, t1 = c[Q_T0], c[Q_T1]
    T = t1 - t0
    c0, c1, c2, c3, c4, c5 = c[Q_C], c[Q_C + 1], c[Q_C + 2], c[Q_C + 3], c[Q_C + 4], c[Q_C + 5]
    if t <= t0:
        return c0, c1 / T
    if t >= t1:
        return 0.0 + c0 + c1 + c2 + c3 + c4 + c5, 0.0  # sum() from 0
    s = (t - t0) / T
    return (c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5)))),
            (c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))) / T)


@_jit
def _reference(c, t, T, out):
    """``ApaProgram._reference``: ``out = (q_d(t), q̇_d(t), (q̇_d(t + T) − q̇_d(t)) / T)``."""
    q, qd = _quintic(c, t)
    _, qd_next = _quintic(c, t + T)
    out[0] = q
    out[1] = qd
    out[2] = (qd_next - qd) / T


@_jit
def _stage_law(law, t, T, traj, q, y, r0, r1, ref):
    """The references of row time ``t`` (``r0``, ``r1``: q_d, q̇_d, mean q̈_d of each quintic),
    packed as :func:`computed_torque_3r` takes them (``ref``), and the robust controller's input
    ``y = e = q_d − q`` of the controlled joints."""
    _reference(traj[0], t, T, r0)
    if law == LAW_PHASE1:  # joint 2, driven through joint 1
        ref[0], ref[1], ref[2] = r0[0], r0[1], r0[2]
        y[0] = r0[0] - q[1]
        return
    _reference(traj[1], t, T, r1)
    if law == LAW_JOINT1:  # joint 1 alone (joint 3's reference is held)
        ref[0], ref[1], ref[2] = r0[0], r0[1], r0[2]
    else:  # joints 1 and 3
        ref[0], ref[1], ref[2], ref[3], ref[4], ref[5] = r0[0], r1[0], r0[1], r1[1], r0[2], r1[2]
        y[0] = r0[0] - q[0]
        y[1] = r1[0] - q[2]


@_jit
def _drive(command, disturbance, motor_input, dz, enabled, limit, dl, head, u):
    """``sim.actuator.target_torque`` into the rig's inputs ``u``: the command through the delay
    line ``dl`` (a ring at ``head``; ``command`` then holds the delayed one, which is what the ring
    gets back if the period fails), the disturbance at the amplifier (``motor_input``) or as a
    torque of its own, the deadzone, the motors ``enabled`` and the saturation ``min(max(c, −l), l)``."""
    if dl.shape[0]:
        for i in range(3):
            delayed = dl[head, i]
            dl[head, i] = command[i]
            command[i] = delayed
    for i in range(3):
        c = command[i] + disturbance[i] if motor_input else command[i]
        w = dz[i]
        if w > 0.0:
            if c > w:
                c = c - w
            elif c < -w:
                c = c + w
            else:
                c = 0.0
        c = c * enabled[i]
        lo = -limit[i]
        m = lo if lo > c else c
        u[U_TARGET + i] = limit[i] if limit[i] < m else m
    if not motor_input:
        for i in range(3):
            u[U_EXTERNAL + i] = disturbance[i]
        u[U_HAS_EXTERNAL] = 1.0
    else:
        u[U_HAS_EXTERNAL] = 0.0


@_jit
def apa_segment(k0, k1, si0, period_ns, T, law, phase, traj, kc, gains, floor, has_v, A, B, C, D, x,
                s, u, p, held, noise, row0, noisy, nsub, limit, dz, enabled, motor_input, dl, head, dist,
                out_time, out_pos, out_vel, out_eff, out_dist, out_phase, out_ref):
    """Rows ``k0 .. k1 − 1`` of :func:`uarm_control.experiment.run_loop` in one stage of the APA
    experiment, where nothing but the law's arithmetic happens: no brake request, confirmation,
    stage change or brake event. Per row, in the reference loop's order: the references
    (:func:`_stage_law`, ``traj``: the stage's quintics), the robust term ``v = −(C x + D e)``
    (``x`` advanced in place), :func:`computed_torque_3r`, the drive (:func:`_drive`; ``dl`` the
    delay line as a ring from ``head``, ``dist`` the disturbance of every row), one
    :func:`rig_period` (``noise`` rows from ``row0``), then the row the law answered written to
    the ``out_*`` arrays.

    Returns ``(k, head, guards, outcome)``: the first row not run, the ring's head, the coupling
    guard's activations and ``SEGMENT_DONE`` or ``SEGMENT_HANDOFF`` (row ``k`` left untouched —
    a non-finite torque or disturbance, a singular coupling, a failed rig period — for the Python
    loop, which raises or stops the rig as the reference does).
    """
    nc = 2 if law == LAW_PHASE2 else 1
    q, qd, r0, r1 = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    ref, out, command = np.empty(6), np.empty(8), np.empty(3)
    y, uk, v = np.zeros(2), np.zeros(2), np.zeros(2)
    saved_s, saved_u, saved_x = np.empty(s.size), np.empty(u.size), np.empty(x.size)
    active = np.array([0, 2], dtype=np.int64) if law == LAW_PHASE2 else np.array([0], dtype=np.int64)
    passive = np.array([1], dtype=np.int64) if law == LAW_PHASE1 else np.zeros(0, dtype=np.int64)
    case = CT_ONE_PASSIVE if law == LAW_PHASE1 else CT_ACTIVE
    depth = dl.shape[0]
    constant = p[P_CONSTANT] != 0.0
    guards = 0
    for k in range(k0, k1):
        t = (si0 + (k - k0)) * period_ns * 1e-9
        for i in range(3):
            q[i] = s[S_POS + i]
            qd[i] = s[S_VEL + i]
        _stage_law(law, t, T, traj, q, y, r0, r1, ref)
        if has_v:
            saved_x[:] = x
            state_space_step(A, B, C, D, x, y[:nc], uk[:nc])
            for c in range(nc):
                v[c] = -uk[c]
        finite = computed_torque_3r(kc, q, qd, case, active, passive, ref, gains, v[:nc], has_v, floor, out)
        for i in range(3):
            command[i] = out[i]
            finite = finite and math.isfinite(out[i]) and math.isfinite(dist[k, i])
        if not finite:  # a singular coupling, a non-finite torque or disturbance: the reference's row
            if has_v:
                x[:] = saved_x
            return k, head, guards, SEGMENT_HANDOFF
        saved_s[:] = s
        saved_u[:] = u
        _drive(command, dist[k], motor_input, dz, enabled, limit, dl, head, u)
        if not constant:
            for i in range(3):
                s[S_APPLIED + i] = 0.0
        status = rig_period(s, u, p, held, noise, row0 + (k - k0) if noisy else 0, nsub, INTEGRATE | SENSE | CHECK)
        if status != OK:  # undo the row; the reference runs it (and stops the rig)
            s[:] = saved_s
            u[:] = saved_u
            if has_v:
                x[:] = saved_x
            if depth:
                for i in range(3):
                    dl[head, i] = command[i]
            return k, head, guards, SEGMENT_HANDOFF
        if depth:
            head = head + 1 if head + 1 < depth else 0
        for i in range(3):
            s[S_APPLIED + i] = u[U_TARGET + i] if constant else s[S_APPLIED + i] / nsub
        guards += 1 if out[3 + 2 * nc] != 0.0 else 0
        out_time[k] = t
        for i in range(3):
            out_pos[k, i] = q[i]
            out_vel[k, i] = qd[i]
            out_eff[k, i] = saved_s[S_APPLIED + i]
            out_dist[k, i] = dist[k, i]
        out_phase[k] = phase
        if law == LAW_PHASE1:
            out_ref[k, 1] = r0[0]
        else:
            out_ref[k, 0] = r0[0]
            out_ref[k, 2] = r1[0]
    return k1, head, guards, SEGMENT_DONE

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
    z2, z1 = np.zeros((0, 0)), np.zeros(0)
    apa_segment(0, 0, 0, 1, 1e-3, LAW_PHASE1, 1, np.zeros((1, 8)), k, np.ones(2), 0.0, False, z2, z2, z2, z2, z1,
                np.zeros(S_SIZE), np.zeros(U_SIZE), p, np.zeros(3, dtype=np.bool_), np.zeros((1, 3)), 0, False, 1,
                np.ones(3), np.zeros(3), np.ones(3), True, np.zeros((0, 3)), 0, np.zeros((1, 3)), np.zeros(1),
                np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1, dtype=np.int64),
                np.zeros((1, 3)))
    _warm = True
