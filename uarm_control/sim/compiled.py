"""The rig's compiled period: :func:`uarm_control.kernels.rig_period` driven from a :class:`RigSimulator`.

:class:`CompiledPeriod` replaces :meth:`RigSimulator._integrate` + ``_check_state`` and
:meth:`RigSimulator._sense` when the rig runs with ``kernel: compiled``. The simulator keeps its
state as it always does (plain lists; brake events, the emergency stop, the noise generator and
the drive's delay line stay in Python): each call copies the state into one flat array, lets the
kernel run the period, and copies it back. A period with a brake event due is run substep by
substep, the events applied in Python between the substeps, as the reference does.

The kernel is the reference's arithmetic; numba's math functions may differ from CPython's in the
last bit, so the two paths agree to about 1e-12, not bit for bit (``test/test_sim_compiled.py``).
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, cast

import numpy as np

from .. import kernels as K

if TYPE_CHECKING:
    from ..models.planar_chain import PlanarChain
    from .rig import RigSimulator

__all__ = ["CompiledPeriod", "supports"]

_FULL = K.INTEGRATE | K.SENSE | K.CHECK
_FINISH = K.SENSE | K.CHECK


#: The kernel state's blocks (:data:`uarm_control.kernels.S_Q` …), three joints each.
_Q, _QD, _LAG, _PREV, _EST, _POS, _VEL, _APPLIED = (
    slice(offset, offset + 3) for offset in (K.S_Q, K.S_QD, K.S_LAG, K.S_PREV, K.S_EST, K.S_POS, K.S_VEL, K.S_APPLIED))
#: The kernel inputs' blocks (:data:`uarm_control.kernels.U_TARGET`, ``U_EXTERNAL``).
_TARGET, _EXTERNAL = slice(K.U_TARGET, K.U_TARGET + 3), slice(K.U_EXTERNAL, K.U_EXTERNAL + 3)


def supports(rig: RigSimulator) -> bool:
    """Whether the rig's model has a kernel (the three-link relative-angle planar chain, no kinks)."""
    constants = getattr(rig.model, "kernel_constants", None)
    return (rig.n == 3 and not rig._has_kinks and constants is not None and constants() is not None
            and _plain_model(rig.model))


def _plain_model(model) -> bool:
    # a subclass that changes the dynamics would not be what the kernel computes
    from ..models.planar_chain import PlanarChain
    return type(model).mass_matrix_and_bias_lists is PlanarChain.mass_matrix_and_bias_lists


class CompiledPeriod:
    """The compiled period of one rig (its parameters packed once)."""

    def __init__(self, rig: RigSimulator) -> None:
        if not supports(rig):
            raise ValueError(f"no compiled kernel for model {rig.config.model!r} with {rig.n} joints")
        p = self.p = np.zeros(K.P_SIZE)
        # supports() checked that the model is a PlanarChain (its dynamics) with kernel constants
        p[K.P_K:K.P_K + K.MODEL_CONSTANTS] = cast("PlanarChain", rig.model).kernel_constants()
        f = rig.friction
        p[K.P_VISCOUS:K.P_VISCOUS + 3] = f.viscous
        p[K.P_COULOMB:K.P_COULOMB + 3] = f.coulomb
        p[K.P_STATIC:K.P_STATIC + 3] = f.static
        p[K.P_LEVEL:K.P_LEVEL + 3] = f.static_level
        p[K.P_STICKS:K.P_STICKS + 3] = f.sticks
        p[K.P_WATCH:K.P_WATCH + 3] = [i in rig._watch_velocity for i in range(3)]
        p[K.P_STRIBECK] = f.stribeck_velocity
        p[K.P_FRICTION_ON] = rig._friction_on
        p[K.P_HAS_WATCH] = rig._friction_on and bool(rig._watch_velocity)
        drive = rig.drive
        p[K.P_DECAY], p[K.P_WEIGHT] = drive._decay, drive._mean_weight
        self.constant = drive.ideal
        p[K.P_CONSTANT] = self.constant
        p[K.P_H] = rig.substep
        p[K.P_RESOLUTION] = rig.config.encoder_resolution
        p[K.P_NOISE_ON] = rig._noise.sigma != 0.0
        self.from_encoder = bool(rig.config.velocity_from_encoder)
        p[K.P_FROM_ENCODER] = self.from_encoder
        p[K.P_ALPHA] = rig._velocity.alpha
        p[K.P_INV_PERIOD] = 1.0 / rig._velocity.period
        p[K.P_MAX_VELOCITY] = rig.config.max_velocity
        self.s = np.zeros(K.S_SIZE)
        self.u = np.zeros(K.U_SIZE)
        self._no_noise = np.zeros((1, 3))
        self._noisy = rig._noise.sigma != 0.0

    # -- the rig's hooks ---------------------------------------------------------------------------
    def advance(self, rig: RigSimulator, command: list[float], tau_d: list[float] | None) -> None:
        """One period: ``RigSimulator._integrate`` then ``_check_state`` (raising what they raise)."""
        drive, s, u = rig.drive, self.s, self.u
        target = drive.target(command, tau_d, rig._motor_mask_list)
        u[_TARGET] = target
        if tau_d is not None and not drive.motor_disturbance:
            u[_EXTERNAL] = tau_d
            u[K.U_HAS_EXTERNAL] = 1.0
        else:
            u[K.U_HAS_EXTERNAL] = 0.0
        s[_Q] = rig._q
        s[_QD] = rig._qd
        constant = self.constant
        if not constant:
            s[_LAG] = drive.torque
            s[_APPLIED] = 0.0
        noise, row = rig._noise.peek() if self._noisy else (self._no_noise, 0)
        nsub = rig.substeps
        pending = rig._pending
        if not pending or pending[0].tick > rig._tick + nsub:
            status = K.rig_period(s, u, self.p, rig.held, noise, row, nsub, _FULL)
            if status != K.NOT_POSITIVE_DEFINITE:
                rig._tick += nsub
        else:  # a brake event falls due in this period: substep by substep, events in Python between
            for _ in range(nsub):
                if rig._pending and rig._pending[0].tick <= rig._tick:
                    self._apply_due_events(rig)
                status = K.rig_period(s, u, self.p, rig.held, noise, row, 1, K.INTEGRATE)
                if status != K.OK:
                    break
                rig._tick += 1
            else:
                if rig._pending and rig._pending[0].tick <= rig._tick:
                    self._apply_due_events(rig)
                status = K.rig_period(s, u, self.p, rig.held, noise, row, 0, _FINISH)
        if status != K.NOT_POSITIVE_DEFINITE and self._noisy:
            rig._noise.skip()
        if status == K.NOT_POSITIVE_DEFINITE:
            raise np.linalg.LinAlgError("matrix is not positive definite")
        if not constant:
            drive.torque = s[_LAG].tolist()
        rig._q = s[_Q].tolist()
        rig._qd = s[_QD].tolist()
        rig.step_index += 1
        rig._applied = target if constant else [a / nsub for a in s[_APPLIED].tolist()]
        if status == K.OK:
            rig._measured_position = s[_POS].tolist()
            rig._measured_velocity = s[_VEL].tolist()
            return
        self._raise(status, rig)

    def sense(self, rig: RigSimulator) -> None:
        """``RigSimulator._sense``: the encoder reading and velocity estimate of the current state."""
        s = self.s
        s[_Q] = rig._q
        s[_QD] = rig._qd
        noise, row = rig._noise.peek() if self._noisy else (self._no_noise, 0)
        status = K.rig_period(s, self.u, self.p, rig.held, noise, row, 0, K.SENSE)
        if self._noisy:
            rig._noise.skip()
        if status != K.OK:
            self._raise(status, rig)
        rig._measured_position = s[_POS].tolist()
        rig._measured_velocity = s[_VEL].tolist()

    def reset_velocity(self, position: Sequence[float]) -> None:
        """``VelocityEstimator.reset``: start from reading ``position`` with a zero estimate."""
        self.s[_PREV] = position
        self.s[_EST] = 0.0

    @staticmethod
    def _apply_due_events(rig: RigSimulator) -> None:
        compiled = rig._compiled
        assert compiled is not None  # called only from advance(), which the rig calls as rig._compiled
        s = compiled.s
        rig._q, rig._qd = s[_Q].tolist(), s[_QD].tolist()
        rig._apply_due_events()
        s[_Q] = rig._q
        s[_QD] = rig._qd

    def _raise(self, status: int, rig: RigSimulator) -> None:
        """The exception the reference raises for ``status`` (same type and message)."""
        if status == K.READING_NAN:
            raise ValueError("cannot convert float NaN to integer")
        if status == K.READING_INFINITE:
            raise OverflowError("cannot convert float infinity to integer")
        if status == K.NON_FINITE_STATE:
            raise ArithmeticError(f"non-finite state q={rig._q}, qd={rig._qd}")
        if status == K.TOO_FAST:
            raise ArithmeticError(f"joint speed {self.s[K.S_FASTEST]:.3g} rad/s exceeds max_velocity "
                                  f"{rig.config.max_velocity:g} rad/s")
        raise np.linalg.LinAlgError("matrix is not positive definite")
