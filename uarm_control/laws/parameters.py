"""The controller's and the disturbance node's parameters, and the pure objects built from them.

The node shells declare these specs and hand the values to :func:`control_program_from`
(the APA experiment of seed 000, or a tracking run with seed 001's law) / :func:`gated_disturbance_from`;
the ROS-free experiment (:mod:`uarm_control.experiment`) calls the same functions on the same
values (the shipped ``config/*.yaml`` over these defaults), so a ROS run and a ROS-free run build
exactly the same law and disturbance.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .. import kernels, seed000, seed001
from ..contract import (
    ALL_LAWS,
    CHEN_HINF,
    COMPUTED_TORQUE,
    FLEXIBLE_JOINT,
    FLEXIBLE_JOINT_JOINTS,
    MODELS,
    NO_DISTURBANCE,
    REFERENCE,
    SEED004_METHODS,
    START_SERVICE,
    UARM2,
    UARM_JOINTS,
    ParameterSpec,
    check_rate,
)
from ..models import build_model
from ..synthesis.robotic_hinf import load_design_case, robotic_hinf_design
from .apa import ApaProgram, ApaSchedule
from .disturbances import GatedDisturbance
from .output_feedback import OutputFeedbackProgram
from .robust import load_law
from .tracking import QuinticMove, ReferenceModel, RoboticHinfLaw, TrackingProgram

__all__ = ["CONTROLLER_PARAMETERS", "DISTURBANCE_PARAMETERS", "TIME_ORIGINS", "REFERENCES", "control_period",
           "control_program_from", "apa_program_from", "tracking_program_from",
           "gated_disturbance_from"]

#: ``reference`` values of ``law:=chen_hinf``: quintic moves to ``targets_deg``, or eq. 6 of seed 001.
QUINTIC, REFERENCE_MODEL = "quintic", "reference_model"
REFERENCES = (QUINTIC, REFERENCE_MODEL)

CONTROLLER_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("law", COMPUTED_TORQUE, f"{', '.join(ALL_LAWS)} ({COMPUTED_TORQUE}: computed torque + PD)"),
    ParameterSpec("design_file", "", "design file (design --json); required for the robust laws"),
    ParameterSpec("targets_deg", list(seed000.TARGETS_DEG), "final joint positions (deg)"),
    ParameterSpec("autostart", True, f"start at the first plant state (else on {START_SERVICE})"),
    ParameterSpec("rate_hz", 1000.0, "control rate; must match the plant's state rate and the design's dt"),
    ParameterSpec("phase1_duration", seed000.PHASE1_DURATION, "T1: duration of joint 2's trajectory (s)"),
    ParameterSpec("switch_time", seed000.SWITCH_TIME, "start of the switch to phase 2 (s)"),
    ParameterSpec("phase2_end", seed000.PHASE2_END, "end of the phase-2 trajectories (s)"),
    ParameterSpec("final_time", seed000.FINAL_TIME, "T_f: end of the experiment, phase 3 (done) after it (s)"),
    ParameterSpec("brake_settle_time", 0.025, "plant time allowed for a brake to act (s)"),
    ParameterSpec("coupling_floor", 0.02, "guard on the phase-1 inertial coupling |M_21| (kg m^2)"),
    ParameterSpec("kv_phase1", float("nan"), "phase-1 Kv when no design file gives it (NaN: the project default)"),
    ParameterSpec("start_after_subscribers", 0,
                  f"start only once {REFERENCE} has this many subscribers (e.g. a recorder)"),
    ParameterSpec("hold_after_done", True,
                  "after final_time keep holding the targets; false: stop answering (a lockstep run ends at T_f)"),
    ParameterSpec("state_timeout", 0.0, "realtime rigs, opt-in: fault when an alive plant sends no new state for this "
                                        "long (wall s, counted only while this node is free); 0 = off. A dead plant "
                                        "(gone from the ROS graph) faults the run in both modes whatever this is"),
    ParameterSpec("brake_answer_timeout", 0.0, "opt-in: fault when a brake call stays unanswered this long (wall s, "
                                               "counted only while this node is free); 0 = off"),
    ParameterSpec("kernel", kernels.AUTO, "the APA law's computed torque and discrete controllers: compiled (numba), "
                                          "python (the reference) or auto (compiled when numba imports)"),
    # -- law chen_hinf (seed 001) on a fully actuated model ------------------------------------
    ParameterSpec("model", UARM2, f"the controller's nominal model for {CHEN_HINF}: {', '.join(MODELS)}"),
    ParameterSpec("design_case", "", f"{CHEN_HINF}: case of a seed-001 design file (design --seed 001); "
                                     "'' = design from hinf_gamma, hinf_R, hinf_Q"),
    ParameterSpec("hinf_gamma", math.inf, f"{CHEN_HINF}: attenuation level gamma (inf: Johansson's H2 law)"),
    ParameterSpec("hinf_R", [0.04], f"{CHEN_HINF}: R: one value (r I), n values (diagonal) or n*n (row-major)"),
    ParameterSpec("hinf_Q", [1.0], f"{CHEN_HINF}: diagonal of Q, 2n entries (one value: q I)"),
    ParameterSpec("reference", QUINTIC, f"{CHEN_HINF}: {QUINTIC} (every joint from its start to targets_deg "
                                        f"over move_duration) or {REFERENCE_MODEL} (seed 001, eq. 6)"),
    ParameterSpec("move_duration", seed000.SWITCH_TIME, f"{CHEN_HINF}, {QUINTIC}: duration of the move (s)"),
    ParameterSpec("reference_kp", [seed001.REFERENCE_KP], "eq. 6: diagonal of K_p"),
    ParameterSpec("reference_kv", [seed001.REFERENCE_KV], "eq. 6: diagonal of K_v"),
    ParameterSpec("reference_kr", [seed001.REFERENCE_KR], "eq. 6: diagonal of K_r"),
    ParameterSpec("reference_r", list(seed001.REFERENCE_DRIVE), "eq. 6: the driving signal r"),
    ParameterSpec("reference_q0", list(seed001.REFERENCE_INITIAL_POSITIONS), "eq. 6: q_r(0) (rad), at rest"),
)

#: ``time_origin`` values of the disturbance node.
TIME_ORIGINS = ("plant", "experiment")

DISTURBANCE_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("profile", NO_DISTURBANCE, "none, td1 (seed 000 eq. 26), td2 (eq. 27) or square (seed 001)"),
    ParameterSpec("joint", UARM_JOINTS[0], "joint(s) the external torque acts on, comma separated"),
    ParameterSpec("active_until", seed000.DISTURBANCE_ACTIVE_UNTIL,
                  "plant time (s) after which the disturbance is zero (end of phase 1)"),
    ParameterSpec("time_offset", 0.0, "plant time (s) of the experiment's t = 0 (time_origin plant)"),
    ParameterSpec("time_origin", TIME_ORIGINS[0],
                  "plant: t = plant time - time_offset (lockstep, plant reset to 0); experiment: t counts "
                  f"from the stamp of the controller's first {REFERENCE} (realtime)"),
    ParameterSpec("answer_ahead", False,
                  "lockstep, time_origin plant: with each state also answer the next one (its stamp predicted "
                  "from the last two), so the plant need not wait a round trip for the disturbance"),
    ParameterSpec("square_amplitude", seed001.SQUARE_WAVE_AMPLITUDE, "square: amplitude (N m)"),
    ParameterSpec("square_period", seed001.SQUARE_WAVE_PERIOD, "square: period (s), positive half first"),
)


def control_period(values: Mapping[str, Any]) -> tuple[int, float]:
    """``(period in whole ns, period in s)`` from ``rate_hz``; ``ValueError`` unless it is within
    :data:`~uarm_control.sim.parameters.RATE_RANGE_HZ`."""
    rate = check_rate(values["rate_hz"])
    period_ns = round(1e9 / rate)
    return period_ns, period_ns * 1e-9


#: Controller parameters that must be positive and finite (checked at start-up, with the name).
POSITIVE_CONTROLLER_PARAMETERS = ("final_time", "brake_settle_time")
#: Controller parameters that must be ≥ 0 (0: off).
OPTIONAL_CONTROLLER_TIMEOUTS = ("state_timeout", "brake_answer_timeout")


def control_program_from(
        values: Mapping[str, Any]) -> ApaProgram | TrackingProgram | OutputFeedbackProgram:
    """What the controller node runs for the parameters ``values``: seed 000's APA experiment for
    its laws, a tracking run for ``chen_hinf``."""
    for name in POSITIVE_CONTROLLER_PARAMETERS:
        value = values.get(name)
        if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive number, got {value!r}")
    check_rate(values["rate_hz"])
    for name in OPTIONAL_CONTROLLER_TIMEOUTS:
        value = values.get(name)
        if value is not None and not (isinstance(value, (int, float)) and not math.isnan(value) and value >= 0):
            raise ValueError(f"{name} must be >= 0 (0: off), got {value!r}")
    if values["law"] == CHEN_HINF:
        return tracking_program_from(values)
    if values["law"] in SEED004_METHODS:
        return output_feedback_program_from(values)
    return apa_program_from(values)


def output_feedback_program_from(values: Mapping[str, Any]) -> OutputFeedbackProgram:
    """``law:=lmi_hinf`` / ``lmi_hinf_nominal`` (seed 004): the discrete controller of that method
    from a seed-004 ``design_file`` on the flexible joint, ``u`` (motor torque) ``= K (−q_m)``."""
    if values["model"] != FLEXIBLE_JOINT:
        raise ValueError(f"law {values['law']} is for model {FLEXIBLE_JOINT}, got model {values['model']!r}")
    if not values["design_file"]:
        raise ValueError(f"law {values['law']} needs design_file (design --seed 004 --json PATH)")
    _, period = control_period(values)
    # imported here: the seed-004 design code brings cvxpy and python-control (≈1.4 s at every
    # start of a node or worker that builds no seed-004 controller)
    from ..synthesis.seed004.design_file import load_seed004_controller
    controller = load_seed004_controller(values["design_file"], values["law"], dt=period)
    model = build_model(FLEXIBLE_JOINT)
    motor = FLEXIBLE_JOINT_JOINTS[1]
    return OutputFeedbackProgram(model, controller, motor, motor, float(values["final_time"]))


def _diagonal(values: Sequence[float], n: int, name: str) -> list[float]:
    entries = [float(x) for x in values]
    if len(entries) == 1:
        entries *= n
    if len(entries) != n or not all(math.isfinite(x) for x in entries):
        raise ValueError(f"{name} needs 1 or {n} finite values, got {list(values)}")
    return entries


def _matrix(values: Sequence[float], n: int, name: str) -> np.ndarray:
    """An ``n x n`` matrix from 1 value (times I), ``n`` (diagonal) or ``n*n`` (row-major)."""
    entries = [float(x) for x in values]
    if len(entries) == n * n and n > 1:
        if not all(math.isfinite(x) for x in entries):
            raise ValueError(f"{name} must be finite, got {list(values)}")
        return np.array(entries).reshape(n, n)
    return np.diag(_diagonal(entries, n, name))


def tracking_program_from(values: Mapping[str, Any]) -> TrackingProgram:
    """``law:=chen_hinf``: seed 001's law on the nominal ``model`` (every joint active), tracking
    quintic moves or the reference model of eq. 6 until ``final_time``.

    Raises
    ------
    ValueError
        A parameter that makes no experiment (RoboticHinfError for the design's conditions).
    """
    model = build_model(values["model"])
    n = model.n
    _, period = control_period(values)
    if values["design_case"]:
        if not values["design_file"]:
            raise ValueError("design_case needs design_file (design --seed 001 --json PATH)")
        design = load_design_case(values["design_file"], values["design_case"])
    else:
        design = robotic_hinf_design(float(values["hinf_gamma"]), _matrix(values["hinf_R"], n, "hinf_R"),
                                     Q=np.diag(_diagonal(values["hinf_Q"], 2 * n, "hinf_Q")))
    law = RoboticHinfLaw(model, design)
    if values["reference"] == QUINTIC:
        targets = [math.radians(x) for x in values["targets_deg"]]
        if len(targets) != n:
            raise ValueError(f"targets_deg needs {n} angles for model {values['model']}, got {values['targets_deg']}")
        duration = float(values["move_duration"])
        if not (duration > 0.0 and math.isfinite(duration)):
            raise ValueError(f"move_duration must be a positive number, got {values['move_duration']}")

        def reference(q0, qd0):
            return QuinticMove(q0, targets, duration, qd0)
    elif values["reference"] == REFERENCE_MODEL:
        kp, kv, kr = [np.diag(_diagonal(values[k], n, k)) for k in ("reference_kp", "reference_kv", "reference_kr")]
        drive = _diagonal(values["reference_r"], n, "reference_r")
        start = _diagonal(values["reference_q0"], n, "reference_q0")
        ReferenceModel(kp, kv, kr, drive, start, period=period)  # checked now, not at the first state

        def reference(q0, qd0):
            return ReferenceModel(kp, kv, kr, drive, start, period=period)
    else:
        raise ValueError(f"reference must be one of {REFERENCES}, got {values['reference']!r}")
    return TrackingProgram(model, law, reference, float(values["final_time"]), period)


def apa_program_from(values: Mapping[str, Any]) -> ApaProgram:
    """The APA experiment of the controller parameters ``values`` (on the nominal UArm II model).

    Raises
    ------
    ValueError, DesignFileError
        A parameter that makes no experiment (the message says which and why).
    """
    targets = [math.radians(x) for x in values["targets_deg"]]
    if len(targets) != len(UARM_JOINTS):
        raise ValueError(f"targets_deg needs three angles (joint1..3), got {values['targets_deg']}")
    _, period = control_period(values)
    schedule = ApaSchedule(targets=tuple(targets), phase1_duration=values["phase1_duration"],
                           switch_time=values["switch_time"], phase2_end=values["phase2_end"],
                           final_time=values["final_time"], brake_settle_time=values["brake_settle_time"])
    kernel = str(values.get("kernel", kernels.AUTO))
    law = load_law(values["law"], values["design_file"], period, values["kv_phase1"], kernel)
    # the APA experiment is seed 000's, on the UArm II: its nominal model is the controller's model
    return ApaProgram(build_model(UARM2), law.gains, law.robust, schedule,
                         coupling_floor=values["coupling_floor"], period=period, kernel=kernel)


def gated_disturbance_from(values: Mapping[str, Any], joint_names: Sequence[str]) -> GatedDisturbance:
    """The disturbance of the disturbance-node parameters ``values`` for a plant with ``joint_names``
    (``time_origin`` is the node's business: the result counts time from ``time_offset``)."""
    if values["time_origin"] not in TIME_ORIGINS:
        raise ValueError(f"time_origin must be one of {TIME_ORIGINS}, got {values['time_origin']!r}")
    return GatedDisturbance(values["profile"], values["joint"], tuple(joint_names),
                            float(values["active_until"]), float(values["time_offset"]),
                            float(values["square_amplitude"]), float(values["square_period"]))
