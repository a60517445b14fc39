"""Seed 001's law (eq. 57) and the tracking experiment, without ROS, against independent facts."""
from __future__ import annotations

import math

import numpy as np
import pytest

from uarm_control import seed001
from uarm_control.contract import Phase
from uarm_control.experiment import ExperimentParameters, build_experiment, run_loop
from uarm_control.laws.parameters import tracking_program_from
from uarm_control.laws.tracking import (
    QuinticMove,
    ReferenceModel,
    RoboticHinfLaw,
    TrackingProgram,
)
from uarm_control.models import build_model
from uarm_control.synthesis.robotic_hinf import robotic_hinf_design

RNG = np.random.default_rng(21)
R_DRIVE, Q0 = np.array(seed001.REFERENCE_DRIVE), np.array(seed001.REFERENCE_INITIAL_POSITIONS)


def test_the_reference_model_as_read_is_the_sinusoid_about_r():
    """K_p = I, K_v = 0, K_r = I: q_r = r + (q_r(0) − r) cos t (solved by hand)."""
    model = ReferenceModel(1.0, 0.0, 1.0, R_DRIVE, Q0)
    for t in (0.0, 0.001, 1.234, 3.0, 6.283, 9.999, 0.0005):  # on and off the period grid
        q, qd = model.evaluate(t)
        np.testing.assert_allclose(q, R_DRIVE + (Q0 - R_DRIVE) * math.cos(t), atol=1e-9)
        np.testing.assert_allclose(qd, -(Q0 - R_DRIVE) * math.sin(t), atol=1e-9)


def test_the_printed_gains_give_no_sinusoid():
    """As printed (K_p = 0, K_v = I): q̇_r = r (1 − e^{−t}), q_r = q_r(0) + r (t − 1 + e^{−t}): a drift."""
    model = ReferenceModel(0.0, 1.0, 1.0, R_DRIVE, Q0)
    q, qd = model.evaluate(8.0)
    np.testing.assert_allclose(qd, R_DRIVE * (1 - math.exp(-8.0)), atol=1e-9)
    np.testing.assert_allclose(q, Q0 + R_DRIVE * (8.0 - 1 + math.exp(-8.0)), atol=1e-9)


def test_an_unstable_reference_model_is_refused():
    with pytest.raises(ValueError, match="unstable"):
        ReferenceModel(-1.0, 0.0, 1.0, R_DRIVE, Q0)


def _random_state(n):
    return (RNG.uniform(-2, 2, n), RNG.uniform(-1, 1, n), RNG.uniform(-2, 2, n), RNG.uniform(-1, 1, n),
            RNG.uniform(-1, 1, n))


@pytest.mark.parametrize("model_name", ["chen2link", "uarm2"])
def test_the_law_makes_the_error_dynamics_of_eq_12(model_name):
    """With the perfect model: M_0 ż̃₁ + C_0 z̃₁ = u*, z̃₁ = T11 q̃̇ + T12 q̃, u* = −R⁻¹ z̃₁ — checked by
    applying τ* to the model's own forward dynamics (not the law's algebra)."""
    model = build_model(model_name)
    n = model.n
    R = np.diag(RNG.uniform(0.01, 0.1, n))
    design = robotic_hinf_design(1.0, R, Q=np.diag(RNG.uniform(0.5, 2.0, 2 * n)))
    law = RoboticHinfLaw(model, design)
    for _ in range(5):
        q, qd, q_r, qd_r, qdd_r = _random_state(n)
        tau, u = law.torque(q, qd, q_r, qd_r, qdd_r)
        qdd = model.forward_dynamics(q, qd, tau)
        z1 = design.T11 @ (qd - qd_r) + design.T12 @ (q - q_r)
        z1_rate = design.T11 @ (qdd - qdd_r) + design.T12 @ (qd - qd_r)
        np.testing.assert_allclose(u, -np.linalg.solve(R, z1), atol=1e-10)
        residual = model.mass_matrix(q) @ z1_rate + model.coriolis_matrix(q, qd) @ z1 - np.array(u)
        assert np.abs(residual).max() < 1e-9 * max(1.0, np.abs(tau).max())


def test_with_scalar_weights_gamma_does_not_change_the_torque():
    """Q = I, R = r I: T11 = T12 = ρ I cancels in eq. 57, so γ drops out (Remark 6 shows the
    torque with ρ gone): case 4's torque equals Johansson's law with case 4's R."""
    model = build_model("chen2link")
    a = RoboticHinfLaw(model, robotic_hinf_design(0.05, 0.002 * np.eye(2), Q=np.eye(4)))
    b = RoboticHinfLaw(model, robotic_hinf_design(math.inf, 0.002 * np.eye(2), Q=np.eye(4)))
    for _ in range(5):
        state = _random_state(2)
        np.testing.assert_allclose(a.torque(*state)[0], b.torque(*state)[0], rtol=1e-12, atol=1e-9)


def test_the_value_function_decreases_along_the_perfect_model_closed_loop():
    """Lemma 1: with the perfect model and no disturbance, dV/dt = −½ x̃ᵀ(Q + T0ᵀB(R⁻¹ − γ⁻²)BᵀT0)x̃ < 0."""
    parameters = ExperimentParameters(
        plant={"model": "chen2link", "joint_names": ["joint1", "joint2"], "configuration": "AA", "ideal": True,
               "gravity": 9.8, "payload_mass": 0.0, "initial_positions": list(seed001.INITIAL_POSITIONS),
               "torque_limit": [1e6, 1e6]},
        controller={"law": "chen_hinf", "model": "chen2link", "hinf_gamma": 1.0, "hinf_R": [0.04],
                    "reference": "reference_model", "final_time": 6.0},
        disturbance={"profile": "none"})
    parts = build_experiment(parameters)
    run = run_loop(parts.sim, parts.program, parts.disturbance)
    reference = ReferenceModel(1.0, 0.0, 1.0, R_DRIVE, Q0)
    V = np.array([parts.program.law.value_function(q, qd, *reference.evaluate(t))
                  for t, q, qd in zip(run.time, run.position, run.velocity)])
    assert V[0] > 10.0 and V[-1] < 1e-3 * V[0]
    assert np.all(np.diff(V) < 0.0), f"V rose at {np.flatnonzero(np.diff(V) >= 0)[:5]}"


def test_the_tracking_experiment_reports_its_phases():
    model = build_model("chen2link")
    law = RoboticHinfLaw(model, robotic_hinf_design(math.inf, 0.09 * np.eye(2), Q=np.eye(4)))
    experiment = TrackingProgram(model, law, lambda q0, qd0: QuinticMove(q0, [0.5, 0.5], 1.0, qd0), 2.0)
    assert experiment.phase == Phase.IDLE and experiment.brake_joints == ()
    out = experiment.step(10.0, [0.0, 0.0], [0.0, 0.0])  # starts here: its t = 0
    assert (out.phase == Phase.PHASE1 and out.reference_joints == ("joint1", "joint2")
            and out.reference_position == [0.0, 0.0])
    assert experiment.step(10.5, [0.2, 0.2], [0.0, 0.0]).reference_position == pytest.approx([0.25, 0.25])
    assert experiment.step(12.0, [0.5, 0.5], [0.0, 0.0]).phase == Phase.DONE


@pytest.mark.parametrize("values, message", [
    ({"model": "chen2link", "targets_deg": [1.0, 2.0, 3.0]}, "targets_deg needs 2"),
    ({"reference": "spline"}, "reference must be one of"),
    ({"design_case": "case1"}, "design_case needs design_file"),
    ({"hinf_gamma": 0.1, "hinf_R": [0.04]}, "eq. 56"),
    ({"hinf_R": [0.04, 0.05]}, "hinf_R needs"),
    ({"move_duration": 0.0}, "move_duration"),
])
def test_bad_chen_hinf_parameters_are_refused_with_a_reason(values, message):
    _, controller, _ = ExperimentParameters(controller={"law": "chen_hinf", **values}).complete()
    with pytest.raises(ValueError, match=message):
        tracking_program_from(controller)
