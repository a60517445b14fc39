"""Seed 001's printed numbers and our reading of each damaged entry, in one place.

Chen, Lee & Feng, *A nonlinear H∞ control design in robotic systems under parameter perturbation
and external disturbance*, Int. J. Control 59(2), 1994 (``shared/seeds/001_*.txt``): the
two-link arm of section 4, its load change, the reference model of eq. 6, the exogenous
disturbances and the four design cases with their printed T0. The reasons for each reading are
in ``docs/assumptions.md`` (rows E1–E9). Pure data, no imports from the rest of the package.
"""
from __future__ import annotations

import math

# -- section 4: the arm (point masses at the tips of massless links, absolute angles) -----------------
#: ``(m_i kg, I_i kg·m², l_i m, l_ci m)`` per link, base to tip: nominal m1 = 1, m2 = 10 kg, l = 1 m.
LINKS: tuple[tuple[float, float, float, float], ...] = ((1.0, 0.0, 1.0, 1.0), (10.0, 0.0, 1.0, 1.0))
GRAVITY = 9.8
#: "a change of load from 10 (kg) to 5 (kg)": the true plant's tip payload (kg); the controller keeps 10 kg.
LOAD_CHANGE = -5.0

# -- the experiment ------------------------------------------------------------------------------------
#: ``q(0) = [−2, −2]`` (rad), at rest.
INITIAL_POSITIONS: tuple[float, float] = (-2.0, -2.0)
#: ``q_r(0) = [2, 2]`` (rad), at rest.
REFERENCE_INITIAL_POSITIONS: tuple[float, float] = (2.0, 2.0)
#: the reference model's driving signal ``r = [π/3, π/6]``.
REFERENCE_DRIVE: tuple[float, float] = (math.pi / 3.0, math.pi / 6.0)
#: Eq. 6, ``q̈_r + K_v q̇_r + K_p q_r = K_r r``, is printed with "K_p = 0, K_d = I" and no K_r: that
#: model drifts at constant speed (q̇_r → K_r r), it does not "generate sinusoidal motions". Read as
#: the two gains swapped — K_p = I, K_v = 0 — and K_r = I: q_r(t) = r + (q_r(0) − r) cos t, a
#: 2π-s sinusoid about r (assumptions E3).
REFERENCE_KP, REFERENCE_KV, REFERENCE_KR = 1.0, 0.0, 1.0
#: "square waves with amplitude 2" on both joints; the period is not printed: 2 s (0.5 Hz, starting
#: positive at t = 0), well inside the loop bandwidths of all four cases (assumptions E5).
SQUARE_WAVE_AMPLITUDE = 2.0
SQUARE_WAVE_PERIOD = 2.0
#: Figs. 2–9 span the transient and a steady state; not printed: 10 s (about 1.6 reference periods).
DURATION = 10.0
#: The figures' transient window (Figs. 6, 7) and steady-state window (Figs. 8, 9), s.
TRANSIENT_WINDOW = (0.0, 1.0)
STEADY_WINDOW = (5.0, 10.0)

# -- the four cases (Q = I_4 in each, so K = I_2 by eq. 54) ---------------------------------------------------
#: ``(case, γ, R = r I_2)``; γ = ∞ is Johansson's H2 design.
CASES: tuple[tuple[str, float, float], ...] = (
    ("case1", math.inf, 0.09), ("case2", 1.0, 0.04), ("case3", 0.2, 0.01), ("case4", 0.05, 0.002))
Q_DIAGONAL = 1.0
#: The printed T0 entries ``T11 = T12 = t I`` of each case (to the digits printed).
PRINTED_T0_DIAGONAL: dict[str, float] = {"case1": 0.3, "case2": 0.204124, "case3": 0.1155, "case4": 0.1}
#: The dotted curves of Figs. 2–9: Johansson's H2 law (case 1's γ and R) on the nominal plant,
#: no load change and no exogenous disturbance.
JOHANSSON_REFERENCE_CASE = "johansson"
