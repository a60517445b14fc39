"""The rig's hardware effects (issue 10): stiction, friction's energy, encoder noise, command delay,
torque lag, deadzone and the disturbance through the amplifier — each against a physical fact."""
from __future__ import annotations

import math

import numpy as np
import pytest

from uarm_control.experiment import ExperimentParameters, run_without_ros
from uarm_control.sim.actuator import deadzone
from uarm_control.sim.config import RigConfig
from uarm_control.sim.friction import StickSlipFriction
from uarm_control.sim.parameters import plant_parameter_defaults, rig_from
from uarm_control.sim.rig import RigSimulator

SINGLE = dict(payload_mass=0.0, encoder_resolution=0.0, velocity_from_encoder=False, brake_engage_delay=0.0,
              brake_release_delay=0.0, friction_viscous=(0.0,))


def _joint1_only(**config) -> RigSimulator:
    """The UArm II with joints 2 and 3 braked: joint 1 alone, a single rotating inertia."""
    return RigSimulator(RigConfig(**{**SINGLE, **config}), configuration="AAA", brakes_engaged=["joint2", "joint3"])


def test_below_its_static_level_a_joint_stays_bit_constant_and_above_it_moves():
    sim = _joint1_only(friction_coulomb=(0.05,), friction_static=(0.12,))
    sim.set_state([0.3, 0.0, 0.0], [0.0, 0.0, 0.0])
    for _ in range(2000):
        sim.advance([0.119, 0.0, 0.0])
    assert sim.q[0] == 0.3 and sim.qd[0] == 0.0                      # stuck: to the bit, no creep
    sim.advance([0.121, 0.0, 0.0])
    assert sim.qd[0] > 0.0 and sim.q[0] > 0.3                        # broke away


def test_a_sliding_joint_decelerates_at_its_coulomb_level_and_then_sticks():
    """Constant friction F_c on an inertia I coasting at v0: it stops after exactly I v0 / F_c and
    travels I v0² / (2 F_c); then it stays put (no reversal, no creep)."""
    sim = _joint1_only(friction_coulomb=(0.05,), friction_static=(0.05,))
    inertia = float(sim.model.mass_matrix(np.zeros(3))[0, 0])
    v0 = 1.0
    sim.set_state([0.0, 0.0, 0.0], [v0, 0.0, 0.0])
    stop_time = inertia * v0 / 0.05
    steps = 0
    while sim.qd[0] != 0.0:
        sim.advance([0.0, 0.0, 0.0])
        steps += 1
    assert steps * sim.period == pytest.approx(stop_time, abs=sim.period)
    assert sim.q[0] == pytest.approx(inertia * v0 ** 2 / (2 * 0.05), rel=1e-9)
    q_stop = sim.q[0]
    for _ in range(500):
        sim.advance([0.0, 0.0, 0.0])
    assert sim.q[0] == q_stop and sim.qd[0] == 0.0


def test_friction_never_adds_energy():
    sim = RigSimulator(RigConfig(payload_mass=0.0, friction_viscous=(0.002,), friction_coulomb=(0.03, 0.01, 0.03),
                                 friction_static=(0.06, 0.02, 0.05), encoder_resolution=0.0),
                       configuration="PPP")
    sim.set_state([0.2, -0.4, 0.9], [2.0, -3.0, 1.5])
    energy = sim.total_energy()
    for _ in range(60000):  # no input, horizontal arm: the (kinetic) energy may only fall
        sim.advance([0.0, 0.0, 0.0])
        now = sim.total_energy()
        assert now <= energy + 1e-12
        energy = now
        if not sim.qd.any():
            break
    assert energy == 0.0 and np.all(sim.qd == 0.0)                  # everything came to rest exactly


def test_stribeck_curve_falls_from_static_to_coulomb():
    f = StickSlipFriction((0.0,), (0.05,), (0.12,), 0.02)
    assert f.sliding_torque(0, 0.0, 1.0) == pytest.approx(0.12)
    assert f.sliding_torque(0, 0.02, 1.0) == pytest.approx(0.05 + 0.07 * math.exp(-1.0))
    assert f.sliding_torque(0, -1.0, -1.0) == pytest.approx(-0.05)
    with pytest.raises(ValueError, match="friction_static"):
        StickSlipFriction((0.0,), (0.05,), (-1.0,), 0.02)


def test_the_passive_joint_has_friction_too():
    """Joint 1 swings passive joint 2 through the coupling; with a static level on joint 2 larger than
    the coupling torque, joint 2 does not move relative to link 1."""
    sticky = RigSimulator(RigConfig(**{**SINGLE, "friction_coulomb": (0.0, 0.5, 0.0),
                                       "friction_static": (0.0, 0.5, 0.0)}),
                          configuration="APA", brakes_engaged=["joint3"])
    loose = RigSimulator(RigConfig(**{**SINGLE, "friction_coulomb": (0.0,)}), configuration="APA",
                         brakes_engaged=["joint3"])
    for sim in (sticky, loose):
        for _ in range(300):
            sim.advance([0.2, 0.0, 0.0])
    assert sticky.q[1] == 0.0 and abs(loose.q[1]) > 1e-3


def test_the_same_noise_seed_gives_the_same_run_and_the_noise_has_its_standard_deviation():
    def readings(seed, sigma=2e-4):
        sim = RigSimulator(RigConfig(encoder_noise=sigma, noise_seed=seed, encoder_resolution=0.0), configuration="PPP")
        return np.array([sim.step([0.0, 0.0, 0.0]).position for _ in range(20000)])
    a, b, c = readings(3), readings(3), readings(4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert a.std(axis=0) == pytest.approx([2e-4] * 3, rel=0.03)       # the joints do not move
    assert abs(np.corrcoef(a[:-1, 0], a[1:, 0])[0, 1]) < 0.03           # white


def test_quantized_noise_reads_whole_counts():
    res = 2 * math.pi / 4096
    sim = RigSimulator(RigConfig(encoder_noise=3e-4, encoder_resolution=res), configuration="PPP")
    q = np.array([sim.step([0.0, 0.0, 0.0]).position for _ in range(500)])
    assert np.allclose(q / res, np.round(q / res), atol=1e-9) and len(np.unique(q[:, 0])) > 1


@pytest.mark.parametrize("delay", [1, 3, 20])
def test_a_command_delay_of_d_periods_shifts_the_response_by_exactly_d_steps(delay):
    def response(d):
        sim = _joint1_only(friction_coulomb=(0.0,), command_delay=d)
        return np.array([sim.step([0.1 if k >= 5 else 0.0, 0.0, 0.0]).position[0] for k in range(200)])
    base, shifted = response(0), response(delay)
    assert np.array_equal(shifted[delay:], base[:-delay]) and np.all(shifted[:delay + 5] == 0.0)


def test_the_torque_lag_is_first_order_with_its_time_constant():
    sim = _joint1_only(friction_coulomb=(0.0,), actuator_time_constant=0.02)
    effort = np.array([sim.step([1.0, 0.0, 0.0]).effort[0] for _ in range(200)])
    t_end = np.arange(1, 201) * 1e-3   # mean over period k of 1 − e^{−t/T}
    exact = 1.0 - 0.02 / 1e-3 * (np.exp(-(t_end - 1e-3) / 0.02) - np.exp(-t_end / 0.02))
    assert np.allclose(effort, exact, atol=1e-12)


def test_the_deadzone_removes_its_width():
    assert (deadzone(0.05, 0.1) == 0.0 and deadzone(0.3, 0.1) == pytest.approx(0.2)
            and deadzone(-0.3, 0.1) == pytest.approx(-0.2))
    sim = _joint1_only(friction_coulomb=(0.0,), amplifier_deadzone=(0.1,))
    assert sim.step([0.05, 0.0, 0.0]).effort[0] == 0.0 and sim.step([0.5, 0.0, 0.0]).effort[0] == pytest.approx(0.4)


def test_a_motor_input_disturbance_saturates_with_the_command_and_appears_in_effort():
    motor = _joint1_only(friction_coulomb=(0.0,), disturbance_input="motor", torque_limit=(2.0,))
    external = _joint1_only(friction_coulomb=(0.0,), disturbance_input="external", torque_limit=(2.0,))
    m = motor.step([1.5, 0.0, 0.0], [1.0, 0.0, 0.0])
    e = external.step([1.5, 0.0, 0.0], [1.0, 0.0, 0.0])
    assert m.effort[0] == 2.0 and e.effort[0] == 1.5                    # saturated sum vs the command alone
    assert motor.qd[0] == pytest.approx(external.qd[0] * 2.0 / 2.5)     # 2 N·m vs 2.5 N·m on the same inertia
    off = RigSimulator(RigConfig(**{**SINGLE, "disturbance_input": "motor"}), configuration="PPP",
                       brakes_engaged=["joint2", "joint3"])
    assert off.step([0.0] * 3, [1.0, 0.0, 0.0]).effort[0] == 0.0 and off.qd[0] == 0.0  # no motor, no torque


def test_the_new_parameters_are_checked_with_their_names():
    values = plant_parameter_defaults()
    for name, bad, words in (("command_delay", 1.5, "whole number"), ("disturbance_input", "side", "disturbance_input"),
                             ("actuator_time_constant", -1.0, "actuator_time_constant"),
                             ("encoder_noise", -1.0, "encoder_noise"), ("amplifier_deadzone", [-0.1] * 3, "deadzone"),
                             ("friction_static", [-1.0] * 3, "friction_static")):
        with pytest.raises(ValueError, match=words):
            rig_from({**values, name: bad})


def test_the_experiment_runs_on_an_unkind_rig_and_stays_reproducible():
    plant = {"configuration": "APA", "brakes_engaged": "joint3", "friction_coulomb": [0.06, 0.005, 0.06],
             "friction_static": [0.1, 0.01, 0.1], "encoder_resolution": 2 * math.pi / 4096, "encoder_noise": 2e-4,
             "noise_seed": 5, "command_delay": 2, "actuator_time_constant": 0.005, "disturbance_input": "motor"}
    params = ExperimentParameters(plant=plant, disturbance={"profile": "td1"})
    a, b = run_without_ros(params), run_without_ros(params)
    assert np.array_equal(a.position, b.position) and np.all(np.isfinite(a.position))
    # joint 3 (braked until 2 s) with 0.1 N·m of stiction moves only if its motor ever pushes harder
    released = a.time > 2.1
    assert (np.abs(a.effort[released, 2]).max() > 0.1) == bool(np.any(a.position[released, 2] != a.position[0, 2]))


def test_computed_torque_is_held_by_stiction_its_feedback_cannot_overcome():
    """A finding, not a defect: with 0.1 N·m of static friction on joint 3 the computed-torque law
    (no friction compensation) never commands more than 0.066 N·m there, so joint 3 stays at 0°."""
    plant = {"configuration": "APA", "brakes_engaged": "joint3", "friction_coulomb": [0.06, 0.005, 0.06],
             "friction_static": [0.1, 0.01, 0.1]}
    run = run_without_ros(ExperimentParameters(plant=plant))
    assert np.abs(run.effort[run.time > 2.1, 2]).max() < 0.1 and np.all(run.position[:, 2] == 0.0)
