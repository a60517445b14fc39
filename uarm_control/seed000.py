"""Seed 000's printed numbers and our reading of each damaged entry, in one place.

Siqueira, Terra, Ishihara & Barbeiro, *Underactuated manipulator robot control via H2, H∞,
H2/H∞ and μ-synthesis approaches: a comparative study* (``shared/seeds/000_*.txt``). Everything
the package takes from the paper is here: the arm (Table 1), the computed-torque gains
(Table 2), the weights (Tables 3–4), the mixed-design matrices E1/E2, the disturbances
(eqs. 26–27), the experiment's times and targets, and the published results (Table 5, Tables
6–8). Where the OCR'd text is damaged the value used is written with its reading beside it; the
reasons are in ``docs/assumptions.md`` (the row named in each comment). Pure data, no imports
from the rest of the package.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

# -- Table 1: the UArm II -----------------------------------------------------------------------------
#: ``(m_i kg, I_i kg·m², l_i m, l_ci m)`` per link, base to tip (assumptions D1).
TABLE_1: tuple[tuple[float, float, float, float], ...] = (
    (0.850, 0.0075, 0.203, 0.096),
    (0.850, 0.0075, 0.203, 0.096),
    (0.625, 0.0060, 0.203, 0.077),
)

# -- Table 2: computed-torque gains per phase of configuration APA --------------------------------------
#: Phase 1 controls passive joint 2 (one entry), phase 2 joints 1 and 3.
TABLE_2_KP: dict[int, tuple[float, ...]] = {1: (20.0,), 2: (10.0, 20.0)}
#: Phase-1 ``Kv`` is missing in the printed Table 2; 20 is our choice (assumptions, *Synthesis*:
#: the Kv sweep in docs/design.md; γ_opt is closest to the seed's 1.43 near it).
PHASE1_KV_READING: float = 20.0
TABLE_2_KV: dict[int, tuple[float, ...]] = {1: (PHASE1_KV_READING,), 2: (5.0, 20.0)}

# -- Tables 3 and 4: weights ------------------------------------------------------------------------------
#: Table 3 prints ``0.01`` in a column headed ``ε (%)``: read as 0.01 % (assumptions, *Synthesis*).
EPSILON_PERCENT: float = 0.01
EPSILON: float = EPSILON_PERCENT / 100.0
#: Performance weight ``F_e`` per phase: peak sensitivity ``M_s``, bandwidth ``ω_b`` (rad/s).
TABLE_3: dict[int, dict[str, float]] = {1: dict(Ms=1.1, wb=1.0), 2: dict(Ms=1.5, wb=1.0)}
#: Control/uncertainty weight ``F_Δ`` per phase: ``M_u``, ``ω_bc`` (rad/s), ``ε_1``.
TABLE_4: dict[int, dict[str, float]] = {1: dict(Mu=20.0, wbc=1e6, eps1=1.0),
                                        2: dict(Mu=50.0, wbc=1e6, eps1=1.0)}

# -- mixed H2/H∞ design matrices (after Table 4) -------------------------------------------------------------
#: Phase 1 as printed: ``E1 = [[1, 0, 0, −1], [0, 0, 0, 0]]``, ``E2 = [0, 0.01]ᵀ``.
E1_PHASE1: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0, -1.0), (0.0, 0.0, 0.0, 0.0))
E2_PHASE1: tuple[tuple[float, ...], ...] = ((0.0,), (0.01,))
#: Phase 2: the printed 3×8 ``E1`` has a garbled entry (row 1, column 6), read as 0 by the pattern
#: of row 2; its non-zero entries ``(row, column, value)``. A fourth zero row is added so that
#: ``E2 = [[0, 0], [0, 0], [e, 0], [0, e]]`` gives ``R2 = e² I₂ > 0`` with ``E1ᵀ E2 = 0``.
E1_PHASE2_ENTRIES: tuple[tuple[int, int, float], ...] = (
    (0, 0, 1.0), (0, 4, -1000.0), (0, 6, -1.0), (1, 1, 1.0), (1, 5, -1000.0), (1, 7, -1.0))
E1_PHASE2_SHAPE = (4, 8)
#: The seed prints ``E2 = [0 0 10]ᵀ``: the magnitude ``e`` of the repaired ``E2`` is the printed 10
#: (the design follows the printed numbers; only the shape is ours: assumptions, *Synthesis*).
PHASE2_E2_PRINTED: float = 10.0
#: The reading used before issue 20: "10" as a damaged ``10⁻²`` (phase 1's value), chosen because it
#: brings Table 5's phase-2 γ near 0.999, i.e. read from a table we compare with. Not the default;
#: kept for ``design --phase2-e2 0.01`` and the measured comparison in docs/assumptions.md (O4).
PHASE2_E2_PHASE1_ANALOGY: float = 0.01

# -- disturbances, eqs. 26–27 (printed d_1, d_2 read as the onset times t_d1, t_d2: assumptions C9) --
TAU_D1_AMPLITUDE, TAU_D1_DECAY, TAU_D1_FREQUENCY, T_D1 = 0.5, 3.0, 4.0 * math.pi, 0.25
TAU_D2_AMPLITUDE, TAU_D2_FREQUENCY, T_D2, TAU_D2_MU = 0.3, 0.8 * math.pi, 1.0, 0.3

# -- the experiment ("Experimental Results"; assumptions C1, C8) ---------------------------------------------
TARGETS_DEG: tuple[float, float, float] = (30.0, 20.0, 10.0)
#: "two control phases are necessary to control all joints to the set-point"; in phase 2 "the
#: passive joint 2 is kept locked, since it has already reached the set-point" (Experimental
#: Results). Read as: every run ends
#: within 0.5° of its target on the controlled joints 1 and 3, and within 1.0° on joint 2, which
#: is braked where phase 1 left it (docs/assumptions.md, C14).
SETPOINT_TOLERANCE_DEG: tuple[float, float, float] = (0.5, 1.0, 0.5)


def final_error_deg(targets_deg: Iterable[float], final_position_rad: Iterable[float]) -> list[float]:
    """Target − final position per joint (°), the reading of the seed's set-point text."""
    return [float(t) - math.degrees(float(q)) for t, q in zip(targets_deg, final_position_rad)]


def at_setpoints(final_error_deg: Sequence[float],
                 tolerance_deg: Sequence[float] = SETPOINT_TOLERANCE_DEG) -> bool:
    """Whether a run that ended ``final_error_deg`` (target − position, degrees, per joint) off
    its targets is at its set-points in the seed's sense (default :data:`SETPOINT_TOLERANCE_DEG`)."""
    return len(final_error_deg) == len(tolerance_deg) and all(
        abs(e) <= t for e, t in zip(final_error_deg, tolerance_deg))


#: ``T1 = [0.5] s``: joint 2's trajectory in phase 1.
PHASE1_DURATION: float = 0.5
#: ``T2 = [2.0 4.0] s``: the switch to phase 2 starts at 2.0 s, its trajectories end at 4.0 s.
SWITCH_TIME: float = 2.0
PHASE2_END: float = 4.0
#: ``T_f`` is not printed; 5 s (one second of regulation after the phase-2 trajectories).
FINAL_TIME: float = 5.0
#: The disturbances act "during the first control phase": until the switch (plant time).
DISTURBANCE_ACTIVE_UNTIL: float = SWITCH_TIME

# -- Table 5: γ (as printed) ---------------------------------------------------------------------------------
TABLE_5: dict[int, dict] = {1: dict(hinf=1.43, h2hinf=1.05, mu=[1.43, 0.99]),
                            2: dict(hinf=0.94, h2hinf=0.999, mu=[0.94, 0.92])}

# -- Tables 6–8: E_τ (N·m·s) and L2 --------------------------------------------------------------------------------
#: ``(E_τ, L2)`` per (law, disturbance profile). The seed heads the L2 column "[°]²" while eq. 28 is a
#: root-mean-square; the values are read as the mean square in deg², L2_deg² (assumptions S1). No row for ``ct``.
TABLES_6_8: dict[tuple[str, str], tuple[float, float]] = {
    ("h2", "none"): (1.78, 4.9), ("hinf", "none"): (1.09, 3.6),
    ("h2hinf", "none"): (1.41, 3.1), ("mu", "none"): (1.31, 3.8),
    ("h2", "td1"): (2.54, 12.6), ("hinf", "td1"): (1.13, 6.8),
    ("h2hinf", "td1"): (1.70, 6.1), ("mu", "td1"): (1.20, 4.6),
    ("h2", "td2"): (2.76, 14.9), ("hinf", "td2"): (1.34, 7.7),
    ("h2hinf", "td2"): (1.80, 7.2), ("mu", "td2"): (1.36, 6.7),
}

#: The seed's row names ("Configuration" column), in its row order; ``ct`` is ours, listed last.
LAW_NAMES: dict[str, str] = {"h2": "H2", "hinf": "H∞", "h2hinf": "H2/H∞", "mu": "μ-synthesis",
                             "ct": "computed torque"}

#: Per disturbance profile: the seed's table number and caption.
DISTURBANCE_TABLES: dict[str, tuple[str, str]] = {
    "none": ("Table 6", "without disturbance"),
    "td1": ("Table 7", "disturbance τd1, eq. (26)"),
    "td2": ("Table 8", "disturbance τd2, eq. (27)"),
}


# -- the seed's claims (Tables 6–8 in words), tested by the campaign ------------------------------------------
@dataclass(frozen=True)
class Claim:
    """One claim of the seed, as pairwise orderings of the laws on one metric.

    Attributes
    ----------
    id : str
        Short name (``C1`` ...).
    text : str
        The claim in words.
    metric : str
        The record's score compared (``E_tau``, ``L2_sq_deg`` ...).
    disturbances : tuple of str
        The profiles in which the claim is made; every comparison is made in each of them.
    comparisons : tuple of (str, str)
        ``(A, B)``: law ``A`` scores lower than law ``B``.
    """

    id: str
    text: str
    metric: str
    disturbances: tuple[str, ...]
    comparisons: tuple[tuple[str, str], ...]


#: The seed's claims about the four robust laws (seed 000, Tables 6–8; ``ct`` is not in them). The
#: seed's L2 is read as the mean square (docs/assumptions.md, S1): the L2 claims compare
#: ``L2_sq_deg``. Per sample ``ln(L2_sq ratio) = 2 ln(L2 ratio)``, so every verdict is the same on
#: ``L2_deg``.
CLAIMS: tuple[Claim, ...] = (
    Claim("C1", "H∞ gives the least total torque E_τ", "E_tau",
          ("none", "td1", "td2"), (("hinf", "h2"), ("hinf", "h2hinf"), ("hinf", "mu"))),
    Claim("C2", "H2/H∞ gives the least position error without disturbance", "L2_sq_deg",
          ("none",), (("h2hinf", "h2"), ("h2hinf", "hinf"), ("h2hinf", "mu"))),
    Claim("C3", "μ gives the least position error under disturbance (and μ < H∞ < H2 in L2)",
          "L2_sq_deg", ("td1", "td2"), (("mu", "h2"), ("mu", "hinf"), ("mu", "h2hinf"), ("hinf", "h2"))),
    Claim("C4", "H2 is the worst under disturbance", "L2_sq_deg",
          ("td1", "td2"), (("hinf", "h2"), ("h2hinf", "h2"), ("mu", "h2"))),
)
