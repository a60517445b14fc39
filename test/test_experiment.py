"""The ROS-free experiment (``uarm_control.experiment``) and the parameters it shares with the nodes."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from uarm_control.contract import CONTROLLER_NODE, DISTURBANCE_NODE, PLANT_NODE, params_for
from uarm_control.experiment import (
    ExperimentParameters,
    build_experiment,
    run_loop,
    run_without_ros,
)
from uarm_control.harness.config import config_dir, experiment_parameters
from uarm_control.laws import ApaProgram, GatedDisturbance, default_gains, tau_d1
from uarm_control.laws.parameters import apa_program_from, gated_disturbance_from
from uarm_control.models import build_model
from uarm_control.sim.config import RigConfig
from uarm_control.sim.rig import RigSimulator


def shipped(node: str, name: str) -> dict:
    return params_for(yaml.safe_load((config_dir() / name).read_text()), node)


def test_node_defaults_equal_the_shipped_params_files_but_for_the_braked_joint():
    """README: config/plant.yaml holds the values of seed 000's experiment, which differ from the
    defaults in code only in brakes_engaged: joint3; the controller's and disturbance's files are
    the defaults."""
    plant, controller, disturbance = ExperimentParameters().complete()
    for key, value in shipped(PLANT_NODE, "plant.yaml").items():
        expected = "" if key == "brakes_engaged" else value
        assert (plant[key] == pytest.approx(expected) if isinstance(value, (float, list))
                else plant[key] == expected), key
    for key, value in shipped(CONTROLLER_NODE, "controller.yaml").items():
        assert controller[key] == value, key
    for key, value in shipped(DISTURBANCE_NODE, "disturbance.yaml").items():
        assert disturbance[key] == value, key


def test_given_values_override_the_defaults_and_unknown_ones_are_kept_for_the_node_to_refuse():
    plant, controller, _ = ExperimentParameters(plant={"ideal": True}, controller={"law": "h2"}).complete()
    assert plant["ideal"] is True and plant["substeps"] == 2 and controller["law"] == "h2"


def test_built_parts_are_the_rig_law_and_disturbance_of_the_seed_experiment():
    parts = build_experiment(experiment_parameters("ct", "td1"))
    assert parts.sim.initial_configuration == "APA" and parts.sim.initial_brakes == (2,)
    assert parts.program.gains == default_gains()
    assert parts.program.targets == pytest.approx(np.radians([30.0, 20.0, 10.0]).tolist())
    assert parts.disturbance == GatedDisturbance("td1", "joint1", ("joint1", "joint2", "joint3"), 2.0, 0.0)


def test_the_experiment_built_from_parameters_equals_one_built_by_hand_bit_for_bit():
    """An independent construction: the rig and law from their classes, the disturbance gate as a lambda."""
    run = run_without_ros(experiment_parameters("ct", "td1"))
    sim = RigSimulator(RigConfig(), configuration="APA", brakes_engaged=["joint3"])
    by_hand = run_loop(sim, ApaProgram(build_model("uarm2"), default_gains()),
                      lambda t: np.array([tau_d1(t) if t < 2.0 else 0.0, 0.0, 0.0]))
    assert np.array_equal(run.position, by_hand.position) and np.array_equal(run.effort, by_hand.effort)
    assert np.array_equal(run.disturbance, by_hand.disturbance) and run.time[-1] == pytest.approx(5.0)


def test_the_gated_disturbance_is_eq_26_on_one_joint_until_the_switch():
    gate = GatedDisturbance("td1", "joint1", ("joint1", "joint2", "joint3"))
    t = 0.4  # eq. 26 written out: 0.5 e^{-3 (t - 0.25)} sin(4 π (t - 0.25))
    assert gate.at(t) == pytest.approx([0.5 * math.exp(-0.45) * math.sin(0.6 * math.pi), 0.0, 0.0], abs=1e-15)
    assert gate.at(0.2) == [0.0, 0.0, 0.0] and gate.at(2.0) == [0.0, 0.0, 0.0]
    shifted = GatedDisturbance("td1", "joint3", ("joint1", "joint2", "joint3"), time_offset=1.0)
    assert shifted.at(1.4) == pytest.approx([0.0, 0.0, gate.at(0.4)[0]], abs=1e-15)  # 1.4 - 1.0 rounds


@pytest.mark.parametrize("values, message", [
    ({"profile": "td9"}, "unknown disturbance profile"),
    ({"joint": "joint7"}, "not a joint of the model"),
    ({"time_origin": "wall"}, "time_origin"),
    ({"active_until": float("nan")}, "finite"),
])
def test_bad_disturbance_parameters_are_refused_with_a_reason(values, message):
    _, _, disturbance = ExperimentParameters(disturbance=values).complete()
    with pytest.raises(ValueError, match=message):
        gated_disturbance_from(disturbance, ("joint1", "joint2", "joint3"))


@pytest.mark.parametrize("values, message", [
    ({"law": "pid"}, "unknown law"),
    ({"law": "mu"}, "needs design_file"),
    ({"targets_deg": [1.0, 2.0]}, "three angles"),
    ({"rate_hz": 0.0}, "rate_hz"),
    ({"switch_time": 5.5}, "phase2_end"),
])
def test_bad_controller_parameters_are_refused_with_a_reason(values, message):
    _, controller, _ = ExperimentParameters(controller=values).complete()
    with pytest.raises(ValueError, match=message):
        apa_program_from(controller)
