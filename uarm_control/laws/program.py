"""The law interface: what every control program the controller node (or the ROS-free loop) runs offers.

A *control program* answers each plant state ``(t, q, q̇)`` with a :class:`ControlOutput`
(torques, phase, reference, brake requests) or ``None`` while it waits for a brake confirmation;
it is driven on plant time only, so the same program gives the same answers in the nodes and in
:func:`uarm_control.experiment.run_loop`. Implemented by
:class:`~uarm_control.laws.apa.ApaProgram` (seed 000),
:class:`~uarm_control.laws.tracking.TrackingProgram` (seed 001) and
:class:`~uarm_control.laws.output_feedback.OutputFeedbackProgram` (seed 004); the type checker
verifies each against :class:`ControlProgram` where the node and the loop take one.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

from ..contract import Phase
from ..models.base import FloatArray

__all__ = ["BrakeRequest", "ControlOutput", "ControlProgram", "Schedule"]


@dataclass(frozen=True)
class BrakeRequest:
    """A call of ``/uarm/<joint>/brake`` the node must make."""

    joint: str
    engage: bool


@dataclass
class ControlOutput:
    """What to publish for one plant state."""

    torque: list[float]
    phase: Phase
    reference_joints: tuple[str, ...]
    reference_position: list[float]
    reference_velocity: list[float]
    brake_requests: list[BrakeRequest] = field(default_factory=list)
    guarded: bool = False

    @classmethod
    def faulted(cls, n: int, brake_requests: list[BrakeRequest] | None = None) -> ControlOutput:
        """Phase 255: zero torque on all ``n`` joints, no reference (and the brake calls still due)."""
        return cls([0.0] * n, Phase.FAULT, (), [], [], brake_requests or [])


class Schedule(Protocol):
    """A program's times (plant s from its first state)."""

    @property
    def final_time(self) -> float: ...


class ControlProgram(Protocol):
    """One experiment's control logic (its program), one :meth:`step` per plant state."""

    #: Why it faulted (``""`` while it has not).
    fault_reason: str

    @property
    def joints(self) -> tuple[str, ...]:
        """The joints it answers for."""

    @property
    def brake_joints(self) -> tuple[str, ...]:
        """The joints whose brakes it switches."""

    @property
    def schedule(self) -> Schedule: ...

    @property
    def targets(self) -> Sequence[float] | None:
        """The final set-points of its joints, ``None`` for a program without fixed ones."""

    @property
    def phase(self) -> Phase: ...

    def reset(self) -> None:
        """Back to idle (not started)."""

    def confirm(self, joint: str, success: bool, message: str) -> None:
        """The answer to a brake request it made for ``joint``."""

    def fault(self, reason: str) -> None:
        """Stop from outside (a supervision rule): zero torque, phase 255 from now on."""

    def expected_actuators(self, t: float) -> tuple[dict[str, bool], tuple[str, ...]]:
        """``(brake state per joint, joints whose motor must be enabled)`` it relies on at ``t``."""

    def step(self, t: float, q: Sequence[float] | FloatArray, qd: Sequence[float] | FloatArray) -> ControlOutput | None:
        """The answer to the state at plant time ``t``; ``None`` while a brake confirmation is due."""
