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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import Enum

from ..contract import ACTUATORS_RESETS_PREFIX, parse_prefixed_int
from .config import checked_vector
from .rig import RigSimulator

__all__ = ["checked_vector", "checked_command", "checked_disturbance", "AnswerVerdict", "LockstepRules",
           "ActuatorStatus", "actuator_status", "requests_registered", "actuator_fault", "StampGate"]


def checked_command(data: Sequence[float], motor_mask: Sequence[float],
                    largest: Sequence[float] | None = None) -> list[float]:
    """A ``/effort_controller/commands`` message's torques: entries of joints whose motor is off are
    ignored (NaN included) and read as 0; a wrong length, a non-finite entry or one beyond
    ``largest[i]`` (N·m) raises ``ValueError`` (the whole command is rejected; below ``largest`` the
    amplifier saturates it)."""
    values = list(data)
    if len(values) == len(motor_mask):
        values = [v if motor_mask[i] else 0.0 for i, v in enumerate(values)]
    values = checked_vector(values, len(motor_mask), "command")
    if largest is not None:
        beyond = [i for i, (v, m) in enumerate(zip(values, largest)) if abs(v) > m]
        if beyond:
            raise ValueError(f"command entries {beyond} exceed {[largest[i] for i in beyond]} N m: {values}")
    return values


def checked_disturbance(data: Sequence[float], n: int, largest: float) -> list[float]:
    """A ``/uarm/disturbance`` message's torques; ``ValueError`` if malformed or beyond ``largest`` N·m."""
    values = checked_vector(data, n, "disturbance")
    if any(abs(v) > largest for v in values):
        raise ValueError(f"disturbance exceeds max_disturbance {largest:g} N m: {values}")
    return values


class AnswerVerdict(Enum):
    """What :meth:`LockstepRules.offer_disturbance` / :meth:`~LockstepRules.offer_command` did."""

    APPLIED = "applied"
    """Taken as the disturbance of the current step (and held after it, until replaced)."""
    OTHER_STEP = "other_step"
    """Stamped with another state's stamp (late, after a start-up race): not applied."""
    UNSTAMPED = "unstamped"
    """``strict``: unstamped after a stamped answer was seen; not applied (counted)."""
    AHEAD = "ahead"
    """A disturbance stamped with the next step's stamp (answered ahead, ``answer_ahead``): kept, and
    taken as that step's answer when the plant gets there."""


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
    strict:
        Once a stamped answer (command or disturbance) has been seen, unstamped ones are ignored
        (:attr:`unstamped_ignored` counts them): no client can answer a state without saying which.
    """

    def __init__(self, sim: RigSimulator, *, wait_for_disturbance: bool = True, time_base_ns: int = 0,
                 strict: bool = False) -> None:
        self.sim = sim
        self.wait_for_disturbance = bool(wait_for_disturbance)
        self.time_base_ns = int(time_base_ns)
        self.strict = bool(strict)
        self.stamped_disturbance_seen = False
        self.stamped_command_seen = False
        self.unstamped_ignored = 0
        self.steps_taken = 0
        self.clear_inputs()

    def clear_inputs(self) -> None:
        """Zero command and disturbance, nothing received for the current step (start, reset)."""
        n = self.sim.n
        self.command = [0.0] * n
        self.disturbance = [0.0] * n
        self.command_ready = False
        self.disturbance_ready = False
        self._ahead: tuple[int, list[float]] | None = None

    @property
    def stamp_ns(self) -> int:
        """The stamp (ns) of the current state."""
        return self.time_base_ns + self.sim.time_ns

    def offer_command(self, command: list[float], stamp_ns: int | None = None) -> AnswerVerdict:
        """A checked command arrived, stamped with the state it answers (``None``: unstamped, any
        client): it answers the current step unless it is stamped with another one (stale)."""
        if stamp_ns is None:
            if self._strict_refuses():
                return AnswerVerdict.UNSTAMPED
        else:
            self.stamped_command_seen = True
            if stamp_ns != self.stamp_ns:
                return AnswerVerdict.OTHER_STEP
        self.command = command
        self.command_ready = True
        return AnswerVerdict.APPLIED

    def offer_disturbance(self, disturbance: list[float], stamp_ns: int | None) -> AnswerVerdict:
        """A checked disturbance arrived, stamped with the state it answers (``None``: unstamped)."""
        if stamp_ns is None:
            if self._strict_refuses():
                return AnswerVerdict.UNSTAMPED
        else:
            self.stamped_disturbance_seen = True
            if stamp_ns == self.stamp_ns + self.sim.period_ns:
                self._ahead = (stamp_ns, disturbance)
                return AnswerVerdict.AHEAD
            if stamp_ns != self.stamp_ns:
                return AnswerVerdict.OTHER_STEP
        self.disturbance = disturbance
        self.disturbance_ready = True
        return AnswerVerdict.APPLIED

    def _strict_refuses(self) -> bool:
        """``strict`` and a stamped answer seen: an unstamped one is ignored (and counted)."""
        if self.strict and (self.stamped_command_seen or self.stamped_disturbance_seen):
            self.unstamped_ignored += 1
            return True
        return False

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
        ahead, self._ahead = self._ahead, None
        if ahead is not None and ahead[0] == self.stamp_ns:  # answered ahead: this step's answer is in
            self.disturbance = ahead[1]
            self.disturbance_ready = True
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
    resets: int = 0
    """How many times the rig was reset (``header.frame_id = "resets=<n>"``)."""

    @property
    def frame_id(self) -> str:
        return f"{ACTUATORS_RESETS_PREFIX}{self.resets}"

    @staticmethod
    def resets_from(frame_id: str) -> int | None:
        """The reset count in a ``frame_id``, ``None`` if it carries none."""
        return parse_prefixed_int(frame_id, ACTUATORS_RESETS_PREFIX)


def actuator_status(sim: RigSimulator, stamp_ns: int, resets: int = 0) -> ActuatorStatus:
    """What the plant publishes on ``/uarm/actuators`` for the rig's current state."""
    n = sim.n
    return ActuatorStatus(int(stamp_ns), tuple(sim.joint_names),
                          tuple(1.0 if sim.brake_state(j) else 0.0 for j in range(n)),
                          tuple(1.0 if sim.brake_pending(j) else 0.0 for j in range(n)),
                          tuple(float(v) for v in sim.motor_mask), int(resets))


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


def actuator_fault(status: ActuatorStatus, brakes: Mapping[str, bool], motors: Sequence[str]) -> str | None:
    """Why ``status`` contradicts what a running controller needs (``brakes``: ``{joint: engaged}``,
    ``motors``: joints whose motor must be on), ``None`` if it does not. A brake still switching
    (pending) is not a contradiction."""
    names = list(status.names)
    for joint in motors:
        if joint in names and status.motor_enabled[names.index(joint)] != 1.0:
            return f"{joint} motor disabled by someone else"
    for joint, engaged in brakes.items():
        if joint not in names:
            continue
        i = names.index(joint)
        if status.brake_pending[i] != 1.0 and (status.brake_engaged[i] == 1.0) != engaged:
            return f"{joint} brake {'released' if engaged else 'engaged'} by someone else"
    return None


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
