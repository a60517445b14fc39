"""Seed 004's printed numbers and our reading of each damaged entry, in one place.

Axelsson, Pipeleers, Helmersson & Norrlöf, *H∞ synthesis method for control of non-linear
flexible joint models* (``shared/seeds/004_*.txt``). The joint (Table 1), the uncertainty
description of the stiffness (eqs. 1–3, Section 5), the weights (eq. 23) and the published
results (Section 6). Where the OCR'd text is damaged the value used is written with its reading
beside it; the reasons are in ``docs/assumptions.md`` (*Seed 004*, the row named in each comment).
Pure data, no imports from the rest of the package.
"""
from __future__ import annotations

import math

# -- Table 1: the joint --------------------------------------------------------------------------------
#: ``J_a, J_m`` (kg·m²), ``Ψ`` (rad; printed ``220π/60/180`` = 220 arc-minutes: assumptions D10),
#: ``k_high, k_low`` (N·m/rad), ``d`` (N·m·s/rad), ``f_m`` (N·m·s/rad).
TABLE_1: dict[str, float] = dict(J_a=0.042, J_m=0.005, Psi=220.0 * math.pi / 60.0 / 180.0,
                                 k_high=100.0, k_low=100.0 / 6.0, d=0.08, f_m=0.006)
#: "the input torque u is limited to ±20 Nm" (Section 4).
TORQUE_LIMIT: float = 20.0

# -- eq. 18: the linearisation ----------------------------------------------------------------------------
#: eq. 18b prints ``B̃_u = (0 0 0 1)ᵀ``; eq. 17 (``q̈_m = (u − τ_s − d(q̇_m − q̇_a) − f_m q̇_m)/J_m``)
#: gives ``(0 0 0 1/J_m)ᵀ``, the reading used (assumptions F1).
B_U_PRINTED: float = 1.0
B_U_READING: str = "1/J_m"
#: eq. 19b prints L̃ as a garbled 2×4 transpose; read as ``(0, 0, k̄/J_a, −k̄/J_m)ᵀ`` with
#: ``R̃ = (−1, 1, 0, 0)`` (eq. 19c), which reproduces eq. 18a with k → k + k̄δ (assumptions F2).

# -- eqs. 1–3 and Section 5: the stiffness uncertainty ---------------------------------------------------------
ALPHA: float = 0.9167
BETA: float = 0.5
KAPPA: float = 0.75
#: printed consequences of α, β (Section 5): the nominal k = k_high, k̄ = 83.33,
#: k(δ) ∈ [16.67, 183.33]; with α = 0.9167 (4 digits) the nominal is 100.003 (assumptions F3).
PRINTED_K_BAR: float = 83.33
PRINTED_K_RANGE: tuple[float, float] = (16.67, 183.33)

# -- eq. 23: the weights -------------------------------------------------------------------------------------
#: constants ``10^(−λ/20)``: "a maximum value of λ dB" for the corresponding transfer function.
W_U_DB: float = -50.0
W_T_DB: float = -8.0
M_S_DB: float = -8.0
#: ``W_P(s) = (s + 50)(s + 15)(s + 5) / (500 (s + 0.2)(s + 0.001)²)``.
W_P_ZEROS: tuple[float, ...] = (50.0, 15.0, 5.0)
W_P_POLES: tuple[float, ...] = (0.2, 0.001, 0.001)
W_P_GAIN: float = 1.0 / 500.0
#: the designs use W_P as printed; the LMIs are solved with its slow factor
#: ``W_I = (s + 5)(s + 15)/(s + 0.001)²`` moved into the controller's measurement path
#: (``K = K̃ W_I``, assumptions F9).

# -- Section 6: published results ------------------------------------------------------------------------------
#: "a controller K of order n_K = 6 is obtained"
PRINTED_CONTROLLER_ORDER: int = 6
#: Fig. 4: μ_RS of K below 0 dB at every frequency; of K̂ "a peak of approximately 15 dB".
PRINTED_RS_PEAK_KHAT_DB: float = 15.0
#: Fig. 6: RS and NP satisfied (< 1) for K, RP not (> 1).
PRINTED_K_RS_OK, PRINTED_K_NP_OK, PRINTED_K_RP_OK = True, True, False

# -- Section 6: the non-linear simulation (Fig. 7) -----------------------------------------------------------------
#: Fig. 7(a)'s disturbance is a plot "composed by steps and chirp signals"; its numbers are not
#: printed. Our reading (assumptions F10), on the arm (w_a), for 50 s: steps of ±0.5 N·m and a
#: 0.1–2 Hz chirp of 0.5 N·m until 25 s (the spring mostly in its low-stiffness region |Δq| < Ψ,
#: "except for short periods when the step disturbances occur"), then a constant 4 N·m that holds
#: the spring in its high-stiffness region, with a chirp and a step on top.
FIG7_DURATION: float = 50.0
FIG7_STEPS: tuple[tuple[float, float, float], ...] = (  # (start s, end s, N·m)
    (2.0, 6.0, 0.5), (20.0, 23.0, -0.5), (25.0, 50.0, 4.0), (40.0, 44.0, 1.0))
FIG7_CHIRPS: tuple[tuple[float, float, float, float, float], ...] = (  # (start, end, amplitude, f0, f1)
    (8.0, 18.0, 0.5, 0.1, 2.0), (30.0, 38.0, 0.5, 0.1, 2.0))
