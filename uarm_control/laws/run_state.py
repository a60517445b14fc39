"""What a single-phase experiment (seed 001's tracking, seed 004's regulation) reports: idle before
its first state, phase 1 while running, 3 from its final time on, 255 once faulted."""
from __future__ import annotations

from collections.abc import Sequence

from ..contract import Phase

__all__ = ["RunState"]


class RunState:
    """Start time, done flag and fault of an experiment with one running phase (no brakes)."""

    #: No brake requests are ever made.
    brake_joints: tuple[str, ...] = ()
    #: No fixed final set-points (the reference moves on).
    targets: Sequence[float] | None = None

    def _clear_run_state(self) -> None:
        self.t0: float | None = None
        self.done = False
        self.fault_reason = ""

    @property
    def started(self) -> bool:
        return self.t0 is not None

    @property
    def phase(self) -> Phase:
        if self.fault_reason:
            return Phase.FAULT
        if self.t0 is None:
            return Phase.IDLE
        return Phase.DONE if self.done else Phase.PHASE1

    def confirm(self, joint: str, success: bool, message: str) -> None:
        """No brake requests are ever made (:class:`~uarm_control.laws.program.ControlProgram`)."""

    def fault(self, reason: str) -> None:
        """Stop from outside (a supervision rule of the node): zero torque, phase 255."""
        if not self.fault_reason:
            self.fault_reason = reason
