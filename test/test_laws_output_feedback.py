"""Seed 004's law on the flexible joint (``law:=lmi_hinf``): u = K(w − q_m), without ROS."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from uarm_control.contract import Phase
from uarm_control.experiment import ExperimentParameters
from uarm_control.laws.disturbances import steps_and_chirps
from uarm_control.laws.output_feedback import OutputFeedbackProgram
from uarm_control.laws.parameters import output_feedback_program_from
from uarm_control.models import build_model


@dataclass
class Recorded:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def initial_state(self):
        return np.zeros(self.A.shape[0])

    def step(self, x, y):
        y = np.asarray(y, float).reshape(1)
        return self.C @ x + self.D @ y, self.A @ x + self.B @ y


def test_the_law_runs_the_controller_on_minus_the_motor_position():
    rng = np.random.default_rng(3)
    K = Recorded(0.5 * np.eye(2), rng.normal(size=(2, 1)), rng.normal(size=(1, 2)), np.array([[2.0]]))
    experiment = OutputFeedbackProgram(build_model("flexible_joint"), K, "motor", "motor", final_time=0.003)
    x = np.zeros(2)
    for k, q_m in enumerate([0.1, -0.2, 0.05, 0.3]):
        out = experiment.step(k * 1e-3, [9.0, q_m], [0.0, 0.0])
        u = K.C @ x + K.D @ [-q_m]
        x = K.A @ x + K.B @ [-q_m]
        assert out.torque == [0.0, pytest.approx(float(u[0]), abs=1e-15)]  # only the motor is actuated
        assert out.reference_joints == ("motor",) and out.reference_position == [0.0]
    assert out.phase == Phase.DONE


def test_the_law_needs_its_model_and_design_file():
    _, controller, _ = ExperimentParameters(controller={"law": "lmi_hinf"}).complete()
    with pytest.raises(ValueError, match="is for model flexible_joint"):
        output_feedback_program_from(controller)
    with pytest.raises(ValueError, match="needs design_file"):
        output_feedback_program_from({**controller, "model": "flexible_joint"})


def test_the_fig7_disturbance_as_read():
    assert steps_and_chirps(1.0) == 0.0 and steps_and_chirps(3.0) == 0.5 and steps_and_chirps(21.0) == -0.5
    assert steps_and_chirps(26.0) == 4.0 and steps_and_chirps(41.0) == 5.0
    t = 8.0 + 2.5  # inside the first chirp: a (f0 τ + (f1 − f0) τ²/(2T)) with τ = 2.5, T = 10
    assert steps_and_chirps(t) == pytest.approx(0.5 * math.sin(2 * math.pi * (0.1 * 2.5 + 1.9 * 2.5 ** 2 / 20.0)))
    assert max(abs(steps_and_chirps(k * 0.01)) for k in range(5000)) <= 5.5
