"""The lockstep protocol as pure rules, both sides (no ROS): which command and which disturbance
answer which plant state, what ``/uarm/actuators`` says, and when a client's brake request counts
as registered.

Plant side (:class:`LockstepRules`): the plant publishes the state of step k and waits. The
command that arrives next answers step k. A disturbance stamped with the state it answers
(``layout.dim[0].label = "stamp_ns=<ns>"``) is applied to exactly that step; once such a stamped
disturbance has been seen, and while a disturbance publisher is matched, the plant also waits for
the disturbance answer to step k; a stamped answer to another step is never applied. An unstamped
disturbance (any other client) is applied from the current step on and held; it does not make the
plant wait. The plant never advances without a command.

Client side: :class:`StampGate` answers each state stamp once (a re-published state keeps its
stamp; after ``/uarm/reset`` stamps restart at 0, so "new" means "different from the last stamp
answered", not "later"), and :func:`requests_registered` tells when the plant's actuator status
shows a brake request, so a lockstep client that made one answers the state only then and the
request takes effect at that state's plant time whatever the wall-clock latency.

The plant node (``nodes/plant.py``) is a shell over these rules: it feeds the messages in and
publishes what they decide; ``test/test_sim_lockstep.py`` drives the protocol without ROS.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Mapping, Sequence

from .config import checked_vector
from .rig import RigSimulator

__all__ = ["checked_vector", "checked_command", "DisturbanceVerdict", "LockstepRules", "ActuatorStatus", "actuator_status",
           "requests_registered", "StampGate"]


def checked_command(data: Sequence[float], motor_mask: Sequence[float]) -> list[float]:
    """A ``/effort_controller/commands`` message's torques: entries of joints whose motor is off are
    ignored (NaN included) and read as 0; any other wrong length or non-finite entry raises
    ``ValueError`` (the whole command is rejected)."""
    values = list(data)
    if len(values) == len(motor_mask):
        values = [v if motor_mask[i] else 0.0 for i, v in enumerate(values)]
    return checked_vector(values, len(motor_mask), "command")


class DisturbanceVerdict(Enum):
    """What :meth:`LockstepRules.offer_disturbance` did with a disturbance."""

    APPLIED = "applied"
    """Taken as the disturbance of the current step (and held after it, until replaced)."""
    OTHER_STEP = "other_step"
    """Stamped with another state's stamp (late, after a start-up race): not applied."""


class LockstepRules:
    """The plant side of the protocol over a :class:`~uarm_control.sim.rig.RigSimulator`.

    Parameters
    ----------
    sim:
        The rig; :meth:`advance_if_ready` steps it.
    wait_for_disturbance:
        Once stamped disturbances arrive, wait for the answer to each step.
    time_base_ns:
        Added to the simulator's time in every stamp (0 in lockstep; the wall-clock start in realtime).
    """

    def __init__(self, sim: RigSimulator, *, wait_for_disturbance: bool = True, time_base_ns: int = 0) -> None:
        self.sim = sim
        self.wait_for_disturbance = bool(wait_for_disturbance)
        self.time_base_ns = int(time_base_ns)
        self.stamped_disturbance_seen = False
        self.steps_taken = 0
        self.clear_inputs()

    def clear_inputs(self) -> None:
        """Zero command and disturbance, nothing received for the current step (start, reset)."""
        n = self.sim.n
        self.command = [0.0] * n
        self.disturbance = [0.0] * n
        self.command_ready = False
        self.disturbance_ready = False

    @property
    def stamp_ns(self) -> int:
        """The stamp (ns) of the current state."""
        return self.time_base_ns + self.sim.time_ns

    def offer_command(self, command: list[float]) -> None:
        """A checked command (:func:`checked_vector`) arrived: it answers the current step."""
        self.command = command
        self.command_ready = True

    def offer_disturbance(self, disturbance: list[float], stamp_ns: int | None) -> DisturbanceVerdict:
        """A checked disturbance arrived, stamped with the state it answers (``None``: unstamped)."""
        if stamp_ns is not None:
            self.stamped_disturbance_seen = True
            if stamp_ns != self.stamp_ns:
                return DisturbanceVerdict.OTHER_STEP
        self.disturbance = disturbance
        self.disturbance_ready = True
        return DisturbanceVerdict.APPLIED

    def waiting_for_disturbance(self, disturbance_publishers: int) -> bool:
        """The current step still needs its stamped disturbance answer."""
        return (self.wait_for_disturbance and self.stamped_disturbance_seen and not self.disturbance_ready
                and disturbance_publishers > 0)

    def advance_if_ready(self, disturbance_publishers: int) -> bool | None:
        """Step one period if the current step has all its answers.

        ``disturbance_publishers`` is the number of matched ``/uarm/disturbance`` publishers.
        Returns ``None`` if the plant must go on waiting, else whether brakes engaged or released
        during the period (the plant then publishes its actuator status).
        """
        if not self.command_ready or self.waiting_for_disturbance(disturbance_publishers):
            return None
        revision = self.sim.brake_revision
        self.sim.advance(self.command, self.disturbance)
        self.steps_taken += 1
        self.command_ready = self.disturbance_ready = False
        return self.sim.brake_revision != revision


@dataclass(frozen=True)
class ActuatorStatus:
    """The content of ``/uarm/actuators`` (a JointState): per joint, in model order, 1.0 or 0.0."""

    stamp_ns: int
    names: tuple[str, ...]
    brake_engaged: tuple[float, ...]
    """``position[i]``: joint i's brake is engaged."""
    brake_pending: tuple[float, ...]
    """``velocity[i]``: a brake change of joint i waits for its delay."""
    motor_enabled: tuple[float, ...]
    """``effort[i]``: joint i's motor is enabled."""


def actuator_status(sim: RigSimulator, stamp_ns: int) -> ActuatorStatus:
    """What the plant publishes on ``/uarm/actuators`` for the rig's current state."""
    n = sim.n
    return ActuatorStatus(int(stamp_ns), tuple(sim.joint_names),
                          tuple(1.0 if sim.brake_state(j) else 0.0 for j in range(n)),
                          tuple(1.0 if sim.brake_pending(j) else 0.0 for j in range(n)),
                          tuple(float(v) for v in sim.motor_mask))


def requests_registered(status: ActuatorStatus, stamp_ns: int, requests: Mapping[str, bool]) -> bool:
    """True when ``status`` shows every brake request ``{joint: engage}`` made at the state stamped
    ``stamp_ns`` as registered: at or after that plant time, the brake pending or already in the
    requested state."""
    if status.stamp_ns < stamp_ns:
        return False
    names = list(status.names)
    for joint, engage in requests.items():
        i = names.index(joint)
        if not (status.brake_pending[i] == 1.0 or (status.brake_engaged[i] == 1.0) == engage):
            return False
    return True


class StampGate:
    """Lets each distinct state stamp (ns) through once."""

    def __init__(self) -> None:
        self._last: int | None = None

    def first_time(self, stamp_ns: int) -> bool:
        """True the first time ``stamp_ns`` is seen in a row (a re-published state returns False)."""
        if stamp_ns == self._last:
            return False
        self._last = stamp_ns
        return True

    def forget(self) -> None:
        """Answer the next state whatever its stamp (e.g. after a reset)."""
        self._last = None
