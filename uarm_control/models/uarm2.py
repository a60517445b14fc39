"""The UArm II of seed 000: three rigid links, every joint with a motor and a brake (Table 1).

Joint angles are relative (joint i measured from link i-1); the arm moves in the horizontal
plane, so gravity is zero unless a vertical mounting is asked for.
"""
from __future__ import annotations

from collections.abc import Sequence

from .. import seed000
from ..contract import UARM_JOINTS
from .planar_chain import LinkParameters, PlanarChain, scaled_links, with_tip_payload

#: Seed 000, Table 1 (:data:`uarm_control.seed000.TABLE_1`), base to tip.
TABLE_1 = tuple(LinkParameters(mass=m, inertia=inertia, length=length, com=com)
                for m, inertia, length, com in seed000.TABLE_1)
JOINT_NAMES = UARM_JOINTS
#: Motor torque limit (N·m) per joint of the emulated rig; see docs/assumptions.md.
TORQUE_LIMIT = (2.0, 2.0, 2.0)
#: Unknown payload (kg) at the tip of link 3 in the plant's true model (model mismatch).
DEFAULT_PAYLOAD = 0.05
#: Joint friction of the emulated rig: viscous (N·m·s/rad), Coulomb (N·m); docs/assumptions.md.
RIG_FRICTION = (0.001, 0.002)


def uarm2_model(*, payload_mass: float = 0.0, gravity: float = 0.0, link_mass_scale: Sequence[float] | None = None,
                link_inertia_scale: Sequence[float] | None = None) -> PlanarChain:
    """UArm II with Table 1 parameters plus an optional tip payload.

    Parameters
    ----------
    payload_mass:
        Point mass (kg) at the tip of link 3, unknown to a controller using the nominal model.
    gravity:
        Gravitational acceleration (m/s²) in the plane of motion; 0 for the horizontal rig.
    link_mass_scale, link_inertia_scale:
        Factors on Table 1's m_i and I_i of a true arm (:func:`scaled_links`); ``None``: Table 1's.
    """
    return PlanarChain(
        with_tip_payload(scaled_links(TABLE_1, link_mass_scale, link_inertia_scale), payload_mass),
        JOINT_NAMES,
        gravity=gravity,
        relative_angles=True,
        default_configuration="APA",
        default_torque_limit=TORQUE_LIMIT,
        rig_friction=RIG_FRICTION,
    )
