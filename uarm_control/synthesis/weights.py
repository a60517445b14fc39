"""Weighting functions of seed 000 (Tables 3 and 4) and the phase parameters of Table 2.

The performance weight (Skogestad--Postlethwaite form, seed 000 after eq. 23) is

.. math:: F_e(s) = \\frac{s/M_s + \\omega_b}{s + \\omega_b \\varepsilon},

so that :math:`|F_e(0)| = 1/\\varepsilon` and :math:`|F_e(\\infty)| = 1/M_s`; the control /
uncertainty weight is

.. math:: F_\\Delta(s) = \\frac{s + \\omega_{bc}/M_u}{\\varepsilon_1 s + \\omega_{bc}},

with :math:`|F_\\Delta(0)| = 1/M_u` and :math:`|F_\\Delta(\\infty)| = 1/\\varepsilon_1`.
``W_e = diag(F_e)`` and ``W_Delta = diag(F_Delta)`` over the ``n`` controlled joints.

Every first-order weight is realised in controllable canonical form (``B = 1``), the form a
``tf2ss`` conversion gives; the seed's mixed-design matrices ``E1`` refer to weight states, so the
realisation is part of the problem data (see ``docs/assumptions.md``, *Synthesis*).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from .. import seed000

__all__ = [
    "PhaseParameters",
    "seed_phase_parameters",
    "performance_weight_ss",
    "uncertainty_weight_ss",
    "performance_weight_value",
    "uncertainty_weight_value",
    "diagonal_weight_ss",
    "SEED_EPSILON_PERCENT",
    "PHASE1_KV_DEFAULT",
    "seed_mixed_weights",
]

#: Table 3's ``ε (%)`` as read (:data:`uarm_control.seed000.EPSILON_PERCENT`).
SEED_EPSILON_PERCENT: float = seed000.EPSILON_PERCENT

#: Table 2 lost the phase-1 ``Kv``; the value chosen (:data:`uarm_control.seed000.PHASE1_KV_READING`).
PHASE1_KV_DEFAULT: float = seed000.PHASE1_KV_READING


@dataclass(frozen=True)
class PhaseParameters:
    """Design data of one control phase (seed 000, Tables 2--4).

    Attributes
    ----------
    phase : int
        1 (``n = 1``: passive joint 2 driven through joint 1) or 2 (``n = 2``: joints 1 and 3).
    Kp, Kv : tuple of float
        Diagonals of the computed-torque gains (``n`` entries each).
    Ms, wb, eps : float
        Performance weight: peak sensitivity, bandwidth (rad/s), low-frequency bound
        (absolute number, not percent).
    Mu, wbc, eps1 : float
        Control weight: maximum ``|K S|``, controller bandwidth (rad/s), high-frequency factor.
    """

    phase: int
    Kp: tuple[float, ...]
    Kv: tuple[float, ...]
    Ms: float
    wb: float
    eps: float
    Mu: float
    wbc: float
    eps1: float
    notes: tuple[str, ...] = field(default=(), compare=False)

    @property
    def n(self) -> int:
        """Number of controlled joints."""
        return len(self.Kp)

    def as_dict(self) -> dict:
        """JSON-ready dictionary of the parameters."""
        out = asdict(self)
        out["Kp"] = list(self.Kp)
        out["Kv"] = list(self.Kv)
        out["notes"] = list(self.notes)
        out["n"] = self.n
        return out


def seed_phase_parameters(phase: int, *, kv_phase1: float = PHASE1_KV_DEFAULT,
                          eps: float | None = None) -> PhaseParameters:
    """Parameters of seed 000 for the APA configuration, with the damaged entries repaired.

    Parameters
    ----------
    phase : {1, 2}
        Control phase.
    kv_phase1 : float, optional
        Phase-1 velocity gain (missing in Table 2).
    eps : float, optional
        Override of the performance-weight ``ε`` (absolute); default ``0.01 % = 1e-4``.

    Returns
    -------
    PhaseParameters
    """
    if phase not in (1, 2):
        raise ValueError(f"phase must be 1 or 2, got {phase!r}")
    e = SEED_EPSILON_PERCENT / 100.0 if eps is None else float(eps)
    Kv = (float(kv_phase1),) if phase == 1 else seed000.TABLE_2_KV[2]
    notes = ("Kv missing in seed Table 2: chosen value",) if phase == 1 else ()
    return PhaseParameters(phase=phase, Kp=seed000.TABLE_2_KP[phase], Kv=Kv, eps=e,
                           **seed000.TABLE_3[phase], **seed000.TABLE_4[phase], notes=notes)


def performance_weight_value(s: complex | np.ndarray, Ms: float, wb: float, eps: float):
    """Evaluate :math:`F_e(s) = (s/M_s + \\omega_b)/(s + \\omega_b\\varepsilon)` directly."""
    s = np.asarray(s, dtype=complex)
    return (s / Ms + wb) / (s + wb * eps)


def uncertainty_weight_value(s: complex | np.ndarray, Mu: float, wbc: float, eps1: float):
    """Evaluate :math:`F_\\Delta(s) = (s + \\omega_{bc}/M_u)/(\\varepsilon_1 s + \\omega_{bc})`."""
    s = np.asarray(s, dtype=complex)
    return (s + wbc / Mu) / (eps1 * s + wbc)


def performance_weight_ss(Ms: float, wb: float, eps: float) -> tuple[np.ndarray, ...]:
    """Controllable-canonical realisation ``(a, b, c, d)`` of the scalar :math:`F_e`.

    :math:`F_e(s) = 1/M_s + \\omega_b(1 - \\varepsilon/M_s)/(s + \\omega_b\\varepsilon)`.
    """
    if not (Ms > 0 and wb > 0 and eps > 0):
        raise ValueError("performance weight needs Ms, wb, eps > 0")
    a = -wb * eps
    return (np.array([[a]]), np.array([[1.0]]),
            np.array([[wb * (1.0 - eps / Ms)]]), np.array([[1.0 / Ms]]))


def uncertainty_weight_ss(Mu: float, wbc: float, eps1: float) -> tuple[np.ndarray, ...]:
    """Controllable-canonical realisation ``(a, b, c, d)`` of the scalar :math:`F_\\Delta`.

    :math:`F_\\Delta(s) = 1/\\varepsilon_1 + (\\omega_{bc}/M_u - \\omega_{bc}/\\varepsilon_1)
    /(\\varepsilon_1 (s + \\omega_{bc}/\\varepsilon_1))`.
    """
    if not (Mu > 0 and wbc > 0 and eps1 > 0):
        raise ValueError("uncertainty weight needs Mu, wbc, eps1 > 0")
    p = wbc / eps1
    return (np.array([[-p]]), np.array([[1.0]]),
            np.array([[(wbc / Mu - p) / eps1]]), np.array([[1.0 / eps1]]))


def diagonal_weight_ss(scalar: tuple[np.ndarray, ...], n: int) -> tuple[np.ndarray, ...]:
    """``diag(F, ..., F)`` (``n`` copies) of a scalar first-order realisation."""
    a, b, c, d = scalar
    eye = np.eye(n)
    return (np.kron(eye, a), np.kron(eye, b), np.kron(eye, c), np.kron(eye, d))


def seed_mixed_weights(phase: int, phase2_e2: float = seed000.PHASE2_E2_PRINTED
                       ) -> tuple[np.ndarray, np.ndarray]:
    """``E1``, ``E2`` of the mixed design (seed 000, after Table 4), phase 2 repaired.

    Phase 1 as printed: ``E1 = [[1, 0, 0, −1], [0, 0, 0, 0]]``, ``E2 = [0, 0.01]ᵀ``.
    Phase 2 (printed 3×8 ``E1`` with a garbled entry and a 3×1 ``E2``): the garbled entry of row 1
    (column 6) is 0 by the pattern of row 2; a fourth zero row is added so that
    ``E2 = [[0, 0], [0, 0], [e, 0], [0, e]]`` gives ``R2 = e² I₂ > 0`` with ``E1ᵀ E2 = 0``;
    ``e = phase2_e2``, by default the printed 10 (:data:`uarm_control.seed000.PHASE2_E2_PRINTED`).
    """
    if phase == 1:
        return np.array(seed000.E1_PHASE1), np.array(seed000.E2_PHASE1)
    if phase == 2:
        E1 = np.zeros(seed000.E1_PHASE2_SHAPE)
        for row, column, value in seed000.E1_PHASE2_ENTRIES:
            E1[row, column] = value
        E2 = np.zeros((seed000.E1_PHASE2_SHAPE[0], 2))
        E2[2, 0] = E2[3, 1] = phase2_e2
        return E1, E2
    raise ValueError("phase must be 1 or 2")
