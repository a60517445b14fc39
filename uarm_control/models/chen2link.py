"""The two-link arm of seed 001 (Chen, Lee & Feng 1994, section 4).

Point masses m_1, m_2 at the tips of massless links of lengths l_1, l_2; angles are
*absolute* and measured from the upward vertical, gravity pulls down, so

.. math::  M = \\begin{bmatrix}(m_1+m_2)l_1^2 & m_2 l_1 l_2\\cos(q_1-q_2)\\\\
                 m_2 l_1 l_2\\cos(q_1-q_2) & m_2 l_2^2\\end{bmatrix},\\quad
           G = \\begin{bmatrix}-(m_1+m_2) l_1 g \\sin q_1\\\\ -m_2 l_2 g \\sin q_2\\end{bmatrix}

as printed. The printed Coriolis vector has ``-m_2 l_1 l_2 sin(q_2-q_1) qd_1^2`` in its second
row; Lagrange's equations give ``+`` (docs/assumptions.md), which is what this model uses.
Nominal load m_2 = 10 kg; the seed's perturbed plant carries 5 kg (a -5 kg tip payload).
"""
from __future__ import annotations

import math
from collections.abc import Sequence

from .. import seed001
from ..contract import CHEN2LINK_JOINTS
from .planar_chain import LinkParameters, PlanarChain, scaled_links, with_tip_payload

#: Seed 001, section 4 (:data:`uarm_control.seed001.LINKS`).
NOMINAL_LINKS = tuple(LinkParameters(mass=m, inertia=inertia, length=length, com=com)
                      for m, inertia, length, com in seed001.LINKS)
JOINT_NAMES = CHEN2LINK_JOINTS
GRAVITY = seed001.GRAVITY
#: The seed's load change from 10 kg to 5 kg, as a tip payload of the true plant.
DEFAULT_PAYLOAD = seed001.LOAD_CHANGE
#: Seed 001 states no torque limit; 1000 N·m never binds for this arm (gravity torques ~110 N·m).
TORQUE_LIMIT = (1000.0, 1000.0)


def chen2link_model(*, payload_mass: float = 0.0, gravity: float = GRAVITY,
                    link_mass_scale: Sequence[float] | None = None,
                    link_inertia_scale: Sequence[float] | None = None) -> PlanarChain:
    """Seed 001's two-link arm; ``payload_mass`` changes the tip load m_2, the scales the links'
    masses and inertias (:func:`~.planar_chain.scaled_links`)."""
    return PlanarChain(
        with_tip_payload(scaled_links(NOMINAL_LINKS, link_mass_scale, link_inertia_scale), payload_mass),
        JOINT_NAMES,
        gravity=gravity,
        relative_angles=False,
        zero_angle=math.pi / 2.0,
        default_configuration="AA",
        default_torque_limit=TORQUE_LIMIT,
    )
