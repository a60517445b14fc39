"""The plant node's parameters, and the rig built from them (no ROS).

``plant_sim`` declares :func:`plant_parameter_specs` and builds its rig with :func:`rig_from`;
the ROS-free experiment does the same with the same values, so both run the same rig.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..contract import (
    LOCKSTEP,
    MODELS,
    PLANT_MODES,
    RESET_SERVICE,
    UARM2,
    ParameterSpec,
    check_rate,
    parameter_defaults,
)
from ..kernels import AUTO
from ..models import build_model, default_payload
from .actuator import EXTERNAL, MOTOR
from .config import RigConfig
from .params import rig_params
from .rig import RigSimulator

#: Largest |initial position| (rad): one revolution either way, the range of a revolute joint's
#: reading that means anything; beyond it a value is a typo (1e300 was accepted before).
MAX_INITIAL_POSITION = 2.0 * math.pi

#: Plant parameters that must be positive and finite (checked at start-up, with the name).
POSITIVE_PARAMETERS = ("watchdog_timeout", "republish_period", "service_timeout", "gil_switch_interval",
                       "max_velocity", "max_disturbance", "max_command_ratio")

__all__ = ["POSITIVE_PARAMETERS", "MAX_INITIAL_POSITION", "brake_list", "MODEL_PARAMETER", "plant_parameter_specs",
           "plant_parameter_defaults", "rig_from"]

#: Declared first: the other parameters' defaults depend on the model.
MODEL_PARAMETER = ParameterSpec("model", UARM2, f"{', '.join(MODELS)} (seeds 000, 001, 004)")


def plant_parameter_specs(model_name: str) -> list[ParameterSpec]:
    """Parameters of ``uarm_plant`` after ``model`` (their defaults depend on the model)."""
    model = build_model(model_name)
    n = model.n
    # the rig's own defaults (RigConfig's fields, resolved against the model by rig_params): stated once
    rig = rig_params(RigConfig(model=model_name), model)
    friction, drive = rig.friction, rig.drive
    return [
        ParameterSpec("joint_names", list(model.joint_names),
                      "the model's joints in model order (read-only: a params file may list them as a check)"),
        ParameterSpec("configuration", model.default_configuration,
                      "one letter per joint: A motor on, P motor off (passive)"),
        ParameterSpec("brakes_engaged", "", "joints braked at start, comma separated, e.g. 'joint3'"),
        ParameterSpec("mode", LOCKSTEP, " or ".join(PLANT_MODES)),
        ParameterSpec("rate_hz", RigConfig.rate_hz, "state publish / control rate (Hz)"),
        ParameterSpec("initial_positions", [0.0] * n, "initial joint positions (rad), model order"),
        ParameterSpec("ideal", RigConfig.ideal, "true turns off every non-ideality"),
        ParameterSpec("substeps", rig.substeps, "RK4 substeps per period"),
        ParameterSpec("gravity", model.default_gravity,
                      "gravitational acceleration in the plane of motion (m/s^2); 0 for the horizontal UArm II"),
        ParameterSpec("payload_mass", default_payload(model_name),
                      "unknown tip payload of the true plant (kg): the model mismatch"),
        ParameterSpec("link_mass_scale", [1.0] * n,
                      "true link masses over the model's (one factor per link; the controllers keep the model's)"),
        ParameterSpec("link_inertia_scale", [1.0] * n,
                      "true link central inertias over the model's (one factor per link)"),
        ParameterSpec("friction_viscous", list(friction.viscous),
                      "viscous friction per joint (N m s/rad)"),
        ParameterSpec("friction_coulomb", list(friction.coulomb),
                      "Coulomb friction per joint (N m)"),
        ParameterSpec("friction_static", list(friction.static),
                      "break-away (stiction) level per joint (N m): a joint at rest sticks while the torque "
                      "holding it stays below; below friction_coulomb: no excess (the level is friction_coulomb)"),
        ParameterSpec("friction_stribeck_velocity", friction.stribeck_velocity,
                      "speed over which the sliding friction falls from friction_static to friction_coulomb (rad/s)"),
        ParameterSpec("torque_limit", list(drive.torque_limit),
                      "motor torque limit per joint (N m)"),
        ParameterSpec("amplifier_deadzone", list(drive.deadzone),
                      "amplifier deadzone per joint (N m): |command| below it gives no torque, above it less by it"),
        ParameterSpec("command_delay", drive.command_delay, "whole periods between a command and the amplifier"),
        ParameterSpec("actuator_time_constant", drive.time_constant,
                      "first-order lag of the motor torque (s); 0: none"),
        ParameterSpec("disturbance_input", drive.disturbance_input,
                      f"{EXTERNAL}: the disturbance is a torque of its own; {MOTOR}: added to the motor command "
                      "before saturation (and reported in effort)"),
        ParameterSpec("encoder_resolution", RigConfig.encoder_resolution, "encoder quantum (rad)"),
        ParameterSpec("encoder_noise", RigConfig.encoder_noise,
                      "standard deviation of the encoder reading's noise (rad)"),
        ParameterSpec("noise_seed", RigConfig.noise_seed,
                      "seed of the encoder noise (the same seed gives the same run)"),
        ParameterSpec("velocity_cutoff_hz", RigConfig.velocity_cutoff_hz,
                      "low-pass cutoff of the differenced-encoder velocity (Hz)"),
        ParameterSpec("brake_engage_delay", RigConfig.brake_engage_delay, "brake engagement delay (s)"),
        ParameterSpec("brake_release_delay", RigConfig.brake_release_delay, "brake release delay (s)"),
        ParameterSpec("max_velocity", RigConfig.max_velocity,
                      f"emergency stop when a joint is faster than this (rad/s); cleared by {RESET_SERVICE}"),
        ParameterSpec("max_disturbance", 100.0, "a disturbance entry beyond this (N m) is rejected as malformed"),
        ParameterSpec("max_command_ratio", 10.0,
                      "a command entry beyond this times the joint's torque limit is rejected as malformed "
                      "(below it the amplifier saturates it)"),
        ParameterSpec("watchdog_timeout", 0.05,
                      "realtime: after this long without a command (s), zero torque and every brake engaged"),
        ParameterSpec("republish_period", 0.1, "lockstep: re-publish the waiting state this often (wall s)"),
        ParameterSpec("service_timeout", 5.0, "longest wait for a brake change before answering (wall s)"),
        ParameterSpec("gil_switch_interval", 0.0001,
                      "realtime: Python thread switch interval of the process (s), so the stepping thread "
                      "gets the interpreter back quickly"),
        ParameterSpec("kernel", RigConfig.kernel,
                      "implementation of the plant period: compiled (numba), python (the reference) "
                      "or auto (compiled when numba imports); models without a kernel run in python"),
        ParameterSpec("wait_for_disturbance", True,
                      "lockstep: once stamped disturbances arrive, wait for the answer to each step"),
        ParameterSpec("strict_lockstep", False,
                      "lockstep: once a stamped answer was seen, unstamped commands and disturbances are ignored "
                      "(counted on /diagnostics)"),
    ]


def plant_parameter_defaults(model_name: str = UARM2) -> dict[str, Any]:
    """``{name: default}`` of every plant parameter for ``model_name`` (``model`` included)."""
    return {MODEL_PARAMETER.name: model_name, **parameter_defaults(plant_parameter_specs(model_name))}


def _whole(value: Any, name: str) -> int:
    if isinstance(value, bool) or not float(value).is_integer():
        raise ValueError(f"{name} must be a whole number, got {value!r}")
    return int(value)


def brake_list(text: str, joint_names: Sequence[str]) -> list[str]:
    """The joints of ``brakes_engaged`` (``"joint1,joint3"``); ``ValueError`` for an empty entry
    between commas, a repeated joint or one the model does not have."""
    if not text.strip():
        return []
    entries = [part.strip() for part in text.split(",")]
    if any(not entry for entry in entries):
        raise ValueError(f"brakes_engaged has an empty entry: {text!r}")
    repeated = sorted({e for e in entries if entries.count(e) > 1})
    if repeated:
        raise ValueError(f"brakes_engaged names {', '.join(repeated)} more than once: {text!r}")
    unknown = [e for e in entries if e not in joint_names]
    if unknown:
        raise ValueError(f"brakes_engaged: {', '.join(unknown)} is not a joint of this model "
                         f"({', '.join(joint_names)})")
    return entries


#: How a plant parameter becomes its :class:`RigConfig` field, by the field's declared type: every
#: field of the rig's configuration that is a plant parameter (``model`` and ``kernel`` apart).
_CONVERTERS: dict[str, Any] = {
    "float": lambda value, name: float(value), "float | None": lambda value, name: float(value),
    "int": _whole, "int | None": lambda value, name: int(value), "bool": lambda value, name: bool(value),
    "str": lambda value, name: str(value), "tuple[float, ...] | None": lambda value, name: tuple(value)}
_RIG_FIELDS = {f.name: _CONVERTERS[str(f.type)] for f in dataclasses.fields(RigConfig)
               if f.name not in ("model", "kernel", "velocity_from_encoder")}


def rig_from(values: Mapping[str, Any]) -> RigSimulator:
    """The rig of the plant parameters ``values`` (``model`` and every :func:`plant_parameter_specs` name).

    Raises
    ------
    ValueError
        A parameter that makes no rig (the message says which and why).
    """
    model_name = values[MODEL_PARAMETER.name]
    expected_names = list(build_model(model_name).joint_names)
    if list(values["joint_names"]) != expected_names:
        raise ValueError(f"joint_names {values['joint_names']} do not match model {model_name!r}: {expected_names}")
    if values["mode"] not in PLANT_MODES:
        raise ValueError(f"mode must be one of {PLANT_MODES}, got {values['mode']!r}")
    for name in POSITIVE_PARAMETERS:
        if name in values and not (float(values[name]) > 0.0 and math.isfinite(float(values[name]))):
            raise ValueError(f"{name} must be a positive number, got {values[name]!r}")
    check_rate(values["rate_hz"])
    initial = [float(x) for x in values["initial_positions"]]
    if not all(math.isfinite(x) and abs(x) <= MAX_INITIAL_POSITION for x in initial):
        raise ValueError(f"initial_positions must be finite and within ±2π rad, got {values['initial_positions']}")
    brakes = brake_list(values["brakes_engaged"], expected_names)
    config = RigConfig(model=model_name, kernel=str(values.get("kernel", AUTO)),
                       **{name: convert(values[name], name) for name, convert in _RIG_FIELDS.items()})
    return RigSimulator(config, configuration=values["configuration"], brakes_engaged=brakes,
                        initial_positions=initial)
