"""The URDF of the UArm II (``urdf/uarm2.urdf``), written from the model's own numbers (no ROS).

Seed 000's Table 1 gives, per link, the mass m_i, the central inertia I_i normal to the plane, the
length l_i and the distance l_ci from the proximal joint to the centre of mass. The arm moves in the
horizontal plane (the URDF's x-y plane, gravity along -z plays no part), joint i turns link i about
z relative to link i-1 (:mod:`uarm_control.models.uarm2`: relative angles), and joint i+1 sits at
the end of link i. What Table 1 does not give is nominal and named here: the off-plane inertias, the
drawn geometry, the joint ranges and the speed limit (docs/assumptions.md). The URDF is the nominal
arm: the plant's unknown tip payload (``payload_mass``) is model mismatch, not part of it.

``python3 -m uarm_control.urdf [PATH]`` writes the file (default: ``urdf/uarm2.urdf`` of the source
tree); ``test/test_ros_files.py`` checks the checked-in file equals :func:`uarm2_urdf`.
"""
from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from pathlib import Path

from .contract import UARM2, UARM_JOINTS
from .models.planar_chain import LinkParameters
from .models.uarm2 import TABLE_1, TORQUE_LIMIT

ROBOT_NAME = UARM2
BASE_LINK = "base_link"
#: Link i is ``link<i>``; the frame at the end of the last link (the tool point) is ``tip``.
TIP_LINK = "tip"
#: Joint range (rad) of every joint: the seed gives no travel limits and the emulated rig has no
#: stops, so one revolution centred on the zero position (the experiment moves within 0..30°).
POSITION_LIMIT = math.pi
#: Joint speed limit (rad/s): the emulated rig's emergency-stop speed (``max_velocity``, RigConfig).
VELOCITY_LIMIT = 100.0
#: Drawn cross-section of a link (m): a square bar, and a joint housing (cylinder about z).
LINK_WIDTH = 0.04
JOINT_RADIUS = 0.025
JOINT_HEIGHT = 0.05
#: Drawn base plate under joint 1 (m).
BASE_SIZE = (0.12, 0.12, 0.02)
DEFAULT_OUTPUT = Path(__file__).resolve().parents[1] / "urdf" / "uarm2.urdf"


def _number(value: float) -> str:
    """Shortest text that reads back as ``value`` (repr of a float, without a trailing ``.0``)."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def _xyz(*values: float) -> str:
    return " ".join(_number(v) for v in values)


def off_plane_inertia(link: LinkParameters) -> float:
    """``ixx`` (kg·m²) of a link, about its own axis: a square bar of :data:`LINK_WIDTH` with the
    link's mass, ``m (w² + w²) / 12``. Not in Table 1, and not in the planar dynamics."""
    return link.mass * 2.0 * LINK_WIDTH ** 2 / 12.0


def _link(name: str, link: LinkParameters) -> list[str]:
    ixx = off_plane_inertia(link)
    # iyy = izz = I_i: a bar along x; with ixx > 0 the triangle inequalities hold
    inertia = (f'ixx="{_number(ixx)}" ixy="0" ixz="0" iyy="{_number(link.inertia)}" iyz="0" '
               f'izz="{_number(link.inertia)}"')
    bar = (f'      <origin xyz="{_xyz(link.length / 2.0, 0.0, 0.0)}" rpy="0 0 0"/>\n'
           f'      <geometry><box size="{_xyz(link.length, LINK_WIDTH, LINK_WIDTH)}"/></geometry>')
    return [
        f'  <link name="{name}">',
        "    <inertial>",
        f'      <origin xyz="{_xyz(link.com, 0.0, 0.0)}" rpy="0 0 0"/>',
        f'      <mass value="{_number(link.mass)}"/>',
        f"      <inertia {inertia}/>",
        "    </inertial>",
        "    <visual>",
        bar,
        '      <material name="link"/>',
        "    </visual>",
        "    <visual>",
        '      <origin xyz="0 0 0" rpy="0 0 0"/>',
        f'      <geometry><cylinder radius="{_number(JOINT_RADIUS)}" length="{_number(JOINT_HEIGHT)}"/></geometry>',
        '      <material name="joint"/>',
        "    </visual>",
        "    <collision>",
        bar,
        "    </collision>",
        "  </link>",
    ]


def _joint(name: str, parent: str, child: str, x: float, effort: float) -> list[str]:
    return [
        f'  <joint name="{name}" type="revolute">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{child}"/>',
        f'    <origin xyz="{_xyz(x, 0.0, 0.0)}" rpy="0 0 0"/>',
        '    <axis xyz="0 0 1"/>',
        f'    <limit lower="{_number(-POSITION_LIMIT)}" upper="{_number(POSITION_LIMIT)}" '
        f'effort="{_number(effort)}" velocity="{_number(VELOCITY_LIMIT)}"/>',
        "  </joint>",
    ]


def uarm2_urdf(links: Sequence[LinkParameters] = TABLE_1, joint_names: Sequence[str] = UARM_JOINTS,
               torque_limit: Sequence[float] = TORQUE_LIMIT) -> str:
    """The URDF text of a planar chain: ``base_link``, ``link1..n``, ``tip``; joint i about z at the
    end of link i-1 (at the base for joint 1), inertial origin at l_ci on the link's x axis.

    Raises
    ------
    ValueError
        ``links``, ``joint_names`` and ``torque_limit`` differ in length.
    """
    if not len(links) == len(joint_names) == len(torque_limit):
        raise ValueError(f"{len(links)} links, {len(joint_names)} joint names, {len(torque_limit)} torque limits")
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by python3 -m uarm_control.urdf from seed 000's Table 1 (uarm_control.models.uarm2);",
        "     do not edit. Horizontal arm: joints about z, relative angles. Geometry, off-plane inertias,",
        "     joint ranges and speed limits are nominal (uarm_control/urdf.py). -->",
        f'<robot name="{ROBOT_NAME}">',
        '  <material name="base"><color rgba="0.3 0.3 0.3 1"/></material>',
        '  <material name="link"><color rgba="0.9 0.5 0.1 1"/></material>',
        '  <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>',
        f'  <link name="{BASE_LINK}">',
        "    <visual>",
        f'      <origin xyz="{_xyz(0.0, 0.0, -(JOINT_HEIGHT + BASE_SIZE[2]) / 2.0)}" rpy="0 0 0"/>',
        f'      <geometry><box size="{_xyz(*BASE_SIZE)}"/></geometry>',
        '      <material name="base"/>',
        "    </visual>",
        "  </link>",
    ]
    parent, offset = BASE_LINK, 0.0
    for index, (link, joint, effort) in enumerate(zip(links, joint_names, torque_limit), start=1):
        child = f"link{index}"
        lines += _link(child, link)
        lines += _joint(joint, parent, child, offset, effort)
        parent, offset = child, link.length
    lines += [
        f'  <link name="{TIP_LINK}"/>',
        f'  <joint name="{TIP_LINK}_joint" type="fixed">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{TIP_LINK}"/>',
        f'    <origin xyz="{_xyz(offset, 0.0, 0.0)}" rpy="0 0 0"/>',
        "  </joint>",
        "</robot>",
    ]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Write :func:`uarm2_urdf` to ``argv[0]`` (default :data:`DEFAULT_OUTPUT`)."""
    args = list(sys.argv[1:] if argv is None else argv)
    path = Path(args[0]) if args else DEFAULT_OUTPUT
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(uarm2_urdf())
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
