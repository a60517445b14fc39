"""The emulated rig without ROS: a robot model, motors, brakes, sensors and a fixed-step integrator.

One :meth:`RigSimulator.step` advances the plant by one control period ``T = 1 / rate_hz``
with the motor torque command and the external disturbance held constant over the period
(zero-order hold, as a digital controller drives a real amplifier). Inside the period the
dynamics are integrated by ``substeps`` classical Runge–Kutta (RK4) steps.

Brakes
------
A braked ("held") joint is rigidly locked: its position is never written while held (so it
stays constant to the bit) and its velocity and acceleration are exactly zero; the free joints
follow the constrained dynamics ``M_FF qdd_F = (tau + tau_d - b - tau_f)_F`` with the held
joints' rows and columns removed. Engaging a brake on a moving joint is an inelastic stop: an
impulse acts along the held joint only, so the generalized momenta of the free joints,
``(M qd)_F``, are conserved across the stop and the free velocities jump by
``M_FF^{-1} M_FH qd_H^-``; the kinetic energy lost is recorded in :attr:`RigSimulator.brake_energy_loss`.
Brake engagement and release take effect after a configurable delay, at the first integrator
substep boundary at or after the request time plus the delay.

Friction, drive, sensor
-----------------------
Friction is the stick–slip model of :mod:`.friction`: at every substep a joint at rest whose
holding torque stays within its static level is held exactly like a braked joint (the holding
torques are solved with the other joints' constrained dynamics; the one that exceeds its level
most breaks away first); a sliding joint's velocity reversal inside a substep is located like a
spring kink and its velocity set to exactly zero there. The drive (:mod:`.actuator`) turns the
command into the applied torque (delay, deadzone, saturation, lag; the disturbance at the
amplifier with ``disturbance_input: motor``); the encoder reads the true position plus seeded
Gaussian noise, quantized.

(Size: about 590 lines, one class whose hot path — advance, substeps, RK4, sensing, the emergency
stop — is kept in one place; its settings and input checks are in :mod:`.config`. Over the
450-line limit of issue 23 until the rig's parameters and state become objects of their own.)
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .. import kernels
from ..models import RobotModel, build_model, default_payload
from ..models.base import FloatArray
from .actuator import Drive, DriveSettings
from .compiled import CompiledPeriod, supports
from .config import RigConfig, checked_vector, parse_configuration, per_joint
from .friction import StickSlipFriction
from .nonidealities import EncoderNoise, VelocityEstimator, quantize


@dataclass
class Measurement:
    """What the rig's sensors report after a step (the content of one JointState)."""

    step: int
    time: float
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray
    """Motor torque actually applied over the period that ended at ``time`` (N·m)."""


@dataclass(order=True)
class _BrakeEvent:
    tick: int
    joint: int = field(compare=False)
    engage: bool = field(compare=False)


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
        self.config = cfg = self.requested_config.effective()
        if model is None:
            payload = default_payload(cfg.model) if cfg.payload_mass is None else cfg.payload_mass
            model = build_model(cfg.model, payload_mass=payload, gravity=cfg.gravity,
                                link_mass_scale=cfg.link_mass_scale, link_inertia_scale=cfg.link_inertia_scale)
        self.model: RobotModel = model
        n = self.n = self.model.n
        self.joint_names = self.model.joint_names
        #: The period in whole nanoseconds: plant time is ``step_index * period_ns`` exactly,
        #: the same integer the plant node puts in its stamps.
        self.period_ns = round(1e9 / cfg.rate_hz)
        self.period = self.period_ns * 1e-9
        self.substeps = int(cfg.substeps or model.recommended_substeps)
        self.substep = self.period / self.substeps
        viscous = model.rig_friction[0] if cfg.friction_viscous is None else cfg.friction_viscous
        coulomb = model.rig_friction[1] if cfg.friction_coulomb is None else cfg.friction_coulomb
        static = 0.0 if cfg.friction_static is None else cfg.friction_static
        self.friction = StickSlipFriction(tuple(per_joint(viscous, n, "friction_viscous").tolist()),
                                          tuple(per_joint(coulomb, n, "friction_coulomb").tolist()),
                                          tuple(per_joint(static, n, "friction_static").tolist()),
                                          float(cfg.friction_stribeck_velocity))
        limit = self.model.default_torque_limit if cfg.torque_limit is None else cfg.torque_limit
        self.torque_limit = per_joint(limit, n, "torque_limit")
        deadzone = 0.0 if cfg.amplifier_deadzone is None else cfg.amplifier_deadzone
        self.drive = Drive(DriveSettings(tuple(self.torque_limit.tolist()), int(cfg.command_delay),
                                         float(cfg.actuator_time_constant),
                                         tuple(per_joint(deadzone, n, "amplifier_deadzone").tolist()),
                                         cfg.disturbance_input), self.substep)
        self._friction_on = not self.friction.is_zero
        self._sticks = self.friction.sticks
        self._static_level = self.friction.static_level
        #: joints whose velocity reversals are located (those with a sliding level)
        self._watch_velocity = [i for i in range(n) if self.friction.static_level[i] > 0.0]
        self._has_kinks = self.model.switching_functions([0.0] * n) is not None
        self._noise = EncoderNoise(n, cfg.encoder_noise, cfg.noise_seed)
        self.initial_configuration = configuration or self.model.default_configuration
        self.initial_motor_mask = parse_configuration(self.initial_configuration, n)
        self.initial_brakes = tuple(self.model.joint_index(j) for j in brakes_engaged)
        q0 = np.zeros(n) if initial_positions is None else np.asarray(initial_positions, dtype=float)
        if q0.shape != (n,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"initial_positions must be {n} finite numbers, got {initial_positions!r}")
        self.initial_positions = q0.copy()
        self._velocity = VelocityEstimator(n, self.period, cfg.velocity_cutoff_hz)
        self._engage_ticks = math.ceil(cfg.brake_engage_delay / self.substep - 1e-9)
        self._release_ticks = math.ceil(cfg.brake_release_delay / self.substep - 1e-9)
        #: Incremented whenever brakes engage or release, or the rig is reset.
        self.brake_revision = 0
        #: The implementation of the period in effect: ``compiled`` (:mod:`uarm_control.kernels`) when
        #: the setting allows it and the model has a kernel, else ``python`` (this module, the reference).
        self.kernel = kernels.resolve_kernel(cfg.kernel)
        if self.kernel == kernels.COMPILED and not supports(self):
            self.kernel = kernels.PYTHON
        self._compiled = CompiledPeriod(self) if self.kernel == kernels.COMPILED else None
        self.reset()

    # -- state ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the initial state, brakes and motors as configured; time zero."""
        self.step_index = 0
        self._tick = 0
        self._q = self.initial_positions.tolist()
        self._qd = [0.0] * self.n
        self.motor_mask = self.initial_motor_mask.copy()
        self._motor_mask_list = self.motor_mask.tolist()
        self.held = np.zeros(self.n, dtype=bool)
        self.held[list(self.initial_brakes)] = True
        self._pending: list[_BrakeEvent] = []
        self._applied = [0.0] * self.n
        self.drive.reset()
        self._noise.reset()
        self.brake_energy_loss = 0.0
        #: Why the rig stopped itself (emergency stop), ``None`` while it runs; cleared by :meth:`reset`.
        self.estop_cause: str | None = None
        self.brake_revision += 1
        self._update_free_set()
        self._sense()
        self._velocity.reset(self._measured_position)
        if self._compiled is not None:
            self._compiled.reset_velocity(self._measured_position)
        self._measured_velocity = list(self._qd) if not self.config.velocity_from_encoder else self._velocity.estimate

    @property
    def q(self) -> FloatArray:
        """True joint positions (rad)."""
        return np.array(self._q)

    @property
    def qd(self) -> FloatArray:
        """True joint velocities (rad/s)."""
        return np.array(self._qd)

    def set_state(self, q: Iterable[float], qd: Iterable[float]) -> None:
        """Overwrite the true state (held joints keep zero velocity); for tests and tools."""
        q, qd = self._checked_vector(q, "q"), self._checked_vector(qd, "qd")
        qd = np.where(self.held, 0.0, qd)
        self._q, self._qd = q.tolist(), qd.tolist()

    @property
    def time(self) -> float:
        """Plant time of the current state (s): ``time_ns * 1e-9``."""
        return self.time_ns * 1e-9

    @property
    def time_ns(self) -> int:
        """Plant time of the current state in whole nanoseconds."""
        return self.step_index * self.period_ns

    def _update_free_set(self) -> None:
        self._free_list = np.flatnonzero(~self.held).tolist()
        self._held_list = np.flatnonzero(self.held).tolist()
        # the substep's sliding joints, their motion directions, and the joints held (brake or stiction)
        self._moving, self._locked = self._free_list, self._held_list
        self._direction = [0.0] * self.n

    # -- actuators -------------------------------------------------------------------------------
    def request_brake(self, joint: int, engage: bool) -> float:
        """Ask joint ``joint``'s brake to engage (``True``) or release; returns when it will act (s).

        Takes effect after the configured delay (immediately if the delay is zero). A request
        that matches the brake's current and pending state changes nothing.
        """
        self._check_joint(joint)
        self._pending = [e for e in self._pending if e.joint != joint]
        if bool(self.held[joint]) == engage:
            return self._tick * self.substep
        ticks = self._engage_ticks if engage else self._release_ticks
        event = _BrakeEvent(self._tick + ticks, joint, engage)
        if ticks == 0:
            self._apply_brake_events([event])
        else:
            self._pending.append(event)
            self._pending.sort()
        return event.tick * self.substep

    def brake_state(self, joint: int) -> bool:
        """Whether joint ``joint`` is held by its brake right now."""
        self._check_joint(joint)
        return bool(self.held[joint])

    def brake_pending(self, joint: int) -> bool:
        """Whether a brake change of joint ``joint`` is still waiting for its delay."""
        return any(e.joint == joint for e in self._pending)

    def set_motor(self, joint: int, enabled: bool) -> None:
        """Enable or disable joint ``joint``'s motor (a disabled motor makes the joint passive)."""
        self._check_joint(joint)
        self.motor_mask[joint] = 1.0 if enabled else 0.0
        self._motor_mask_list = self.motor_mask.tolist()

    def _check_joint(self, joint: int) -> None:
        if not 0 <= joint < self.n:
            raise IndexError(f"joint index {joint} out of range 0..{self.n - 1}")

    def _apply_brake_events(self, events: Sequence[_BrakeEvent]) -> None:
        newly_held = [e.joint for e in events if e.engage and not self.held[e.joint]]
        for e in events:
            self.held[e.joint] = e.engage
        self.brake_revision += 1
        if newly_held:
            self._inelastic_stop()
        self._update_free_set()

    def _inelastic_stop(self) -> None:
        """Zero the held joints' velocities, conserving the free joints' generalized momenta."""
        held = np.flatnonzero(self.held)
        free = np.flatnonzero(~self.held)
        q, qd = self.q, self.qd
        before = self.model.kinetic_energy(q, qd)
        if free.size:
            M = self.model.mass_matrix(q)
            qd[free] += np.linalg.solve(M[np.ix_(free, free)], M[np.ix_(free, held)] @ qd[held])
        qd[held] = 0.0
        self._qd = qd.tolist()
        self.brake_energy_loss += before - self.model.kinetic_energy(q, qd)

    # -- dynamics ----------------------------------------------------------------------------------
    def acceleration(self, q: Iterable[float], qd: Iterable[float], generalized_force: Iterable[float]) -> FloatArray:
        """Constrained joint accelerations for the current brake state (held joints: 0).

        ``generalized_force`` is the applied motor torque plus the external disturbance.
        """
        return np.array(self._acceleration(list(map(float, q)), list(map(float, qd)),
                                           list(map(float, generalized_force))))

    def _acceleration(self, q: list[float], qd: list[float], force: list[float]) -> list[float]:
        n = self.n
        qdd = [0.0] * n
        free = self._moving
        if not free:
            return qdd
        M, b = self.model.mass_matrix_and_bias_lists(q, qd)
        rhs_all = self._net_torque(force, b, qd)
        if len(free) == n:
            x = solve_spd(M, rhs_all)
            return x
        x = solve_spd([[M[i][j] for j in free] for i in free], [rhs_all[i] for i in free])
        for k, i in enumerate(free):
            qdd[i] = x[k]
        return qdd

    def _net_torque(self, force: list[float], b: list[float], qd: list[float]) -> list[float]:
        """``force − b − τ_f`` per joint, friction of the sliding joints in their substep directions."""
        if not self._friction_on:
            return [force[i] - b[i] for i in range(self.n)]
        slide, direction = self.friction.sliding_torque, self._direction
        return [force[i] - b[i] - slide(i, qd[i], direction[i]) for i in range(self.n)]

    def _contact_state(self, force: list[float]) -> None:
        """Which free joints stick for the next substep, and the sliding joints' directions.

        A free joint at rest (velocity exactly 0) that can stick is held if the torque needed to
        hold it, with the others moving, is within its static level; else the joint whose
        holding torque exceeds its level most breaks away (in that torque's direction) and the
        rest are solved again.
        """
        free = self._free_list
        self._moving, self._locked = free, self._held_list
        if not self._friction_on:
            return
        qd = self._qd
        self._direction = direction = [0.0 if v == 0.0 else math.copysign(1.0, v) for v in qd]
        candidates = [i for i in free if qd[i] == 0.0 and self._sticks[i]]
        if not candidates:
            return
        q, level = self._q, self._static_level
        M, b = self.model.mass_matrix_and_bias_lists(q, qd)
        stuck = list(candidates)
        while True:
            moving = [i for i in free if i not in stuck]
            rhs = self._net_torque(force, b, qd)
            qdd = solve_spd([[M[i][j] for j in moving] for i in moving], [rhs[i] for i in moving]) if moving else []
            worst, worst_excess = -1, 0.0
            for j in stuck:
                hold = force[j] - b[j] - sum(M[j][k] * a for k, a in zip(moving, qdd))
                excess = abs(hold) - level[j]
                if excess > worst_excess:
                    worst, worst_excess, worst_sign = j, excess, math.copysign(1.0, hold)
            if worst < 0:
                break
            stuck.remove(worst)
            direction[worst] = worst_sign
        self._moving = moving
        self._locked = sorted(self._held_list + stuck)

    def _switching(self) -> list[float] | None:
        """The substep's switching functions: the model's kinks (of q), then ``direction·q̇`` of
        each watched sliding joint (it crosses zero where the joint stops)."""
        kinks = self.model.switching_functions(self._q) if self._has_kinks else None
        if not (self._friction_on and self._watch_velocity):
            return kinks
        qd, direction = self._qd, self._direction
        velocities = [direction[i] * qd[i] if direction[i] != 0.0 and i in self._moving else 1.0
                      for i in self._watch_velocity]
        return velocities if kinks is None else kinks + velocities

    def _substep(self, force: list[float], h: float, depth: int = 0) -> None:
        """One RK4 substep: stiction decided at its start; split at the first kink it would cross
        or where a sliding joint stops (that joint's velocity is then set to exactly zero)."""
        self._contact_state(force)
        s0 = self._switching()
        if s0 is None:
            self._rk4(force, h)
            return
        q0, qd0 = self._q, self._qd
        self._rk4(force, h)
        s1 = self._switching()
        assert s1 is not None  # None only without kinks and watched joints: fixed per rig, and s0 is not None
        crossings = [(a / (a - b), i) for i, (a, b) in enumerate(zip(s0, s1))
                     if (a < 0.0) != (b < 0.0) and a != b]
        if not crossings or depth >= 8:
            return
        fraction, index = min(crossings)  # the first switch reached
        a = s0[index]
        for _ in range(4):  # secant refinement of the crossing time of that switch
            self._q, self._qd = q0, qd0
            self._rk4(force, fraction * h)
            s = self._switching()
            assert s is not None  # as s1
            at = s[index]
            if abs(at) < 1e-14 or a == at:
                break
            fraction = min(1.0, max(1e-6, fraction * a / (a - at)))
        kinks = len(s0) - len(self._watch_velocity) if self._friction_on and self._watch_velocity else len(s0)
        if index >= kinks:  # a sliding joint stopped here: at rest exactly
            joint = self._watch_velocity[index - kinks]
            self._qd = list(self._qd)
            self._qd[joint] = 0.0
        self._substep(force, (1.0 - fraction) * h, depth + 1)

    def _rk4(self, force: list[float], h: float) -> None:
        q, qd, n, acc = self._q, self._qd, self.n, self._acceleration
        hh = 0.5 * h
        a1 = acc(q, qd, force)
        v2 = [qd[i] + hh * a1[i] for i in range(n)]
        a2 = acc([q[i] + hh * qd[i] for i in range(n)], v2, force)
        v3 = [qd[i] + hh * a2[i] for i in range(n)]
        a3 = acc([q[i] + hh * v2[i] for i in range(n)], v3, force)
        v4 = [qd[i] + h * a3[i] for i in range(n)]
        a4 = acc([q[i] + h * v3[i] for i in range(n)], v4, force)
        h6 = h / 6.0
        q_new = [q[i] + h6 * (qd[i] + 2.0 * (v2[i] + v3[i]) + v4[i]) for i in range(n)]
        qd_new = [qd[i] + h6 * (a1[i] + 2.0 * (a2[i] + a3[i]) + a4[i]) for i in range(n)]
        for i in self._locked:  # held joints (brake or stiction): position untouched to the bit, velocity 0
            q_new[i] = q[i]
            qd_new[i] = 0.0
        self._q, self._qd = q_new, qd_new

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
        command = self._checked_list(command, "command")
        tau_d = self._checked_list(disturbance, "disturbance") if disturbance is not None else None
        if self.estop_cause is not None:
            self._idle_period()
            return
        # the integrator replaces these lists rather than mutating them, and the brakes change
        # only through pending events: their state is copied only when there are some
        saved = (self._q, self._qd, self._tick, self.step_index, self._pending,
                 self.held.copy() if self._pending else None)
        try:
            if self._compiled is None:
                self._integrate(command, tau_d)
                self._check_state()
            else:
                self._compiled.advance(self, command, tau_d)
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
            self._q, self._qd, self._tick, self.step_index, self._pending, held = saved
            if held is not None:
                self.held[:] = held
                self._update_free_set()
            self.emergency_stop(f"{type(error).__name__}: {error}")
            self._idle_period()

    def _check_state(self) -> None:
        if not all(math.isfinite(x) for x in self._q) or not all(math.isfinite(x) for x in self._qd):
            raise ArithmeticError(f"non-finite state q={self._q}, qd={self._qd}")
        fastest = max(abs(x) for x in self._qd)
        if fastest > self.config.max_velocity:
            raise ArithmeticError(f"joint speed {fastest:.3g} rad/s exceeds max_velocity "
                                  f"{self.config.max_velocity:g} rad/s")

    def emergency_stop(self, cause: str) -> None:
        """Stop at once: every brake engaged, velocities zero, motor torque zero, until :meth:`reset`."""
        if self.estop_cause is None:
            self.estop_cause = cause
        self._pending = []
        self.held[:] = True
        self._qd = [0.0] * self.n
        self._applied = [0.0] * self.n
        self.drive.reset()
        self.brake_revision += 1
        self._update_free_set()

    def _idle_period(self) -> None:
        """One period of a stopped rig: time passes, nothing moves, no torque."""
        self._tick += self.substeps
        self.step_index += 1
        self._applied = [0.0] * self.n
        self._sense()

    def _integrate(self, command: list[float], tau_d: list[float] | None) -> None:
        drive = self.drive
        target = drive.target(command, tau_d, self._motor_mask_list)
        external = tau_d if tau_d is not None and not drive.motor_disturbance else None
        constant = drive.ideal
        applied = target if constant else [0.0] * self.n
        for _ in range(self.substeps):
            if self._pending and self._pending[0].tick <= self._tick:
                self._apply_due_events()
            torque = target if constant else drive.substep_torque(target)
            if not constant:
                applied = [a + t for a, t in zip(applied, torque)]
            self._substep(torque if external is None else [t + d for t, d in zip(torque, external)], self.substep)
            self._tick += 1
        if self._pending and self._pending[0].tick <= self._tick:
            # events due exactly at the end of the period act before the state is reported
            self._apply_due_events()
        self.step_index += 1
        self._applied = applied if constant else [a / self.substeps for a in applied]
        self._sense()

    def _apply_due_events(self) -> None:
        due = [e for e in self._pending if e.tick <= self._tick]
        self._pending = [e for e in self._pending if e.tick > self._tick]
        self._apply_brake_events(due)

    def _sense(self) -> None:
        """Encoder reading and velocity estimate of the current true state."""
        if self._compiled is not None:
            self._compiled.sense(self)
            return
        if self._noise.sigma:
            reading = [q + e for q, e in zip(self._q, self._noise.sample())]
        else:
            reading = self._q
        self._measured_position = quantize(reading, self.config.encoder_resolution)
        if self.config.velocity_from_encoder:
            self._measured_velocity = self._velocity.update(self._measured_position)
        else:
            self._measured_velocity = list(self._qd)  # ideal sensor: the true velocity

    def _checked_list(self, values: Iterable[float], name: str) -> list[float]:
        return checked_vector(values, self.n, name)

    def _checked_vector(self, values: Iterable[float], name: str) -> FloatArray:
        return np.array(self._checked_list(values, name))

    # -- sensors ---------------------------------------------------------------------------------
    def measurement(self) -> Measurement:
        """Sensor readings of the current state."""
        return Measurement(self.step_index, self.time, np.array(self._measured_position),
                           np.array(self._measured_velocity), np.array(self._applied))

    def measurement_lists(self) -> tuple[list[float], list[float], list[float]]:
        """``(position, velocity, effort)`` of :meth:`measurement` as lists (shared: do not modify)."""
        return self._measured_position, self._measured_velocity, self._applied

    def total_energy(self) -> float:
        """True kinetic plus potential energy of the plant (J)."""
        q = self.q
        return self.model.kinetic_energy(q, self.qd) + self.model.potential_energy(q)


def solve_spd(A: list[list[float]], b: list[float]) -> list[float]:
    """Solve ``A x = b`` for a small symmetric positive definite ``A`` (Cholesky, plain floats).

    Raises ``numpy.linalg.LinAlgError`` if ``A`` is not positive definite.
    """
    n = len(b)
    if n == 1:
        if not A[0][0] > 0.0:
            raise np.linalg.LinAlgError("matrix is not positive definite")
        return [b[0] / A[0][0]]
    if n == 2:
        (a, c), (_, d) = A
        det = a * d - c * c
        if not (a > 0.0 and det > 0.0):
            raise np.linalg.LinAlgError("matrix is not positive definite")
        return [(d * b[0] - c * b[1]) / det, (a * b[1] - c * b[0]) / det]
    if n == 3:  # Cholesky written out
        (a11, a12, a13), (_, a22, a23), (_, _, a33) = A
        if not a11 > 0.0:
            raise np.linalg.LinAlgError("matrix is not positive definite")
        l11 = math.sqrt(a11)
        l21, l31 = a12 / l11, a13 / l11
        d22 = a22 - l21 * l21
        if not d22 > 0.0:
            raise np.linalg.LinAlgError("matrix is not positive definite")
        l22 = math.sqrt(d22)
        l32 = (a23 - l31 * l21) / l22
        d33 = a33 - l31 * l31 - l32 * l32
        if not d33 > 0.0:
            raise np.linalg.LinAlgError("matrix is not positive definite")
        l33 = math.sqrt(d33)
        y1 = b[0] / l11
        y2 = (b[1] - l21 * y1) / l22
        y3 = (b[2] - l31 * y1 - l32 * y2) / l33
        x3 = y3 / l33
        x2 = (y2 - l32 * x3) / l22
        return [(y1 - l21 * x2 - l31 * x3) / l11, x2, x3]
    L = [[0.0] * n for _ in range(n)]
    for i in range(n):
        Li = L[i]
        for j in range(i + 1):
            Lj = L[j]
            acc = A[i][j]
            for k in range(j):
                acc -= Li[k] * Lj[k]
            if i == j:
                if not acc > 0.0:
                    raise np.linalg.LinAlgError("matrix is not positive definite")
                Li[i] = math.sqrt(acc)
            else:
                Li[j] = acc / Lj[j]
    y = [0.0] * n
    for i in range(n):
        acc = b[i]
        Li = L[i]
        for k in range(i):
            acc -= Li[k] * y[k]
        y[i] = acc / Li[i]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n):
            acc -= L[k][i] * x[k]
        x[i] = acc / L[i][i]
    return x
