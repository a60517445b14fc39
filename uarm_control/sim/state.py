"""The rig's state: everything that changes while it runs, laid out like the compiled kernel's state.

:class:`RigState` is to the rig what MuJoCo's ``mjData`` is to a simulation (or a Drake Context to
its System). Its numbers are one flat array :attr:`RigState.s` in the layout of
:func:`uarm_control.kernels.rig_period`'s state (blocks of ``n`` joints at the named offsets of
:class:`Layout`; for three joints exactly :data:`~uarm_control.kernels.S_Q` …): the true position
and velocity, the drive's lagged torque, the velocity filter's previous reading and estimate, the
measured position and velocity, the effort applied over the last period. Around it: the substep
counter and period index, the brakes (held joints, events waiting for their delay), the motors, the
drive's delay line, the encoder noise generator, and the bookkeeping of brake stops and the
emergency stop. The brake rules that change it (:func:`apply_due_events`, the inelastic stop) are
here too, used by both implementations of the period (:mod:`.period`, :mod:`.compiled`).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from .. import kernels
from ..models.base import FloatArray
from .actuator import empty_delay_line
from .nonidealities import EncoderNoise
from .params import RigParams

__all__ = ["BrakeEvent", "Layout", "RigState", "apply_brake_events", "apply_due_events"]


class Layout:
    """Offsets of the blocks of :attr:`RigState.s` for ``n`` joints (each block ``n`` long; the
    kernel's names: true ``Q``, ``QD``; lagged torque ``LAG``; the filter's ``PREV`` reading and
    ``EST`` estimate; measured ``POS``, ``VEL``; ``APPLIED`` effort; ``FASTEST`` joint speed)."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.Q, self.QD, self.LAG, self.PREV, self.EST, self.POS, self.VEL, self.APPLIED = (
            k * n for k in range(8))
        self.FASTEST = 8 * n
        self.SIZE = 8 * n + 1


# the kernel's layout is this one for three joints
_THREE = Layout(3)
assert (_THREE.Q, _THREE.QD, _THREE.LAG, _THREE.PREV, _THREE.EST, _THREE.POS, _THREE.VEL, _THREE.APPLIED,
        _THREE.FASTEST, _THREE.SIZE) == (kernels.S_Q, kernels.S_QD, kernels.S_LAG, kernels.S_PREV, kernels.S_EST,
                                         kernels.S_POS, kernels.S_VEL, kernels.S_APPLIED, kernels.S_FASTEST,
                                         kernels.S_SIZE)


@dataclass(order=True)
class BrakeEvent:
    """A brake change waiting for its delay: it acts at substep ``tick``."""

    tick: int
    joint: int = field(compare=False)
    engage: bool = field(compare=False)


class RigState:
    """The changing part of one rig, at time zero: at rest at ``positions``, the motors of
    ``motor_mask`` enabled, the joints ``brakes`` held."""

    def __init__(self, params: RigParams, positions: FloatArray, motor_mask: FloatArray,
                 brakes: tuple[int, ...]) -> None:
        n = params.n
        self.layout = layout = Layout(n)
        #: The numbers, at the offsets of :attr:`layout`.
        self.s = np.zeros(layout.SIZE)
        self.s[layout.Q:layout.Q + n] = positions
        #: Integrator substeps since time zero (brake events are due at a substep).
        self.tick = 0
        #: Periods since time zero: plant time is ``step_index * period_ns`` ns.
        self.step_index = 0
        #: The joints held by their brakes now.
        self.held = np.zeros(n, dtype=bool)
        self.held[list(brakes)] = True
        #: Brake changes waiting for their delay, in the order they fall due.
        self.pending: list[BrakeEvent] = []
        #: 1.0 where the joint's motor is enabled, 0.0 where it is off (passive).
        self.motor_mask: list[float] = [float(x) for x in motor_mask]
        #: The drive's delay line (commands still to reach the amplifier).
        self.delay_line: deque[list[float]] = empty_delay_line(params.drive)
        #: The encoder noise generator (restarted from its seed at time zero).
        self.noise = EncoderNoise(n, params.config.encoder_noise, params.config.noise_seed)
        #: Kinetic energy removed by brake stops since time zero (J).
        self.brake_energy_loss = 0.0
        #: Why the rig stopped itself (emergency stop), ``None`` while it runs.
        self.estop_cause: str | None = None
        #: Incremented whenever brakes engage or release (the rig carries it over a reset).
        self.brake_revision = 0
        self.free: list[int] = []
        self.braked: list[int] = []
        self.update_free_set()

    # -- named views of s ------------------------------------------------------------------------
    def block(self, offset: int) -> FloatArray:
        """The ``n`` numbers at ``offset`` (a view: writing it writes the state)."""
        return self.s[offset:offset + self.layout.n]

    def read(self, offset: int) -> list[float]:
        """The ``n`` numbers at ``offset`` as floats."""
        return self.s[offset:offset + self.layout.n].tolist()

    def write(self, offset: int, values: list[float] | FloatArray) -> None:
        self.s[offset:offset + self.layout.n] = values

    def update_free_set(self) -> None:
        """Recompute :attr:`free` and :attr:`braked` (call after :attr:`held` changed)."""
        self.free = np.flatnonzero(~self.held).tolist()
        self.braked = np.flatnonzero(self.held).tolist()


def apply_due_events(params: RigParams, state: RigState) -> bool:
    """Apply the brake events due at ``state.tick``; returns whether any were."""
    if not state.pending or state.pending[0].tick > state.tick:
        return False
    due = [e for e in state.pending if e.tick <= state.tick]
    state.pending = [e for e in state.pending if e.tick > state.tick]
    apply_brake_events(params, state, due)
    return True


def apply_brake_events(params: RigParams, state: RigState, events: list[BrakeEvent]) -> None:
    """Engage or release the brakes of ``events`` now; a joint newly held stops inelastically.

    The stop is an impulse along the held joints only, so the free joints' generalized momenta
    ``(M q̇)_F`` are conserved and their velocities jump by ``M_FF^{-1} M_FH q̇_H^-``; the kinetic
    energy lost is added to :attr:`RigState.brake_energy_loss`.
    """
    newly_held = [e.joint for e in events if e.engage and not state.held[e.joint]]
    for e in events:
        state.held[e.joint] = e.engage
    state.brake_revision += 1
    if newly_held:
        held, free = np.flatnonzero(state.held), np.flatnonzero(~state.held)
        model, layout = params.model, state.layout
        q, qd = state.block(layout.Q).copy(), state.block(layout.QD).copy()
        before = model.kinetic_energy(q, qd)
        if free.size:
            M = model.mass_matrix(q)
            qd[free] += np.linalg.solve(M[np.ix_(free, free)], M[np.ix_(free, held)] @ qd[held])
        qd[held] = 0.0
        state.write(layout.QD, qd)
        state.brake_energy_loss += before - model.kinetic_energy(q, qd)
    state.update_free_set()
