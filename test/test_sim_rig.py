"""The rig core without ROS: integrator accuracy, energy, brakes, motors, sensors, bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest
from reference_dynamics import uarm2_reference
from scipy.integrate import solve_ivp

from uarm_control.models.flexible_joint import (
    FlexibleJointModel,
    FlexibleJointParameters,
)
from uarm_control.sim.config import DEFAULT_ENCODER_RESOLUTION, RigConfig
from uarm_control.sim.nonidealities import filtered_velocity, quantize
from uarm_control.sim.rig import RigSimulator, solve_spd

RNG = np.random.default_rng(7)


def driven(t):
    return np.array([0.4 * math.sin(7 * t) + 0.1, -0.3 * math.cos(5 * t), 0.08 * math.sin(13 * t)])


def test_fixed_step_matches_adaptive_integration_within_1e6_rad():
    """ideal: positions after 1 s agree with DOP853 (rtol 1e-12) of the same model under the same ZOH input."""
    q0 = np.array([0.3, -0.5, 1.0])
    sim = RigSimulator(RigConfig(ideal=True), configuration="AAA", initial_positions=q0)
    ref = uarm2_reference()
    x = np.r_[q0, np.zeros(3)]
    for k in range(1000):
        tau = driven(k * sim.period)
        sim.step(tau)
        sol = solve_ivp(lambda t, s, tau=tau: np.r_[s[3:], sim.model.forward_dynamics(s[:3], s[3:], tau)],
                        (0.0, sim.period), x, method="DOP853", rtol=1e-12, atol=1e-13)
        x = sol.y[:, -1]
    assert np.abs(sim.q - x[:3]).max() < 1e-6
    assert np.abs(sim.qd - x[3:]).max() < 1e-5
    # and the model integrated is the physical one (independent Lagrangian reference)
    assert np.allclose(ref.acceleration(sim.q, sim.qd, driven(1.0)),
                       sim.model.forward_dynamics(sim.q, sim.qd, driven(1.0)), rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("model, q0, qd0", [
    ("uarm2", [0.2, -0.4, 0.9], [2.0, -3.0, 4.0]),
    ("chen2link", [0.3, -0.2], [0.5, -0.5]),
])
def test_energy_conserved_without_friction_or_input(model, q0, qd0):
    sim = RigSimulator(RigConfig(model=model, ideal=True), initial_positions=q0)
    sim.set_state(q0, qd0)
    e0 = sim.total_energy()
    zero = np.zeros(sim.n)
    worst = 0.0
    for _ in range(2000):  # 2 s
        sim.step(zero)
        worst = max(worst, abs(sim.total_energy() - e0))
    assert worst / abs(e0) < 1e-6


@pytest.mark.parametrize("deflection", [0.01, 0.05, 0.2, 0.3])
def test_energy_conserved_flexible_joint_without_damping(deflection):
    """Across the spring's kinks too: the simulator steps onto every breakpoint crossing."""
    conservative = FlexibleJointModel(FlexibleJointParameters(d=0.0, f_m=0.0))
    sim = RigSimulator(RigConfig(model="flexible_joint", ideal=True), model=conservative)
    sim.set_state([0.0, deflection], [0.0, 0.0])  # up to 4.7 Psi: through all five segments
    e0 = sim.total_energy()
    for _ in range(2000):
        sim.step(np.zeros(2))
    assert abs(sim.total_energy() - e0) / e0 < 1e-6


def test_friction_dissipates_energy():
    sim = RigSimulator(RigConfig(payload_mass=0.0, friction_viscous=(0.005,), friction_coulomb=(0.02,)),
                       configuration="AAA")
    sim.set_state([0.0, 0.0, 0.0], [1.0, -1.0, 2.0])
    energies = []
    for _ in range(500):
        sim.step(np.zeros(3))
        energies.append(sim.total_energy())
    assert np.all(np.diff(energies) <= 1e-15)
    assert energies[-1] < 0.9 * energies[0]


def test_braked_joint_does_not_move_while_others_are_driven():
    sim = RigSimulator(RigConfig(), configuration="AAA", brakes_engaged=["joint2"],
                       initial_positions=[0.1, 0.7, -0.3])
    held = sim.q[1]
    for k in range(2000):
        sim.step(driven(k * sim.period) * 3.0, disturbance=[0.0, 0.5, 0.0])
        assert sim.q[1] == held and sim.qd[1] == 0.0  # to the bit
    assert abs(sim.q[0] - 0.1) > 0.1 and abs(sim.q[2] + 0.3) > 0.1  # the others did move


def test_brake_engagement_on_moving_joint_is_an_inelastic_stop():
    sim = RigSimulator(RigConfig(ideal=True), configuration="AAA", initial_positions=[0.2, 0.5, -0.4])
    sim.set_state(sim.q, [1.5, -2.0, 3.0])
    q, qd_before = sim.q, sim.qd
    M = sim.model.mass_matrix(q)
    e_before = sim.total_energy()
    sim.request_brake(1, True)  # ideal: no delay, engages now
    assert sim.brake_state(1)
    qd_after = sim.qd
    assert qd_after[1] == 0.0
    free = [0, 2]
    # generalized momenta of the free joints are conserved
    assert np.allclose((M @ qd_after)[free], (M @ qd_before)[free], rtol=1e-12, atol=1e-12)
    loss = e_before - sim.total_energy()
    assert loss > 0.0 and sim.brake_energy_loss == pytest.approx(loss)
    # the loss is the kinetic energy of the velocity jump (inelastic impact)
    jump = qd_before - qd_after
    assert loss == pytest.approx(0.5 * jump @ M @ jump, rel=1e-9)


def test_brake_delay_in_plant_time():
    cfg = RigConfig(brake_engage_delay=0.015, brake_release_delay=0.010)
    sim = RigSimulator(cfg, configuration="APA")
    for _ in range(5):
        sim.step([0.5, 0.0, 0.0])
    t_request = sim.time
    eta = sim.request_brake(1, True)
    assert eta == pytest.approx(t_request + 0.015)
    steps = 0
    while not sim.brake_state(1):
        assert sim.brake_pending(1)
        sim.step([0.5, 0.0, 0.0])
        steps += 1
    assert steps == 15  # 15 ms at 1 kHz
    sim.request_brake(1, False)
    steps = 0
    while sim.brake_state(1):
        sim.step([0.5, 0.0, 0.0])
        steps += 1
    assert steps == 10


def test_passive_joint_gets_no_motor_torque():
    a = RigSimulator(RigConfig(), configuration="APA", initial_positions=[0.0, 0.2, 0.0])
    b = RigSimulator(RigConfig(), configuration="APA", initial_positions=[0.0, 0.2, 0.0])
    for k in range(500):
        tau = driven(k * 1e-3)
        ma = a.step(tau)
        mb = b.step([tau[0], 1e6 * (-1) ** k, tau[2]])  # a huge command on the passive joint
        assert ma.effort[1] == 0.0 and mb.effort[1] == 0.0
    assert np.array_equal(a.q, b.q) and np.array_equal(a.qd, b.qd)


def test_motor_disable_makes_an_active_joint_passive():
    sim = RigSimulator(RigConfig(), configuration="AAA")
    assert sim.step([1.0, 1.0, 1.0]).effort.tolist() == [1.0, 1.0, 1.0]
    sim.set_motor(0, False)
    assert sim.step([1.0, 1.0, 1.0]).effort.tolist() == [0.0, 1.0, 1.0]


def test_torque_saturation():
    sim = RigSimulator(RigConfig(torque_limit=(2.0,)), configuration="AAA")
    assert sim.step([5.0, -7.0, 1.5]).effort.tolist() == [2.0, -2.0, 1.5]
    assert np.isinf(RigSimulator(RigConfig(ideal=True), configuration="AAA").torque_limit).all()


def test_encoder_quantization_and_velocity_estimate():
    sim = RigSimulator(RigConfig(), configuration="AAA")
    res = DEFAULT_ENCODER_RESOLUTION
    T = sim.period
    a = math.exp(-2.0 * math.pi * 100.0 * T)  # the 100-Hz first-order filter of the rig's velocity estimate
    # a backward difference lags a ramp by T/2, the filter by a T / (1 - a); the quantization errors
    # (each within res/2) reach the filtered difference through (1 - a)/T (e_k - (1 - a) sum a^j e_k-1-j),
    # so at most (1 - a) res / T: 0.057 rad/s here
    lag, noise = T / 2 + a * T / (1 - a), (1 - a) * res / T
    previous = sim.qd.copy()
    worst = 0.0
    for k in range(300):
        m = sim.step([0.3, 0.1, 0.05])
        counts = m.position / res
        assert np.allclose(counts, np.round(counts), atol=1e-6)
        assert np.abs(m.position - sim.q).max() <= res / 2 + 1e-15
        accel = (sim.qd - previous) / T
        previous = sim.qd.copy()
        if k >= 50:  # a^50 = 2e-14: the start transient is gone
            worst = max(worst, np.abs(m.velocity - (sim.qd - accel * lag)).max())
    assert np.abs(sim.qd).max() > 1.0
    assert worst <= noise + 2e-3  # + the jerk's share of the lag
    assert worst > 0.2 * noise     # the quantization is visible: the estimate is not the true velocity


def test_velocity_filter_tracks_a_ramp():
    alpha = math.exp(-2.0 * math.pi * 100.0 * 1e-3)  # 100 Hz at 1 kHz
    v, previous = [0.0], [0.0]
    for k in range(1, 200):
        reading = [0.5 * k * 1e-3]
        v, previous = filtered_velocity(alpha, 1e3, v, reading, previous), reading
    assert v[0] == pytest.approx(0.5, rel=1e-9)  # 1 - alpha**199 of the slope: 0.5 to 1e-9
    assert quantize(np.array([0.26]), 0.1)[0] == pytest.approx(0.3)


def test_ideal_turns_every_nonideality_off():
    cfg = RigConfig(ideal=True).effective()
    assert cfg.payload_mass == 0.0 and cfg.encoder_resolution == 0.0
    assert cfg.brake_engage_delay == cfg.brake_release_delay == 0.0
    assert not cfg.velocity_from_encoder and math.isinf(cfg.torque_limit[0])
    sim = RigSimulator(RigConfig(ideal=True), configuration="AAA")
    assert sim.friction.is_zero
    m = sim.step([0.3, 0.2, 0.1])
    assert np.array_equal(m.position, sim.q) and np.array_equal(m.velocity, sim.qd)


def test_bad_inputs_raise_and_change_nothing():
    sim = RigSimulator(RigConfig(), configuration="APA")
    sim.step([0.1, 0.0, 0.1])
    q, qd, k = sim.q, sim.qd, sim.step_index
    for bad in ([0.1, 0.2], [0.1, 0.2, 0.3, 0.4], [0.1, math.nan, 0.1], [math.inf, 0.0, 0.0]):
        with pytest.raises(ValueError):
            sim.step(bad)
    with pytest.raises(ValueError):
        sim.step([0.0, 0.0, 0.0], disturbance=[math.nan, 0.0, 0.0])
    assert np.array_equal(sim.q, q) and np.array_equal(sim.qd, qd) and sim.step_index == k
    with pytest.raises(ValueError, match="configuration"):
        RigSimulator(RigConfig(), configuration="APX")
    with pytest.raises(KeyError, match="joint9"):
        RigSimulator(RigConfig(), brakes_engaged=["joint9"])
    with pytest.raises(ValueError, match="substeps"):
        RigConfig(substeps=0)


def test_reset_restores_the_configured_state():
    sim = RigSimulator(RigConfig(), configuration="APA", brakes_engaged=["joint3"], initial_positions=[0.1, 0.2, 0.3])
    for _ in range(50):
        sim.step([1.0, 0.0, 1.0])
    sim.set_motor(0, False)
    sim.request_brake(1, True)
    sim.reset()
    assert sim.step_index == 0 and sim.q.tolist() == [0.1, 0.2, 0.3] and sim.qd.tolist() == [0.0] * 3
    assert sim.held.tolist() == [False, False, True] and sim.motor_mask.tolist() == [1.0, 0.0, 1.0]
    assert not sim.brake_pending(1)


def test_solve_spd_against_numpy():
    for n in (1, 2, 3, 5):
        A = RNG.normal(size=(n, n))
        A = A @ A.T + n * np.eye(n)
        b = RNG.normal(size=n)
        assert np.allclose(solve_spd(A.tolist(), b.tolist()), np.linalg.solve(A, b), rtol=1e-12)
    with pytest.raises(np.linalg.LinAlgError):
        solve_spd([[1.0, 2.0], [2.0, 1.0]], [1.0, 1.0])


@pytest.mark.parametrize("model", ["uarm2", "chen2link", "flexible_joint"])
def test_the_plant_nodes_defaults_are_the_rigs_own(model):
    """One default per parameter: the node's declared defaults make the rig a bare RigConfig makes."""
    import dataclasses

    from uarm_control.sim.parameters import plant_parameter_defaults, rig_from
    from uarm_control.sim.params import rig_params

    declared = rig_from(plant_parameter_defaults(model)).params
    bare = rig_params(RigConfig(model=model))
    fields = [f.name for f in dataclasses.fields(bare) if f.name not in ("config", "model")]
    assert {f: getattr(declared, f) for f in fields} == {f: getattr(bare, f) for f in fields}
    q = np.linspace(0.1, 0.4, bare.n)
    assert np.array_equal(declared.model.mass_matrix(q), bare.model.mass_matrix(q))


def test_the_parameters_are_frozen_and_the_state_is_in_the_kernels_layout():
    import dataclasses

    from uarm_control import kernels

    sim = RigSimulator(RigConfig(), configuration="AAA")
    with pytest.raises(dataclasses.FrozenInstanceError):
        sim.params.substeps = 3  # type: ignore[misc]
    for _ in range(5):
        sim.step([0.2, -0.1, 0.05])
    s, m = sim.state.s, sim.measurement()
    assert s.size == kernels.S_SIZE
    assert s[kernels.S_Q:kernels.S_Q + 3].tolist() == sim.q.tolist() and sim.q.any()
    assert s[kernels.S_POS:kernels.S_POS + 3].tolist() == m.position.tolist()
    assert s[kernels.S_APPLIED:kernels.S_APPLIED + 3].tolist() == m.effort.tolist() == [0.2, -0.1, 0.05]
