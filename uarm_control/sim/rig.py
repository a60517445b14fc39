"""The emulated rig without ROS: a thin shell over its parameters, its state and one period function.

:class:`RigSimulator` holds a rig's :class:`~.params.RigParams` (fixed: model, friction, drive,
sensors, brake delays), its :class:`~.state.RigState` (everything that changes, laid out like the
compiled kernel's state) and a :class:`~.period.Period` — the Python reference
(:class:`~.period.PythonPeriod`) or the compiled kernel (:class:`~.compiled.CompiledPeriod`),
behind the same signature. The shell itself does what is not physics: brake requests and their
delays, motors on and off, the input checks, the emergency stop and reset, and the sensor readings
as :class:`Measurement`.

One :meth:`RigSimulator.step` advances the plant by one control period ``T = 1 / rate_hz`` with
the motor torque command and the external disturbance held constant over the period (zero-order
hold, as a digital controller drives a real amplifier); :mod:`.period` says how.

Brakes
------
A braked ("held") joint is rigidly locked: its position is never written while held (so it
stays constant to the bit) and its velocity and acceleration are exactly zero. Engaging a brake on
a moving joint is an inelastic stop (:func:`.state.apply_brake_events`): the free joints'
generalized momenta are conserved and the kinetic energy lost is recorded in
:attr:`RigSimulator.brake_energy_loss`. Brake engagement and release take effect after a
configurable delay, at the first integrator substep boundary at or after the request time plus
the delay.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import kernels
from ..models import RobotModel
from ..models.base import FloatArray
from .actuator import empty_delay_line
from .compiled import CompiledPeriod
from .config import RigConfig, checked_vector, parse_configuration
from .friction import StickSlipFriction
from .params import RigParams, rig_params
from .period import Period, PythonPeriod, solve_spd
from .state import BrakeEvent, RigState, apply_brake_events

__all__ = ["Measurement", "RigSimulator", "make_period", "solve_spd"]


@dataclass
class Measurement:
    """What the rig's sensors report after a step (the content of one JointState)."""

    step: int
    time: float
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray
    """Motor torque actually applied over the period that ended at ``time`` (N·m)."""


def make_period(params: RigParams) -> Period:
    """The implementation of the period ``params.kernel`` names."""
    return CompiledPeriod(params) if params.kernel == kernels.COMPILED else PythonPeriod(params)


class RigSimulator:
    """The emulated rig core (no ROS).

    Parameters
    ----------
    config:
        Rig settings; the plant's true model is ``config.model`` with the configured payload
        (model mismatch) unless ``config.ideal``.
    configuration:
        One letter per joint, ``A`` motor enabled, ``P`` motor off (passive); ``None`` takes
        the model's default.
    brakes_engaged:
        Names of the joints held by their brakes at start.
    initial_positions:
        Start positions (rad); default zeros.
    model:
        A ready-made true model to use instead of ``config.model`` (custom or modified models).
    """

    def __init__(self, config: RigConfig | None = None, *, configuration: str | None = None,
                 brakes_engaged: Sequence[str] = (), initial_positions: ArrayLike | None = None,
                 model: RobotModel | None = None) -> None:
        self.requested_config = config or RigConfig()
        #: The fixed part: model, friction, drive, sensors, delays, kernel.
        self.params = params = rig_params(self.requested_config, model)
        n = params.n
        self.initial_configuration = configuration or params.model.default_configuration
        self.initial_motor_mask = parse_configuration(self.initial_configuration, n)
        self.initial_brakes = tuple(params.model.joint_index(j) for j in brakes_engaged)
        q0 = np.zeros(n) if initial_positions is None else np.asarray(initial_positions, dtype=float)
        if q0.shape != (n,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"initial_positions must be {n} finite numbers, got {initial_positions!r}")
        self.initial_positions = q0.copy()
        self._period = make_period(params)
        self.state = RigState(params, self.initial_positions, self.initial_motor_mask, self.initial_brakes)
        self.reset()

    # -- the parameters, by their usual names ----------------------------------------------------
    @property
    def config(self) -> RigConfig:
        """The effective settings (``ideal`` applied)."""
        return self.params.config

    @property
    def model(self) -> RobotModel:
        return self.params.model

    @property
    def n(self) -> int:
        return self.params.n

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.params.joint_names

    @property
    def period_ns(self) -> int:
        """The period in whole nanoseconds (plant time is ``step_index * period_ns`` exactly)."""
        return self.params.period_ns

    @property
    def period(self) -> float:
        return self.params.period

    @property
    def substeps(self) -> int:
        return self.params.substeps

    @property
    def substep(self) -> float:
        return self.params.substep

    @property
    def friction(self) -> StickSlipFriction:
        return self.params.friction

    @property
    def torque_limit(self) -> FloatArray:
        return np.array(self.params.torque_limit)

    @property
    def implementation(self) -> Period:
        """The period's implementation (:class:`~.compiled.CompiledPeriod` or the reference)."""
        return self._period

    @property
    def kernel(self) -> str:
        """The implementation of the period in effect: ``compiled`` (:mod:`uarm_control.kernels`) when
        the setting allows it and the model has a kernel, else ``python`` (:mod:`.period`, the reference)."""
        return self.params.kernel

    # -- the state ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the initial state, brakes and motors as configured; time zero."""
        revision = self.state.brake_revision
        self.state = state = RigState(self.params, self.initial_positions, self.initial_motor_mask,
                                      self.initial_brakes)
        state.brake_revision = revision + 1
        self._period.sense(state)
        lay = state.layout
        state.write(lay.PREV, state.read(lay.POS))  # the filter starts from this reading, at rest
        state.write(lay.EST, [0.0] * self.n)
        state.write(lay.VEL, state.read(lay.QD) if not self.config.velocity_from_encoder else [0.0] * self.n)

    @property
    def q(self) -> FloatArray:
        """True joint positions (rad)."""
        return self.state.block(self.state.layout.Q).copy()

    @property
    def qd(self) -> FloatArray:
        """True joint velocities (rad/s)."""
        return self.state.block(self.state.layout.QD).copy()

    @property
    def held(self) -> FloatArray:
        """Whether each joint is held by its brake now (a copy)."""
        return self.state.held.copy()

    @property
    def motor_mask(self) -> FloatArray:
        """1.0 where the joint's motor is enabled, 0.0 where it is off."""
        return np.array(self.state.motor_mask)

    @property
    def step_index(self) -> int:
        return self.state.step_index

    @property
    def brake_revision(self) -> int:
        """Incremented whenever brakes engage or release, or the rig is reset."""
        return self.state.brake_revision

    @property
    def brake_energy_loss(self) -> float:
        """Kinetic energy removed by brake stops since the last reset (J)."""
        return self.state.brake_energy_loss

    @property
    def estop_cause(self) -> str | None:
        """Why the rig stopped itself (emergency stop), ``None`` while it runs; cleared by :meth:`reset`."""
        return self.state.estop_cause

    def set_state(self, q: Iterable[float], qd: Iterable[float]) -> None:
        """Overwrite the true state (held joints keep zero velocity); for tests and tools."""
        q_, qd_ = self._checked_vector(q, "q"), self._checked_vector(qd, "qd")
        lay = self.state.layout
        self.state.write(lay.Q, q_)
        self.state.write(lay.QD, np.where(self.state.held, 0.0, qd_))

    @property
    def time(self) -> float:
        """Plant time of the current state (s): ``time_ns * 1e-9``."""
        return self.time_ns * 1e-9

    @property
    def time_ns(self) -> int:
        """Plant time of the current state in whole nanoseconds."""
        return self.state.step_index * self.params.period_ns

    # -- actuators -------------------------------------------------------------------------------
    def request_brake(self, joint: int, engage: bool) -> float:
        """Ask joint ``joint``'s brake to engage (``True``) or release; returns when it will act (s).

        Takes effect after the configured delay (immediately if the delay is zero). A request
        that matches the brake's current and pending state changes nothing.
        """
        self._check_joint(joint)
        state = self.state
        state.pending = [e for e in state.pending if e.joint != joint]
        if bool(state.held[joint]) == engage:
            return state.tick * self.substep
        ticks = self.params.engage_ticks if engage else self.params.release_ticks
        event = BrakeEvent(state.tick + ticks, joint, engage)
        if ticks == 0:
            apply_brake_events(self.params, state, [event])
        else:
            state.pending.append(event)
            state.pending.sort()
        return event.tick * self.substep

    def brake_state(self, joint: int) -> bool:
        """Whether joint ``joint`` is held by its brake right now."""
        self._check_joint(joint)
        return bool(self.state.held[joint])

    def brake_pending(self, joint: int) -> bool:
        """Whether a brake change of joint ``joint`` is still waiting for its delay."""
        return any(e.joint == joint for e in self.state.pending)

    def set_motor(self, joint: int, enabled: bool) -> None:
        """Enable or disable joint ``joint``'s motor (a disabled motor makes the joint passive)."""
        self._check_joint(joint)
        self.state.motor_mask[joint] = 1.0 if enabled else 0.0

    def _check_joint(self, joint: int) -> None:
        if not 0 <= joint < self.n:
            raise IndexError(f"joint index {joint} out of range 0..{self.n - 1}")

    # -- dynamics ----------------------------------------------------------------------------------
    def acceleration(self, q: Iterable[float], qd: Iterable[float], generalized_force: Iterable[float]) -> FloatArray:
        """Constrained joint accelerations for the current brake state (held joints: 0; the Python
        reference's arithmetic). ``generalized_force`` is the applied motor torque plus the external
        disturbance."""
        reference = self._period if isinstance(self._period, PythonPeriod) else PythonPeriod(self.params)
        return np.array(reference.acceleration(self.state, [float(x) for x in q], [float(x) for x in qd],
                                               [float(x) for x in generalized_force]))

    def step(self, command: Iterable[float], disturbance: Iterable[float] | None = None) -> Measurement:
        """Advance one period with ``command`` (motor torques) and ``disturbance`` held constant.

        Raises ``ValueError`` (and changes nothing) if an input has the wrong length or is not finite.
        """
        self.advance(command, disturbance)
        return self.measurement()

    def advance(self, command: Iterable[float], disturbance: Iterable[float] | None = None) -> None:
        """:meth:`step` without building a :class:`Measurement` (the plant node's hot path).

        Never fails on the physics: a numerical failure, a non-finite state or a joint faster than
        ``max_velocity`` triggers :meth:`emergency_stop` (the state is that of the period's start,
        plant time goes on). Stopped, the rig only lets time pass.
        """
        n = self.params.n
        command = checked_vector(command, n, "command")
        tau_d = checked_vector(disturbance, n, "disturbance") if disturbance is not None else None
        state = self.state
        if state.estop_cause is not None:
            self._idle_period()
            return
        # true q, q̇ (the first 2n numbers); the brakes change only through pending events: their
        # state is copied only when there are some
        motion = state.s[:2 * n].tolist()
        saved = (state.tick, state.step_index, state.pending, state.held.copy() if state.pending else None)
        try:
            self._period.advance(state, command, tau_d)
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
            state.s[:2 * n] = motion
            state.tick, state.step_index, state.pending, held = saved
            if held is not None:
                state.held[:] = held
                state.update_free_set()
            self.emergency_stop(f"{type(error).__name__}: {error}")
            self._idle_period()

    def emergency_stop(self, cause: str) -> None:
        """Stop at once: every brake engaged, velocities zero, motor torque zero, until :meth:`reset`."""
        state, lay = self.state, self.state.layout
        if state.estop_cause is None:
            state.estop_cause = cause
        state.pending = []
        state.held[:] = True
        state.write(lay.QD, [0.0] * self.n)
        state.write(lay.APPLIED, [0.0] * self.n)
        state.write(lay.LAG, [0.0] * self.n)
        state.delay_line = empty_delay_line(self.params.drive)
        state.brake_revision += 1
        state.update_free_set()

    def _idle_period(self) -> None:
        """One period of a stopped rig: time passes, nothing moves, no torque."""
        state = self.state
        state.tick += self.substeps
        state.step_index += 1
        state.write(state.layout.APPLIED, [0.0] * self.n)
        self._period.sense(state)

    def _checked_list(self, values: Iterable[float], name: str) -> list[float]:
        return checked_vector(values, self.n, name)

    def _checked_vector(self, values: Iterable[float], name: str) -> FloatArray:
        return np.array(self._checked_list(values, name))

    # -- sensors ---------------------------------------------------------------------------------
    def measurement(self) -> Measurement:
        """Sensor readings of the current state."""
        position, velocity, effort = self.measurement_lists()
        return Measurement(self.step_index, self.time, np.array(position), np.array(velocity), np.array(effort))

    def measurement_lists(self) -> tuple[list[float], list[float], list[float]]:
        """``(position, velocity, effort)`` of :meth:`measurement` as lists (new lists each call)."""
        s, lay = self.state.s, self.state.layout
        n = lay.n
        return s[lay.POS:lay.POS + n].tolist(), s[lay.VEL:lay.VEL + n].tolist(), s[lay.APPLIED:lay.APPLIED + n].tolist()

    def total_energy(self) -> float:
        """True kinetic plus potential energy of the plant (J)."""
        q = self.q
        return self.model.kinetic_energy(q, self.qd) + self.model.potential_energy(q)
