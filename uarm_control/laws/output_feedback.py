"""A linear output-feedback law on one joint (seed 004: ``u = K y``, ``y = w − q_m``).

The flexible joint of seed 004 is controlled from the motor position only: the discrete
controller ``x[k+1] = A x[k] + B y[k]``, ``u[k] = C x[k] + D y[k]`` (positive feedback, the
convention of its design file) takes ``y = w − q_m`` (``w`` the set-point, 0 for regulation) and
its output is the motor torque. :class:`OutputFeedbackProgram` is what the controller node runs
for ``law:=lmi_hinf`` / ``lmi_hinf_nominal``: it starts at the first state, reports phase 1 while
running and phase 3 from ``final_time`` on (still controlling).
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from ..contract import Phase
from ..models import RobotModel
from ..models.base import FloatArray
from .program import ControlOutput
from .run_state import RunState
from .tracking import TrackingSchedule

__all__ = ["LinearController", "OutputFeedbackProgram"]

_EPS = 1e-9


class LinearController(Protocol):
    """A discrete single-input single-output controller (e.g. ``Seed004Controller``)."""

    def initial_state(self) -> np.ndarray: ...

    def step(self, x: np.ndarray, y: Sequence[float]) -> tuple[np.ndarray, np.ndarray]: ...


class OutputFeedbackProgram(RunState):
    """``u = K(w − q_measured)`` applied to ``actuated``, one :meth:`step` per plant state."""

    def __init__(self, model: RobotModel, controller: LinearController, measured: str, actuated: str,
                 final_time: float, setpoint: float = 0.0) -> None:
        self.joints = tuple(model.joint_names)
        for joint in (measured, actuated):
            if joint not in self.joints:
                raise ValueError(f"{joint!r} is not a joint of the model {list(self.joints)}")
        self.controller = controller
        self.measured, self.actuated = self.joints.index(measured), self.joints.index(actuated)
        self.schedule = TrackingSchedule(float(final_time))
        self.setpoint = float(setpoint)
        self.reset()

    def reset(self) -> None:
        self._clear_run_state()
        self.x = self.controller.initial_state()

    def expected_actuators(self, t: float) -> tuple[dict[str, bool], tuple[str, ...]]:
        """The actuated joint's motor must stay on."""
        if self.phase not in (Phase.PHASE1, Phase.DONE):
            return {}, ()
        return {}, (self.joints[self.actuated],)

    def step(self, t: float, q: Sequence[float] | FloatArray, qd: Sequence[float] | FloatArray) -> ControlOutput:
        if self.fault_reason:
            return ControlOutput.faulted(len(self.joints))
        torque = [0.0] * len(self.joints)
        if self.t0 is None:
            self.t0 = t
        if t - self.t0 + _EPS >= self.schedule.final_time:
            self.done = True
        u, self.x = self.controller.step(self.x, [self.setpoint - float(q[self.measured])])
        torque[self.actuated] = float(u[0])
        return ControlOutput(torque, self.phase, (self.joints[self.measured],), [self.setpoint], [0.0])
