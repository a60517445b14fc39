"""The controller's and the disturbance node's parameters, and the pure objects built from them.

The node shells declare these specs and hand the values to :func:`apa_experiment_from` /
:func:`gated_disturbance_from`; the ROS-free experiment (:mod:`uarm_control.experiment`) calls
the same functions on the same values (the shipped ``config/*.yaml`` over these defaults), so a
ROS run and a ROS-free run build exactly the same law and disturbance.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from .. import seed000
from ..contract import (
    COMPUTED_TORQUE,
    LAWS,
    NO_DISTURBANCE,
    REFERENCE,
    START_SERVICE,
    UARM2,
    UARM_JOINTS,
    ParameterSpec,
)
from ..models import build_model
from .apa import ApaExperiment, ApaSchedule
from .disturbances import GatedDisturbance
from .robust import load_law

__all__ = ["CONTROLLER_PARAMETERS", "DISTURBANCE_PARAMETERS", "TIME_ORIGINS", "control_period",
           "apa_experiment_from", "gated_disturbance_from"]

CONTROLLER_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("law", COMPUTED_TORQUE, f"{', '.join(LAWS)} ({COMPUTED_TORQUE}: computed torque + PD)"),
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
)

#: ``time_origin`` values of the disturbance node.
TIME_ORIGINS = ("plant", "experiment")

DISTURBANCE_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("profile", NO_DISTURBANCE, "none, td1 (seed 000 eq. 26) or td2 (eq. 27)"),
    ParameterSpec("joint", UARM_JOINTS[0], "joint the external torque acts on"),
    ParameterSpec("active_until", seed000.DISTURBANCE_ACTIVE_UNTIL,
                  "plant time (s) after which the disturbance is zero (end of phase 1)"),
    ParameterSpec("time_offset", 0.0, "plant time (s) of the experiment's t = 0 (time_origin plant)"),
    ParameterSpec("time_origin", TIME_ORIGINS[0],
                  "plant: t = plant time - time_offset (lockstep, plant reset to 0); experiment: t counts "
                  f"from the stamp of the controller's first {REFERENCE} (realtime)"),
)


def control_period(values: Mapping[str, Any]) -> tuple[int, float]:
    """``(period in whole ns, period in s)`` from ``rate_hz``; ``ValueError`` unless it is > 0."""
    rate = float(values["rate_hz"])
    if not (rate > 0.0 and math.isfinite(rate)):
        raise ValueError(f"rate_hz must be a positive number, got {values['rate_hz']!r}")
    period_ns = round(1e9 / rate)
    return period_ns, period_ns * 1e-9


def apa_experiment_from(values: Mapping[str, Any]) -> ApaExperiment:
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
    law = load_law(values["law"], values["design_file"], period, values["kv_phase1"])
    # the APA experiment is seed 000's, on the UArm II: its nominal model is the controller's model
    return ApaExperiment(build_model(UARM2), law.gains, law.robust, schedule,
                         coupling_floor=values["coupling_floor"], period=period)


def gated_disturbance_from(values: Mapping[str, Any], joint_names: Sequence[str]) -> GatedDisturbance:
    """The disturbance of the disturbance-node parameters ``values`` for a plant with ``joint_names``
    (``time_origin`` is the node's business: the result counts time from ``time_offset``)."""
    if values["time_origin"] not in TIME_ORIGINS:
        raise ValueError(f"time_origin must be one of {TIME_ORIGINS}, got {values['time_origin']!r}")
    return GatedDisturbance(values["profile"], values["joint"], tuple(joint_names),
                            float(values["active_until"]), float(values["time_offset"]))
