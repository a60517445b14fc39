"""Joint friction with true stiction: a Karnopp-type stick–slip (switch) model with a Stribeck curve.

While a joint slides (``q̇ ≠ 0``) it feels

.. math::  \\tau_f(\\dot q) = \\operatorname{sign}(\\dot q)\\,\\bigl(F_c + (F_s - F_c)\\,
           e^{-(\\dot q / v_S)^2}\\bigr) + b_v\\,\\dot q ,

opposing the motion (Stribeck 1902; Armstrong-Hélouvry, Dupont & Canudas de Wit 1994). A joint at
rest (``q̇ = 0`` exactly) *sticks*: it is held like a braked joint as long as the torque needed to
hold it stays within the static level ``F_s``; beyond it the joint breaks away in the direction of
that torque (Karnopp 1985; the switch model of Leine et al. 1998). The rig
(:mod:`uarm_control.sim.rig`) evaluates sticking at every integrator substep and locates every
velocity reversal inside a substep, where the velocity is set to exactly zero, so a stuck joint
stays bit-constant, never creeps, and friction never adds energy (its power is ``−|τ_f q̇| ≤ 0``).

Why not LuGre: its bristle state adds a stiff ODE per joint (σ₀ ≈ 10⁵ N·m/rad for these joints),
which an explicit 1-kHz RK4 with two substeps cannot integrate, and pre-sliding displacement
(µrad) is far below the encoder quantum here; the switch model gives exact sticking with no new
states. Why not the previous ``tanh`` smoothing: it let a "stuck" joint creep at up to 0.57°/s, so
integral action always converged and never hunted.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["StickSlipFriction"]


@dataclass(frozen=True)
class StickSlipFriction:
    """Per-joint friction parameters (tuples, one entry per joint).

    ``static`` below ``coulomb`` means no Stribeck excess: the static level is then ``coulomb``.
    """

    viscous: tuple[float, ...]
    """b_v (N·m·s/rad)."""
    coulomb: tuple[float, ...]
    """F_c, the sliding level (N·m)."""
    static: tuple[float, ...]
    """F_s, the break-away level (N·m)."""
    stribeck_velocity: float
    """v_S (rad/s): the speed over which the level falls from F_s to F_c."""

    def __post_init__(self) -> None:
        n = len(self.viscous)
        if not (len(self.coulomb) == len(self.static) == n):
            raise ValueError("friction_viscous, friction_coulomb and friction_static need one value per joint")
        for name in ("viscous", "coulomb", "static"):
            values = getattr(self, name)
            if not all(math.isfinite(v) and v >= 0.0 for v in values):
                raise ValueError(f"friction_{name} must be finite and >= 0, got {list(values)}")
        if not (self.stribeck_velocity > 0.0 and math.isfinite(self.stribeck_velocity)):
            raise ValueError(f"friction_stribeck_velocity must be a positive number, got {self.stribeck_velocity}")

    @property
    def static_level(self) -> list[float]:
        """max(F_s, F_c) per joint: the largest torque a stuck joint withstands (N·m)."""
        return [max(s, c) for s, c in zip(self.static, self.coulomb)]

    @property
    def is_zero(self) -> bool:
        return not (any(self.viscous) or any(self.coulomb) or any(self.static))

    @property
    def sticks(self) -> list[bool]:
        """Whether each joint can stick (a positive static level)."""
        return [level > 0.0 for level in self.static_level]

    def sliding_torque(self, joint: int, velocity: float, direction: float) -> float:
        """Friction torque of a sliding joint moving in ``direction`` (±1) at ``velocity`` (N·m).

        ``direction`` is the sign of the motion over the current integration interval (the sign of
        the velocity, or of the break-away torque when the joint starts from rest): the level is
        applied against it, the viscous part against the velocity.
        """
        fc, fs = self.coulomb[joint], self.static[joint]
        level = fc + (fs - fc) * math.exp(-(velocity / self.stribeck_velocity) ** 2) if fs > fc else fc
        return direction * level + self.viscous[joint] * velocity
