"""The compiled period: :func:`uarm_control.kernels.rig_period` behind the :class:`~.period.Period` signature.

:class:`CompiledPeriod` is built once from a rig's :class:`~.params.RigParams` (packed into the
kernel's parameter array) and runs on the :class:`~.state.RigState`, whose array is already in the
kernel's layout: a period is one kernel call on it. The drive's delay line, the brake events and
the noise generator stay in Python: a period with a brake event due is run substep by substep,
the events applied between the substeps as the reference (:class:`~.period.PythonPeriod`) does.

The kernel is the reference's arithmetic; numba's math functions may differ from CPython's in the
last bit, so the two paths agree to about 1e-12, not bit for bit (``test/test_sim_compiled.py``).
"""
from __future__ import annotations

import numpy as np

from .. import kernels as K
from .actuator import target_torque
from .params import RigParams
from .state import RigState, apply_due_events

__all__ = ["CompiledPeriod"]

_FULL = K.INTEGRATE | K.SENSE | K.CHECK
_FINISH = K.SENSE | K.CHECK
#: The kernel inputs' blocks (:data:`uarm_control.kernels.U_TARGET`, ``U_EXTERNAL``).
_TARGET, _EXTERNAL = slice(K.U_TARGET, K.U_TARGET + 3), slice(K.U_EXTERNAL, K.U_EXTERNAL + 3)
_APPLIED = slice(K.S_APPLIED, K.S_APPLIED + 3)


class CompiledPeriod:
    """The compiled period of one rig's parameters (a :class:`~.period.Period`)."""

    def __init__(self, params: RigParams) -> None:
        self.params = params
        self.p = params.packed()
        self.u = np.zeros(K.U_SIZE)
        self.constant = params.drive.ideal
        self._external = not params.drive.motor_disturbance
        self._noisy = params.config.encoder_noise != 0.0
        self._no_noise = np.zeros((1, 3))

    def advance(self, state: RigState, command: list[float], tau_d: list[float] | None) -> None:
        s, u, p = state.s, self.u, self.p
        target = target_torque(self.params.drive, state.delay_line, command, tau_d, state.motor_mask)
        u[_TARGET] = target
        if tau_d is not None and self._external:
            u[_EXTERNAL] = tau_d
            u[K.U_HAS_EXTERNAL] = 1.0
        else:
            u[K.U_HAS_EXTERNAL] = 0.0
        if not self.constant:
            s[_APPLIED] = 0.0
        noise, row = state.noise.peek() if self._noisy else (self._no_noise, 0)
        nsub = self.params.substeps
        if not state.pending or state.pending[0].tick > state.tick + nsub:
            status = K.rig_period(s, u, p, state.held, noise, row, nsub, _FULL)
            if status != K.NOT_POSITIVE_DEFINITE:
                state.tick += nsub
        else:  # a brake event falls due in this period: substep by substep, events in Python between
            for _ in range(nsub):
                apply_due_events(self.params, state)
                status = K.rig_period(s, u, p, state.held, noise, row, 1, K.INTEGRATE)
                if status != K.OK:
                    break
                state.tick += 1
            else:
                apply_due_events(self.params, state)
                status = K.rig_period(s, u, p, state.held, noise, row, 0, _FINISH)
        if status != K.NOT_POSITIVE_DEFINITE and self._noisy:
            state.noise.skip()
        if status == K.NOT_POSITIVE_DEFINITE:
            raise np.linalg.LinAlgError("matrix is not positive definite")
        state.step_index += 1
        if self.constant:
            s[_APPLIED] = target
        else:
            s[_APPLIED] /= nsub
        if status != K.OK:
            self._raise(status, state)

    def sense(self, state: RigState) -> None:
        noise, row = state.noise.peek() if self._noisy else (self._no_noise, 0)
        status = K.rig_period(state.s, self.u, self.p, state.held, noise, row, 0, K.SENSE)
        if self._noisy:
            state.noise.skip()
        if status != K.OK:
            self._raise(status, state)

    def _raise(self, status: int, state: RigState) -> None:
        """The exception the reference raises for ``status`` (same type and message)."""
        if status == K.READING_NAN:
            raise ValueError("cannot convert float NaN to integer")
        if status == K.READING_INFINITE:
            raise OverflowError("cannot convert float infinity to integer")
        q, qd = state.read(state.layout.Q), state.read(state.layout.QD)
        if status == K.NON_FINITE_STATE:
            raise ArithmeticError(f"non-finite state q={q}, qd={qd}")
        if status == K.TOO_FAST:
            raise ArithmeticError(f"joint speed {state.s[K.S_FASTEST]:.3g} rad/s exceeds max_velocity "
                                  f"{self.params.config.max_velocity:g} rad/s")
        raise np.linalg.LinAlgError("matrix is not positive definite")
