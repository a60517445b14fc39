"""Physics of the robot models against independent facts (no ROS)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from reference_dynamics import ReferenceArm, uarm2_reference

from uarm_control.models import (
    MODEL_NAMES,
    build_model,
    partition_terms,
    partitioned_dynamics,
)
from uarm_control.models.flexible_joint import (
    FlexibleJointParameters,
    spring_energy,
    spring_stiffness,
    spring_torque,
)

RNG = np.random.default_rng(20261214)


def random_states(n, count, spread=math.pi, speed=3.0):
    for _ in range(count):
        yield RNG.uniform(-spread, spread, n), RNG.uniform(-speed, speed, n)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_mass_matrix_symmetric_positive_definite(name):
    model = build_model(name)
    for q, _ in random_states(model.n, 500):
        M = model.mass_matrix(q)
        assert np.allclose(M, M.T, rtol=0, atol=1e-15)
        assert np.linalg.eigvalsh(M).min() > 0.0


@pytest.mark.parametrize("payload", [0.0, 0.1])
def test_uarm2_mass_matrix_matches_first_principles(payload):
    model, ref = build_model("uarm2", payload_mass=payload), uarm2_reference(payload)
    for q, _ in random_states(3, 50):
        assert np.allclose(model.mass_matrix(q), ref.mass_matrix(q), rtol=1e-8, atol=1e-10)


def test_scaled_links_match_first_principles_of_the_scaled_arm():
    """A true arm with other link masses and inertias (the sweep's perturbed rig), payload on top:
    the reference is built from the scaled Table 1 numbers directly, the payload a separate point mass."""
    from reference_dynamics import UARM2_TABLE_1, ReferenceArm
    mass_scale, inertia_scale, payload = (1.1, 0.92, 1.05), (0.8, 1.2, 1.15), 0.3
    links = [(m * a, inertia * b, length, com)
             for (m, inertia, length, com), a, b in zip(UARM2_TABLE_1, mass_scale, inertia_scale)]
    ref = ReferenceArm(links, relative=True, tip_mass=payload)
    model = build_model("uarm2", payload_mass=payload, link_mass_scale=mass_scale, link_inertia_scale=inertia_scale)
    for q, qd in random_states(3, 30):
        assert np.allclose(model.mass_matrix(q), ref.mass_matrix(q), rtol=1e-8, atol=1e-10)
        assert np.allclose(model.coriolis_vector(q, qd), ref.coriolis_vector(q, qd), rtol=1e-6, atol=1e-7)
    nominal = build_model("uarm2", link_mass_scale=(1.0, 1.0, 1.0), link_inertia_scale=None)
    assert np.array_equal(nominal.mass_matrix(np.ones(3)), build_model("uarm2").mass_matrix(np.ones(3)))
    with pytest.raises(ValueError, match="3 positive"):
        build_model("uarm2", link_mass_scale=(1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="no links to scale"):
        build_model("flexible_joint", link_inertia_scale=(1.2,))


def test_uarm2_mass_matrix_textbook_entries():
    """At q = 0 the arm is straight: M_33 = I_3 + m_3 lc_3^2 and M_11 = the inertia about joint 1."""
    M = build_model("uarm2").mass_matrix(np.zeros(3))
    (m1, I1, l1, c1), (m2, I2, l2, c2), (m3, I3, _l3, c3) = (
        (0.850, 0.0075, 0.203, 0.096), (0.850, 0.0075, 0.203, 0.096), (0.625, 0.0060, 0.203, 0.077))
    assert M[2, 2] == pytest.approx(I3 + m3 * c3**2, rel=1e-12)
    assert M[0, 0] == pytest.approx(I1 + m1 * c1**2 + I2 + m2 * (l1 + c2) ** 2 + I3 + m3 * (l1 + l2 + c3) ** 2,
                                    rel=1e-12)
    assert M[1, 2] == pytest.approx(I3 + m3 * (l2 + c3) * c3, rel=1e-12)


@pytest.mark.parametrize("name", ["uarm2", "chen2link"])
def test_mdot_minus_2c_is_skew_symmetric(name):
    model = build_model(name)
    h = 1e-6
    for q, qd in random_states(model.n, 100):
        M_dot = (model.mass_matrix(q + h * qd) - model.mass_matrix(q - h * qd)) / (2 * h)
        N = M_dot - 2.0 * model.coriolis_matrix(q, qd)
        scale = max(1.0, np.abs(M_dot).max())
        assert np.abs(N + N.T).max() < 1e-7 * scale


@pytest.mark.parametrize("payload", [0.0, 0.1])
def test_uarm2_coriolis_matches_lagrangian(payload):
    model, ref = build_model("uarm2", payload_mass=payload), uarm2_reference(payload)
    for q, qd in random_states(3, 30):
        expected = ref.coriolis_vector(q, qd)
        assert np.allclose(model.coriolis_vector(q, qd), expected, rtol=1e-6, atol=1e-7)
        assert np.allclose(model.coriolis_matrix(q, qd) @ qd, expected, rtol=1e-6, atol=1e-7)


def test_uarm2_vertical_gravity_is_gradient_of_potential():
    model, ref = build_model("uarm2", gravity=9.81), uarm2_reference(gravity=9.81)
    for q, _ in random_states(3, 30):
        assert model.potential_energy(q) == pytest.approx(ref.potential_energy(q), abs=1e-12)
        assert np.allclose(model.gravity(q), ref.gravity_vector(q), rtol=1e-7, atol=1e-8)
    assert np.all(build_model("uarm2").gravity(np.ones(3)) == 0.0)  # horizontal plane by default


def test_chen2link_matches_seed_001_printed_model():
    """Seed 001 section 4: M and G as printed; m1 = 1, m2 = 10, l1 = l2 = 1, g = 9.8."""
    m1, m2, l1, l2, g = 1.0, 10.0, 1.0, 1.0, 9.8
    model = build_model("chen2link")
    ref = ReferenceArm([(m1, 0.0, l1, l1), (m2, 0.0, l2, l2)], relative=False, zero_angle=math.pi / 2,
                       gravity=g)
    for q, qd in random_states(2, 50):
        s1, c1, s2, c2 = math.sin(q[0]), math.cos(q[0]), math.sin(q[1]), math.cos(q[1])
        printed_M = np.array([[(m1 + m2) * l1**2, m2 * l1 * l2 * (s1 * s2 + c1 * c2)],
                              [m2 * l1 * l2 * (s1 * s2 + c1 * c2), m2 * l2**2]])
        printed_G = np.array([-(m1 + m2) * l1 * g * s1, -m2 * l2 * g * s2])
        assert np.allclose(model.mass_matrix(q), printed_M, rtol=1e-12, atol=1e-12)
        assert np.allclose(model.gravity(q), printed_G, rtol=1e-12, atol=1e-12)
        # The printed first Coriolis row, and the Lagrangian second row (see docs/assumptions.md).
        coriolis = model.coriolis_vector(q, qd)
        assert coriolis[0] == pytest.approx(-m2 * l1 * l2 * (c1 * s2 - s1 * c2) * qd[1] ** 2, abs=1e-10)
        assert np.allclose(coriolis, ref.coriolis_vector(q, qd), rtol=1e-6, atol=1e-6)


def test_chen2link_true_plant_is_the_seeds_5kg_load():
    """The perturbed equation of motion of seed 001: M = [[11, 10 cos], [10 cos, 10]] for m2 = 10 ...
    and the load change to 5 kg gives m2 = 5."""
    from uarm_control.models import default_payload
    plant = build_model("chen2link", payload_mass=default_payload("chen2link"))
    M = plant.mass_matrix(np.zeros(2))
    assert M == pytest.approx(np.array([[6.0, 5.0], [5.0, 5.0]]))


def _seed_004_spring(x, p):
    """Seed 004's five-case definition of tau_s, written out case by case."""
    mk, Psi, s = (p.k_high - p.k_low) / 4, p.Psi, math.copysign(1.0, x)
    a = abs(x)
    if a <= Psi / 4:
        return p.k_low * x
    if a <= Psi / 2:
        return (p.k_low + mk) * x - s * mk * Psi / 4
    if a <= 3 * Psi / 4:
        return (p.k_low + 2 * mk) * x - s * 3 * mk * Psi / 4
    if a <= Psi:
        return (p.k_low + 3 * mk) * x - s * 3 * mk * Psi / 2
    return p.k_high * x - s * 5 * mk * Psi / 2


def test_flexible_joint_spring_matches_seed_004():
    p = FlexibleJointParameters()
    assert p.Psi == pytest.approx(220 / 60 * math.pi / 180)
    for x in np.linspace(-2.5 * p.Psi, 2.5 * p.Psi, 2001):
        assert spring_torque(x, p) == pytest.approx(_seed_004_spring(x, p), abs=1e-12)
        h = 1e-7
        assert spring_torque(x, p) == pytest.approx(
            (spring_energy(x + h, p) - spring_energy(x - h, p)) / (2 * h), abs=1e-5)
    assert spring_stiffness(0.0, p) == p.k_low
    assert spring_stiffness(3 * p.Psi, p) == pytest.approx(p.k_high)


def test_flexible_joint_equations_of_motion_seed_004():
    """Eq. 17: qdd_a = (tau_s + d (qd_m - qd_a)) / J_a, qdd_m = (u - tau_s - d(qd_m - qd_a) - f_m qd_m) / J_m."""
    model = build_model("flexible_joint")
    p = model.parameters
    for q, qd in random_states(2, 50, spread=0.2):
        u = RNG.uniform(-20, 20)
        tau_s = _seed_004_spring(q[1] - q[0], p)
        expected = [(tau_s + p.d * (qd[1] - qd[0])) / p.J_a,
                    (u - tau_s - p.d * (qd[1] - qd[0]) - p.f_m * qd[1]) / p.J_m]
        assert np.allclose(model.forward_dynamics(q, qd, [0.0, u]), expected, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_scalar_kernel_equals_array_path(name):
    model = build_model(name)
    for q, qd in random_states(model.n, 50):
        M, b = model.mass_matrix_and_bias(q, qd)
        M_list, b_list = model.mass_matrix_and_bias_lists(q.tolist(), qd.tolist())
        assert np.allclose(M_list, M, rtol=1e-13, atol=1e-15)
        assert np.allclose(b_list, b, rtol=1e-12, atol=1e-13)
        assert np.allclose(b, model.coriolis_vector(q, qd) + model.gravity(q) + model.friction(qd))


def test_partitioned_dynamics_reproduces_eq_2():
    """For any passive acceleration, the active torque of eq. 3 makes the passive row of eq. 2 zero."""
    model = build_model("uarm2")
    for q, qd in random_states(3, 100):
        qd = qd.copy()
        qd[2] = 0.0  # joint 3 locked (phase 1 of APA)
        part = partitioned_dynamics(model, q, qd, active=[0], passive=[1])
        qdd_u = RNG.uniform(-10, 10, 1)
        tau_a = part.M_bar @ qdd_u + part.b_bar
        # Solve the free (joint 1, joint 2) dynamics with that torque, passive torque zero.
        M, b = model.mass_matrix(q), model.bias(q, qd)
        free = [0, 1]
        qdd = np.linalg.solve(M[np.ix_(free, free)], np.array([tau_a[0], 0.0]) - b[free])
        assert qdd[1] == pytest.approx(qdd_u[0], rel=1e-9, abs=1e-9)
        assert part.controlled == (1,) and part.active == (0,)
        M21 = M[1, 0]
        assert part.coupling_sigma_min == pytest.approx(abs(M21))
        # M_bar = -det(M_ff) / M_21 for one active and one passive joint
        assert part.M_bar[0, 0] == pytest.approx(-np.linalg.det(M[np.ix_(free, free)]) / M21, rel=1e-10)


def test_partitioned_dynamics_fully_actuated_reduced_model():
    model = build_model("uarm2")
    q, qd = np.array([0.5, 0.35, -0.2]), np.array([0.3, 0.0, -0.4])
    part = partitioned_dynamics(model, q, qd, active=[0, 2], passive=[])
    M, b = model.mass_matrix(q), model.bias(q, qd)  # qd[1] = 0: joint 2 braked
    assert np.allclose(part.M_bar, M[np.ix_([0, 2], [0, 2])])
    assert np.allclose(part.b_bar, b[[0, 2]])
    assert part.controlled == (0, 2) and math.isinf(part.coupling_sigma_min)


def test_partition_rejects_bad_splits():
    M, b = np.eye(3), np.zeros(3)
    with pytest.raises(ValueError, match="as many active"):
        partition_terms(M, b, active=[0, 2], passive=[1])
    with pytest.raises(ValueError, match="twice"):
        partition_terms(M, b, active=[0], passive=[0])
    with pytest.raises(ValueError, match="singular"):
        partition_terms(M, b, active=[0], passive=[1])  # M_ua = 0: no coupling at all


def test_tip_payload_adds_a_point_mass():
    """The payload's kinetic energy equals that of a point mass at the tip (reference adds it separately)."""
    model = build_model("uarm2", payload_mass=0.25)
    ref = uarm2_reference(payload=0.25)
    for q, _ in random_states(3, 20):
        assert np.allclose(model.mass_matrix(q), ref.mass_matrix(q), rtol=1e-8, atol=1e-10)
    with pytest.raises(ValueError):
        build_model("uarm2", payload_mass=-1.0)
    with pytest.raises(ValueError, match="unknown model"):
        build_model("puma560")
