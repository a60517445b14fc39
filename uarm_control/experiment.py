"""The ROS-free experiment: the rig, the law and the disturbance built from the same parameters
the nodes read, run in the loop the three nodes run in lockstep.

The loop: state k → controller (and disturbance) → one plant period. The controller is the
program in the session the controller node keeps around it
(:class:`~uarm_control.laws.session.ControlSession`). Brake requests go straight to the simulator,
which registers them at once (so no command is held), and are confirmed at the first state in which
the brake has acted, exactly as the plant's services answer. A ROS lockstep run of the same
parameters gives the same states bit for bit (``test/test_nodes_experiment.py``); this is the
physical limit of the design (what the nodes compute, minus messaging) and what the benchmarks
compare against.

:class:`ExperimentParameters` holds the three nodes' parameters (each node's defaults, overlaid
with what is given); :func:`build_experiment` makes the rig, law and disturbance from them;
:func:`run_loop` runs them. The shipped params files are read by the harness
(:func:`uarm_control.harness.config.experiment_parameters`).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from . import kernels
from .contract import UARM2, Phase, parameter_defaults
from .errors import UarmError
from .fused_loop import FusedLoop, fused_unavailable
from .laws.apa import ApaProgram, ApaSchedule
from .laws.disturbances import GatedDisturbance
from .laws.parameters import (
    CONTROLLER_PARAMETERS,
    DISTURBANCE_PARAMETERS,
    control_program_from,
    gated_disturbance_from,
)
from .laws.program import ControlProgram
from .laws.session import ControlSession, Reply
from .models.base import FloatArray
from .scoring.bagdata import RunData
from .sim.parameters import MODEL_PARAMETER, plant_parameter_defaults, rig_from
from .sim.rig import RigSimulator

__all__ = ["ExperimentParameters", "Experiment", "ExperimentRun", "build_experiment", "run_loop", "run_without_ros",
           "SelfCheckError"]


class SelfCheckError(UarmError, RuntimeError):
    """A run of this loop differs from the same run through the nodes (``harness.selfcheck``):
    the loop no longer computes what the nodes compute."""


@dataclass(frozen=True)
class ExperimentParameters:
    """The parameters of the plant, controller and disturbance nodes of one run.

    Each mapping overrides that node's defaults (the values its ``ParameterSpec`` list declares);
    :meth:`complete` gives every parameter's value, as the node would see it.
    """

    plant: Mapping[str, Any] = field(default_factory=dict)
    controller: Mapping[str, Any] = field(default_factory=dict)
    disturbance: Mapping[str, Any] = field(default_factory=dict)

    def complete(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
        """``(plant, controller, disturbance)`` with every parameter (defaults where not given)."""
        model = self.plant.get(MODEL_PARAMETER.name, UARM2)
        return ({**plant_parameter_defaults(model), **self.plant},
                {**parameter_defaults(CONTROLLER_PARAMETERS), **self.controller},
                {**parameter_defaults(DISTURBANCE_PARAMETERS), **self.disturbance})


@dataclass
class Experiment:
    """The three parts of one run, ready to step."""

    sim: RigSimulator
    program: ControlProgram
    disturbance: GatedDisturbance


def build_experiment(parameters: ExperimentParameters) -> Experiment:
    """The rig, the APA experiment and the gated disturbance of ``parameters`` (no ROS).

    Raises
    ------
    ValueError, DesignFileError
        A parameter that makes no experiment.
    """
    plant, controller, disturbance = parameters.complete()
    sim = rig_from(plant)
    return Experiment(sim, control_program_from(controller), gated_disturbance_from(disturbance, sim.joint_names))


def run_without_ros(parameters: ExperimentParameters, duration: float | None = None, *,
                    stop_on_fault: bool = False, kernel: str = kernels.AUTO) -> ExperimentRun:
    """:func:`build_experiment` then :func:`run_loop`: the run the nodes make in lockstep, without ROS."""
    parts = build_experiment(parameters)
    return run_loop(parts.sim, parts.program, parts.disturbance, duration, stop_on_fault=stop_on_fault,
                    kernel=kernel)


@dataclass
class ExperimentRun:
    """Time series of one run, one row per plant state (what the bags of a ROS run hold)."""

    time: FloatArray
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray
    disturbance: FloatArray
    phase: np.ndarray
    reference: FloatArray
    """Desired positions (rad), NaN for joints not controlled at that state."""
    brake_log: list[tuple[float, str, bool]] = field(default_factory=list)

    @property
    def final_error_deg(self) -> FloatArray:
        return np.degrees(self.final_targets - self.position[-1])

    final_targets: FloatArray = field(default_factory=lambda: np.zeros(3))
    faulted: bool = False
    """The experiment faulted (``run_loop(stop_on_fault=True)``: the rows end at the fault)."""
    fault_reason: str = ""
    """Why it faulted, as the law says."""
    joint_names: tuple[str, ...] = ()
    """The rig's joints, in the columns' order."""

    @property
    def stamps_ns(self) -> np.ndarray:
        """Plant time of each row (ns), as the plant stamps its states."""
        return np.rint(self.time * 1e9).astype(np.int64)

    def run_data(self, name: str = "<ROS-free run>",
                 custom_data: Mapping[str, str] | None = None) -> RunData:
        """This run as the scoring functions take a bag (:class:`~uarm_control.scoring.RunData`):
        the same grid, the references with the phase of the state they answer, the phase changes at
        their state's stamp, the disturbance and the command (the law's torque is the effort here
        only on an ideal drive, so ``command`` is left out). ``experiment_window`` and ``score_run``
        then compute what they compute on the bag of the same run through the nodes."""
        stamps = self.stamps_ns
        has_reference = ~np.all(np.isnan(self.reference), axis=1)
        phase = self.phase.tolist()
        changes = [k for k in range(len(phase)) if k == 0 or phase[k] != phase[k - 1]]
        return RunData(name, list(self.joint_names), stamps, self.position, self.effort, self.reference,
                       phases=[(int(stamps[k]), int(phase[k])) for k in changes],
                       custom_data=dict(custom_data or {}), velocity=self.velocity,
                       disturbance_torque=self.disturbance,
                       reference_phases=[(int(stamps[k]), int(phase[k])) for k in np.flatnonzero(has_reference)])

    @classmethod
    def from_run_data(cls, data: RunData, final_targets: ArrayLike | None = None) -> ExperimentRun:
        """The rows of a run read from its bag (:func:`~uarm_control.scoring.load_run`), as this
        loop gives them: time ``stamps_ns · 1e-9``, the phase of each row from the references'
        ``phase=<n>`` (carried forward), the disturbance answers (0 where none was recorded)."""
        n = data.position.shape[1]
        said = dict(data.reference_phases)
        phase, current = np.zeros(len(data.stamps_ns), dtype=int), 0
        for k, stamp in enumerate(data.stamps_ns.tolist()):
            current = said.get(stamp, current)
            phase[k] = current
        disturbance = (np.zeros_like(data.position) if data.disturbance_torque is None
                       else np.nan_to_num(data.disturbance_torque, nan=0.0))
        velocity = np.full_like(data.position, np.nan) if data.velocity is None else data.velocity
        return cls(data.stamps_ns * 1e-9, data.position, velocity, data.effort, disturbance, phase, data.reference,
                   final_targets=np.full(n, np.nan) if final_targets is None else np.asarray(final_targets, float),
                   joint_names=tuple(data.joint_names))

    def truncated(self, rows: int) -> ExperimentRun:
        """The first ``rows`` rows (a faulted run ends at its fault)."""
        return ExperimentRun(self.time[:rows], self.position[:rows], self.velocity[:rows], self.effort[:rows],
                             self.disturbance[:rows], self.phase[:rows], self.reference[:rows], self.brake_log,
                             self.final_targets, self.faulted, self.fault_reason, self.joint_names)


def run_loop(sim: RigSimulator, experiment: ControlProgram,
            disturbance: Callable[[float], ArrayLike] | None = None,
            duration: float | None = None, *, stop_on_fault: bool = False,
            kernel: str = kernels.AUTO) -> ExperimentRun:
    """Run ``experiment`` (the APA experiment or a tracking run) on ``sim`` from its current state
    for ``duration`` s of plant time (default: the schedule's ``final_time``); ``disturbance(t)``
    gives the torque per joint.

    A fault of the experiment raises ``RuntimeError``; with ``stop_on_fault`` the run is returned
    instead, its rows ending at the state the law faulted on and ``fault_reason`` set.

    ``kernel``: ``auto`` runs the quiet periods in the fused loop (:mod:`uarm_control.fused_loop`)
    where the run allows it, ``compiled`` requires it (``ValueError`` saying why not), ``python``
    runs every period here, the reference. The results are the same to the bit."""
    duration = experiment.schedule.final_time if duration is None else duration
    steps = round(duration / sim.period)
    n = sim.n
    rows = steps + 1
    run = ExperimentRun(np.zeros(rows), np.zeros((rows, n)), np.zeros((rows, n)), np.zeros((rows, n)),
                        np.zeros((rows, n)), np.zeros(rows, dtype=int), np.full((rows, n), np.nan),
                        final_targets=np.full(n, np.nan) if experiment.targets is None
                        else np.array(experiment.targets), joint_names=tuple(sim.joint_names))
    session = ControlSession(experiment)  # autostart, hold_after_done: every state answered
    index = {joint: i for i, joint in enumerate(sim.joint_names)}
    no_disturbance = np.zeros(n)
    fused = _fused(sim, experiment, disturbance, run, kernel)
    m = sim.measurement()
    k = 0
    while k < rows:
        if fused is not None:
            end = fused.run(k, session)
            if end > k:  # rows k .. end - 1 run compiled: the next is the reference's
                k, m = end, sim.measurement()
                continue
        if session.unanswered:
            for joint, engage in list(session.unanswered.items()):
                if sim.brake_state(index[joint]) == engage:
                    session.brake_answered(joint, True, f"{joint} brake {'engaged' if engage else 'released'}")
        answer = session.answer(sim.time_ns, m.position, m.velocity)  # plant time sim.time_ns * 1e-9 = m.time
        if answer.kind is Reply.WAIT:
            # only the APA experiment's step waits for a brake confirmation (returns None)
            settle_time = cast(ApaSchedule, experiment.schedule).brake_settle_time
            raise RuntimeError(f"brake confirmation missing at t={m.time:.4f} s: the plant's brake delay "
                               f"exceeds brake_settle_time ({settle_time} s)")
        out = answer.output
        assert out is not None  # every answer to a state but WAIT carries the program's output
        for request in out.brake_requests:
            sim.request_brake(index[request.joint], request.engage)
            run.brake_log.append((m.time, request.joint, request.engage))
        if answer.kind is Reply.HOLD:
            session.release()  # the rig has registered the requests already: nothing to wait for
        tau_d = no_disturbance if disturbance is None else np.asarray(disturbance(m.time), float)
        run.time[k], run.position[k], run.velocity[k], run.effort[k] = m.time, m.position, m.velocity, m.effort
        run.disturbance[k], run.phase[k] = tau_d, int(out.phase)
        for joint, value in zip(out.reference_joints, out.reference_position):
            run.reference[k, index[joint]] = value
        if k < rows - 1:
            m = sim.step(out.torque, tau_d)
        if out.phase == Phase.FAULT:
            if stop_on_fault:
                run.faulted, run.fault_reason = True, experiment.fault_reason
                return run.truncated(k + 1)
            raise RuntimeError(f"the experiment faulted at t={m.time:.4f} s: {experiment.fault_reason}")
        k += 1
    return run


def _fused(sim: RigSimulator, program: ControlProgram, disturbance: Callable[[float], ArrayLike] | None,
           run: ExperimentRun, kernel: str) -> FusedLoop | None:
    """The fused loop of this run: ``compiled`` needs it (``ValueError`` saying why not), ``auto``
    takes it where it can, ``python`` never."""
    if kernels.resolve_kernel(kernel) == kernels.PYTHON:
        return None
    reason = fused_unavailable(sim, program, disturbance)
    if reason:
        if kernel == kernels.COMPILED:
            raise ValueError(f"the fused loop cannot run this experiment: {reason}")
        return None
    assert isinstance(program, ApaProgram) and (disturbance is None or isinstance(disturbance, GatedDisturbance))
    return FusedLoop(sim, program, disturbance, (run.time, run.position, run.velocity, run.effort, run.disturbance,
                                                 run.phase, run.reference))
