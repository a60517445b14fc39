"""The fused loop: the quiet periods of :func:`uarm_control.experiment.run_loop` in one compiled call.

Most periods of the APA experiment do nothing but the stage's law: no brake request, confirmation,
settle deadline, stage change, brake event or refill of the noise block falls in them. There,
:func:`uarm_control.kernels.apa_segment` runs the rows one after the other in compiled code — the
law (:meth:`~uarm_control.laws.apa.ApaProgram.stage_law`), the drive and the rig's period — with
the reference's arithmetic in the reference's order. Every other row, and any row the kernel hands
back (a non-finite torque, a failed period), is the Python loop's: the reference path, unchanged,
and the one the nodes run. A fused run therefore equals the reference run bit for bit
(``test/test_fused_loop.py``); the sweeps' self-check compares it with the nodes as well.

:func:`fused_unavailable` says why a run cannot be fused (then ``run_loop`` takes the reference
path): only the APA program with its compiled law and compiled discrete controllers, on a
three-joint rig with the compiled period, disturbed by a :class:`~uarm_control.laws.disturbances.GatedDisturbance`
(a pure function of plant time, evaluated beforehand) or by nothing.
"""
from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from . import kernels
from .laws.apa import ApaProgram
from .laws.disturbances import GatedDisturbance
from .laws.program import ControlProgram
from .laws.robust import DiscreteControllerRunner
from .laws.session import ControlSession
from .sim.compiled import CompiledPeriod
from .sim.rig import RigSimulator

__all__ = ["FusedLoop", "fused_unavailable"]


def fused_unavailable(sim: RigSimulator, program: ControlProgram, disturbance: Callable[[float], Any] | None) -> str:
    """Why this run cannot take the fused loop (``""``: it can)."""
    if not kernels.AVAILABLE:
        return f"numba did not import ({kernels.IMPORT_ERROR})"
    if type(program) is not ApaProgram:
        return f"the program is a {type(program).__name__}, not the APA experiment"
    if any(name in vars(program) for name in ("step", "stage_law", "steady_until")):
        return "the program's step is wrapped (the fused loop would not call it)"
    if program.kernel != kernels.COMPILED:
        return "the law's computed torque is the Python reference (kernel: python)"
    for phase, controller in program.robust.items():
        if controller is not None and not (isinstance(controller, DiscreteControllerRunner)
                                           and controller.kernel == kernels.COMPILED):
            return f"the phase-{phase} robust controller is not a compiled DiscreteControllerRunner"
    if not isinstance(sim.implementation, CompiledPeriod) or sim.n != 3:
        return "the rig's period is not the compiled three-joint kernel"
    if disturbance is not None and not isinstance(disturbance, GatedDisturbance):
        return f"the disturbance is a {type(disturbance).__name__}, not a GatedDisturbance"
    return ""


class FusedLoop:
    """The compiled rows of one ``run_loop`` call, from the rig's current state: :meth:`run` runs as
    many quiet rows as follow ``k``, writing them into ``rows_out`` (the run's time, position,
    velocity, effort, disturbance, phase and reference arrays, one row per state)."""

    def __init__(self, sim: RigSimulator, program: ApaProgram, disturbance: GatedDisturbance | None,
                 rows_out: tuple[np.ndarray, ...]) -> None:
        rows = len(rows_out[0])
        self.sim, self.program, self.rows, self.rows_out = sim, program, rows, rows_out
        period = sim.implementation
        assert isinstance(period, CompiledPeriod)  # fused_unavailable checked it
        self.period = period
        drive = sim.params.drive
        self.limit = np.array(drive.torque_limit, dtype=float)
        self.deadzone = np.array(drive.deadzone or (0.0,) * sim.n, dtype=float)
        self.depth = drive.command_delay
        constants = getattr(program.model, "kernel_constants", lambda: None)()
        assert constants is not None  # the law is compiled: the model has its kernel's constants
        self.constants = np.array(constants, dtype=float)
        self.noisy = sim.config.encoder_noise != 0.0
        # the disturbance of every row, as run_loop asks it (a pure function of plant time)
        first, period_ns = sim.step_index, sim.period_ns
        self.disturbance = np.zeros((rows, sim.n))
        if disturbance is not None:
            for k in range(rows):
                t = (first + k) * period_ns * 1e-9
                if disturbance.is_open(t):  # else zero
                    self.disturbance[k] = disturbance(t)
        self._no_noise = np.zeros((1, sim.n))

    def run(self, k: int, session: ControlSession) -> int:
        """Run the quiet rows from row ``k`` on; returns the first row not run (``k`` if row ``k``
        is not quiet: the caller runs it with the reference loop)."""
        sim, program, state = self.sim, self.program, self.sim.state
        if session.holding or session.faulted or state.estop_cause is not None:
            return k
        law = program.stage_law()
        if law is None:
            return k
        nsub, first, period_ns = sim.substeps, state.step_index, sim.period_ns
        last = self.rows - 1  # the last row has no period after it: the reference's
        if state.pending:  # a brake event falls due in the period of row k + j, j >= this
            ahead = state.pending[0].tick - state.tick - nsub
            last = min(last, k + max(0, (ahead + nsub - 1) // nsub))
        period = self.period
        noise, row = state.noise.peek() if self.noisy else (self._no_noise, 0)
        if self.noisy:
            last = min(last, k + noise.shape[0] - row)
        last = program.steady_until(lambda j: (first + (j - k)) * period_ns * 1e-9, k, last)
        if last <= k:
            return k
        if law.robust is not None:
            assert isinstance(law.robust, DiscreteControllerRunner)
            A, B, C, D = law.robust.matrices
            x = np.array(law.robust.x, dtype=float)
        else:
            A = B = C = D = np.zeros((0, 0))
            x = np.zeros(0)
        gains = np.array(law.gains.Kp + law.gains.Kv, dtype=float)
        traj = np.array([[segment.t0, segment.t1, *segment.coefficients[:, 0]] for segment in law.trajectories])
        depth = self.depth
        line = np.array(list(state.delay_line), dtype=float).reshape(depth, sim.n)
        end, head, guards, _ = kernels.apa_segment(
            k, last, first, period_ns, program.period, law.law, int(law.phase), traj, self.constants, gains,
            program.coupling_floor, law.robust is not None, A, B, C, D, x,
            state.s, period.u, period.p, state.held, noise, row, self.noisy, nsub, self.limit, self.deadzone,
            np.array(state.motor_mask, dtype=float), sim.params.drive.motor_disturbance, line, 0, self.disturbance,
            *self.rows_out)
        done = end - k
        if done:
            state.step_index += done
            state.tick += done * nsub
            if self.noisy:
                state.noise.skip(done)
            if depth:
                state.delay_line = deque(line[(head + i) % depth].tolist() for i in range(depth))
            if law.robust is not None:
                law.robust.x = x
            program.guard_activations += guards
        return int(end)
