"""Serial planar chains of rigid links with revolute joints (UArm II, the two-link arm of seed 001).

The kinetic energy of a planar chain is simplest in *absolute* link angles
:math:`\\theta_k` (angle of link k to the base x axis). With
:math:`a^{(i)}_k = l_k` for :math:`k < i` and :math:`a^{(i)}_i = l_{c,i}` (link i's centre of
mass lies at :math:`\\sum_{k<i} l_k e(\\theta_k) + l_{c,i} e(\\theta_i)`), the inertia in
absolute coordinates is

.. math::  M_\\theta(\\theta)_{km} = H_{km} \\cos(\\theta_k - \\theta_m) + \\delta_{km} I_k,
           \\qquad H_{km} = \\sum_{i \\ge \\max(k, m)} m_i a^{(i)}_k a^{(i)}_m

and Lagrange's equations give the centrifugal vector
:math:`c_k = \\sum_m H_{km} \\sin(\\theta_k - \\theta_m)\\,\\dot\\theta_m^2`, realised by the
matrix :math:`C_\\theta{}_{km} = H_{km}\\sin(\\theta_k - \\theta_m)\\dot\\theta_m` for which
:math:`\\dot M_\\theta - 2C_\\theta` is skew-symmetric. Relative joint angles
:math:`\\theta = L q` (L lower-triangular ones) transform as :math:`M = L^T M_\\theta L`,
:math:`C = L^T C_\\theta L`, :math:`G = L^T G_\\theta`, which keeps the skew property.

Gravity ``g`` acts along the plane's -y axis; the robot's horizontal-plane case is ``g = 0``.
``zero_angle`` rotates the angle origin (``pi/2`` measures angles from the upward vertical,
as seed 001 does).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from .base import FloatArray, RobotModel


@dataclass(frozen=True)
class LinkParameters:
    """Inertial parameters of one link (seed 000, Table 1 columns)."""

    mass: float
    """m_i (kg)."""
    inertia: float
    """I_i (kg·m²), moment of inertia about the link's centre of mass, normal to the plane."""
    length: float
    """l_i (m), joint-to-joint length."""
    com: float
    """l_ci (m), distance from the link's proximal joint to its centre of mass."""

    def __post_init__(self) -> None:
        if not (self.mass > 0.0 and self.inertia >= 0.0 and self.length >= 0.0):
            raise ValueError(f"link parameters must have mass > 0, inertia >= 0, length >= 0: {self}")


def scaled_links(links: Sequence[LinkParameters], mass_scale: Sequence[float] | None = None,
                 inertia_scale: Sequence[float] | None = None) -> tuple[LinkParameters, ...]:
    """Return ``links`` with each link's mass m_i and central inertia I_i multiplied by its factor
    (lengths and centres of mass kept): a true arm whose inertial parameters differ from the
    nominal ones. ``None`` keeps a quantity; otherwise one positive factor per link."""
    links = tuple(links)
    factors = {}
    for name, scale in (("mass", mass_scale), ("inertia", inertia_scale)):
        if scale is None:
            continue
        values = [float(v) for v in scale]
        if len(values) != len(links) or not all(v > 0.0 and math.isfinite(v) for v in values):
            raise ValueError(f"link {name} scale needs {len(links)} positive finite factors, got {list(scale)}")
        factors[name] = values
    return tuple(replace(link, mass=link.mass * factors.get("mass", [1.0] * len(links))[i],
                         inertia=link.inertia * factors.get("inertia", [1.0] * len(links))[i])
                 for i, link in enumerate(links))


def with_tip_payload(links: Sequence[LinkParameters], payload_mass: float) -> tuple[LinkParameters, ...]:
    """Return ``links`` with a point mass added (or, if negative, removed) at the last link's tip.

    The last link's mass, centre of mass and central inertia are recombined exactly
    (parallel-axis theorem), so the chain's dynamics equal those of the link plus payload.
    """
    links = tuple(links)
    if payload_mass == 0.0:
        return links
    tip = links[-1]
    mass = tip.mass + payload_mass
    if mass <= 0.0:
        raise ValueError(f"payload {payload_mass} kg leaves the last link with mass {mass} kg")
    com = (tip.mass * tip.com + payload_mass * tip.length) / mass
    inertia = tip.inertia + tip.mass * (tip.com - com) ** 2 + payload_mass * (tip.length - com) ** 2
    if inertia < -1e-12:
        raise ValueError(f"payload {payload_mass} kg gives a negative link inertia {inertia}")
    return links[:-1] + (replace(tip, mass=mass, com=com, inertia=max(inertia, 0.0)),)


class PlanarChain(RobotModel):
    """n-link planar serial arm with revolute joints.

    Parameters
    ----------
    links:
        Link parameters, base to tip.
    joint_names:
        One name per joint.
    gravity:
        Gravitational acceleration along the plane's -y axis (m/s²); 0 for a horizontal arm.
    relative_angles:
        ``True``: ``q_i`` is link i's angle relative to link i-1 (robot joint angles).
        ``False``: ``q_i`` is link i's absolute angle (seed 001's two-link arm).
    zero_angle:
        Angle (rad) of the direction ``q = 0`` measured from the x axis.
    default_configuration, default_torque_limit, rig_friction:
        See :class:`~uarm_control.models.base.RobotModel`.
    """

    def __init__(
        self,
        links: Sequence[LinkParameters],
        joint_names: Sequence[str],
        *,
        gravity: float = 0.0,
        relative_angles: bool = True,
        zero_angle: float = 0.0,
        default_configuration: str | None = None,
        default_torque_limit: Sequence[float] | None = None,
        rig_friction: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        self.links = tuple(links)
        n = len(self.links)
        if len(joint_names) != n:
            raise ValueError(f"{n} links but {len(joint_names)} joint names")
        self.joint_names = tuple(joint_names)
        self.gravity_acceleration = float(gravity)
        self.relative_angles = bool(relative_angles)
        self.zero_angle = float(zero_angle)
        self.default_configuration = default_configuration or "A" * n
        self.default_torque_limit = tuple(default_torque_limit or (math.inf,) * n)
        self.rig_friction = cast("tuple[float, float]", tuple(rig_friction))  # tuple() of a pair is a pair
        self.default_gravity = self.gravity_acceleration

        # a[i, k] = a_k^(i): lever of joint k's link on link i's centre of mass.
        a = np.zeros((n, n))
        for i, link in enumerate(self.links):
            a[i, :i] = [self.links[k].length for k in range(i)]
            a[i, i] = link.com
        m = np.array([link.mass for link in self.links])
        self._H = np.einsum("i,ik,im->km", m, a, a)
        self._h = m @ a  # h_k = sum_i m_i a_k^(i)
        self._I = np.diag([link.inertia for link in self.links])
        self._L = np.tril(np.ones((n, n))) if self.relative_angles else np.eye(n)
        self._LT = self._L.T.copy()
        # plain-float copies for the scalar kernel
        self._H_rows = self._H.tolist()
        self._h_list = self._h.tolist()
        self._I_list = [link.inertia for link in self.links]
        self._three_relative = n == 3 and self.relative_angles
        if self._three_relative:
            H = self._H
            self._k3 = (H[0, 0] + self.links[0].inertia, H[1, 1] + self.links[1].inertia,
                        H[2, 2] + self.links[2].inertia, H[0, 1], H[0, 2], H[1, 2])

    def kernel_constants(self) -> list[float] | None:
        """The constants of :meth:`_mass_bias_3r` for :mod:`uarm_control.kernels` (a11, a22, a33, h12,
        h13, h23, gravity, h1, h2, h3, zero_angle), or ``None`` unless three links with relative angles."""
        if not self._three_relative:
            return None
        return [*self._k3, self.gravity_acceleration, *self._h_list, self.zero_angle]

    # -- absolute-angle kernels -------------------------------------------------------------
    def _angles(self, q: ArrayLike) -> FloatArray:
        q = np.asarray(q, dtype=float)
        return np.cumsum(q) if self.relative_angles else q

    def _rates(self, qd: ArrayLike) -> FloatArray:
        qd = np.asarray(qd, dtype=float)
        return np.cumsum(qd) if self.relative_angles else qd

    @staticmethod
    def _cos_sin_differences(theta: FloatArray) -> tuple[FloatArray, FloatArray]:
        c, s = np.cos(theta), np.sin(theta)
        cos_d = np.outer(c, c) + np.outer(s, s)  # cos(th_k - th_m)
        sin_d = np.outer(s, c) - np.outer(c, s)  # sin(th_k - th_m)
        return cos_d, sin_d

    # -- RobotModel --------------------------------------------------------------------------
    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        cos_d, _ = self._cos_sin_differences(self._angles(q))
        return self._LT @ (self._H * cos_d + self._I) @ self._L

    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        _, sin_d = self._cos_sin_differences(self._angles(q))
        omega = self._rates(qd)
        return self._LT @ (self._H * sin_d * omega[None, :]) @ self._L

    def coriolis_vector(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        _, sin_d = self._cos_sin_differences(self._angles(q))
        omega = self._rates(qd)
        return self._LT @ ((self._H * sin_d) @ (omega * omega))

    def gravity(self, q: ArrayLike) -> FloatArray:
        if self.gravity_acceleration == 0.0:
            return np.zeros(self.n)
        theta = self._angles(q)
        return self._LT @ (self.gravity_acceleration * self._h * np.cos(theta + self.zero_angle))

    def potential_energy(self, q: ArrayLike) -> float:
        theta = self._angles(q)
        return float(self.gravity_acceleration * self._h @ np.sin(theta + self.zero_angle))

    def mass_matrix_and_bias(self, q: ArrayLike, qd: ArrayLike) -> tuple[FloatArray, FloatArray]:
        theta = self._angles(q)
        omega = self._rates(qd)
        c, s = np.cos(theta), np.sin(theta)
        cos_d = np.outer(c, c) + np.outer(s, s)
        sin_d = np.outer(s, c) - np.outer(c, s)
        mass = self._LT @ (self._H * cos_d + self._I) @ self._L
        generalized = (self._H * sin_d) @ (omega * omega)
        if self.gravity_acceleration != 0.0:
            shifted = theta + self.zero_angle
            generalized = generalized + self.gravity_acceleration * self._h * np.cos(shifted)
        return mass, self._LT @ generalized + self.friction(qd)

    def mass_matrix_and_bias_lists(self, q: Sequence[float],
                                   qd: Sequence[float]) -> tuple[list[list[float]], list[float]]:
        """Scalar-code :meth:`mass_matrix_and_bias` (same formulas, plain floats)."""
        if self._three_relative:
            return self._mass_bias_3r(q, qd)
        n = self.n
        cos, sin = math.cos, math.sin
        if self.relative_angles:
            theta, omega, acc_t, acc_w = [0.0] * n, [0.0] * n, 0.0, 0.0
            for k in range(n):
                acc_t += q[k]
                acc_w += qd[k]
                theta[k], omega[k] = acc_t, acc_w
        else:
            theta, omega = [float(x) for x in q], [float(x) for x in qd]
        c = [cos(t) for t in theta]
        s = [sin(t) for t in theta]
        w2 = [w * w for w in omega]
        H, I = self._H_rows, self._I_list
        g, h, phi = self.gravity_acceleration, self._h_list, self.zero_angle
        m_abs = [[0.0] * n for _ in range(n)]
        gen = [0.0] * n
        for k in range(n):
            Hk, ck, sk, row = H[k], c[k], s[k], m_abs[k]
            acc = 0.0
            for m in range(n):
                row[m] = Hk[m] * (ck * c[m] + sk * s[m])
                acc += Hk[m] * (sk * c[m] - ck * s[m]) * w2[m]
            row[k] += I[k]
            gen[k] = acc + (g * h[k] * cos(theta[k] + phi) if g != 0.0 else 0.0)
        if not self.relative_angles:
            return m_abs, gen
        # M = L^T M_abs L and b = L^T gen: suffix sums over rows and columns.
        for row in m_abs:
            for m in range(n - 2, -1, -1):
                row[m] += row[m + 1]
        for k in range(n - 2, -1, -1):
            upper, lower = m_abs[k], m_abs[k + 1]
            for m in range(n):
                upper[m] += lower[m]
            gen[k] += gen[k + 1]
        return m_abs, gen

    def _mass_bias_3r(self, q: Sequence[float], qd: Sequence[float]) -> tuple[list[list[float]], list[float]]:
        """The same formulas unrolled for three links with relative angles (the UArm II).

        Only q2, q3 and q2 + q3 enter: cos(θ1 − θ2) = cos q2, cos(θ2 − θ3) = cos q3,
        cos(θ1 − θ3) = cos(q2 + q3); M = Lᵀ M_θ L and b = Lᵀ c written out.
        """
        cos, sin = math.cos, math.sin
        a11, a22, a33, h12, h13, h23 = self._k3
        q2, q3 = q[1], q[2]
        c2, s2, c3, s3 = cos(q2), sin(q2), cos(q3), sin(q3)
        c23, s23 = c2 * c3 - s2 * s3, s2 * c3 + c2 * s3
        a12, a13, a23 = h12 * c2, h13 * c23, h23 * c3
        w1 = qd[0]
        w2 = w1 + qd[1]
        w3 = w2 + qd[2]
        w1, w2, w3 = w1 * w1, w2 * w2, w3 * w3
        g1 = -h12 * s2 * w2 - h13 * s23 * w3
        g2 = h12 * s2 * w1 - h23 * s3 * w3
        g3 = h13 * s23 * w1 + h23 * s3 * w2
        g = self.gravity_acceleration
        if g != 0.0:
            t1 = q[0] + self.zero_angle
            t2 = t1 + q2
            h = self._h_list
            g1 += g * h[0] * cos(t1)
            g2 += g * h[1] * cos(t2)
            g3 += g * h[2] * cos(t2 + q3)
        m33 = a33
        m23 = a23 + a33
        m13 = a13 + m23
        m22 = a22 + a23 + m23
        m12 = a12 + a13 + m22
        m11 = a11 + a22 + a33 + 2.0 * (a12 + a13 + a23)
        b3 = g3
        b2 = g2 + g3
        return [[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]], [g1 + b2, b2, b3]
