"""External torque disturbances of seed 000, eqs. 26–27, and the experiment's gated profile.

.. math::  \\tau_{d1}(t) = 0.5\\, e^{-3(t - t_{d1})} \\sin(4\\pi(t - t_{d1})),\\ t \\ge t_{d1} = 0.25\\,s
           \\ (0 \\text{ before})

.. math::  \\tau_{d2}(t) = 0.3\\, e^{-(t - t_{d2})^2 / (2\\mu^2)} \\sin(0.8\\pi(t - t_{d2})),
           \\ \\mu = 0.3,\\ t_{d2} = 1.0\\,s

The printed eq. 26 reads ``e^{-3(t-d_1)}`` and eq. 27 ``e^{-(t-d_2)^2/2μ^2}``: ``d_1, d_2`` are
the onset times ``t_{d1}, t_{d2}`` (docs/assumptions.md, C9). The constants are in
:mod:`uarm_control.seed000`. The experiment applies a profile to one joint during phase 1 only:
:class:`GatedDisturbance`, the one implementation of that gate (node, ROS-free experiment,
benchmarks and tests).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

from .. import seed000, seed001, seed004
from ..contract import DISTURBANCE_PROFILES, SQUARE

T_D1 = seed000.T_D1
T_D2 = seed000.T_D2
MU = seed000.TAU_D2_MU


def tau_d1(t: float, t_d1: float = T_D1) -> float:
    """Eq. 26 (N·m): a decaying 2 Hz oscillation starting at ``t_d1``."""
    if t < t_d1:
        return 0.0
    x = t - t_d1
    return seed000.TAU_D1_AMPLITUDE * math.exp(-seed000.TAU_D1_DECAY * x) * math.sin(seed000.TAU_D1_FREQUENCY * x)


def tau_d2(t: float, t_d2: float = T_D2, mu: float = MU) -> float:
    """Eq. 27 (N·m): a Gaussian-windowed 0.4 Hz sine centred on ``t_d2``."""
    x = t - t_d2
    return seed000.TAU_D2_AMPLITUDE * math.exp(-x * x / (2.0 * mu * mu)) * math.sin(seed000.TAU_D2_FREQUENCY * x)


def square_wave(t: float, amplitude: float = seed001.SQUARE_WAVE_AMPLITUDE,
                period: float = seed001.SQUARE_WAVE_PERIOD) -> float:
    """Seed 001's exogenous disturbance: ``±amplitude`` square wave of ``period``, ``+`` first, from t = 0."""
    if t < 0.0:
        return 0.0
    return amplitude if (t % period) < 0.5 * period else -amplitude


def steps_and_chirps(t: float) -> float:
    """Seed 004's Fig. 7(a) as read (:data:`uarm_control.seed004.FIG7_STEPS`, ``FIG7_CHIRPS``): a sum
    of steps and linear chirps ``a sin(2π (f0 τ + (f1 − f0) τ² / (2T)))``, ``τ = t − start``."""
    value = 0.0
    for start, end, level in seed004.FIG7_STEPS:
        if start <= t < end:
            value += level
    for start, end, amplitude, f0, f1 in seed004.FIG7_CHIRPS:
        if start <= t < end:
            tau, span = t - start, end - start
            value += amplitude * math.sin(2.0 * math.pi * (f0 * tau + (f1 - f0) * tau * tau / (2.0 * span)))
    return value


def no_disturbance(t: float) -> float:
    """The ``none`` profile: zero torque."""
    return 0.0


PROFILES: dict[str, Callable[[float], float]] = dict(zip(DISTURBANCE_PROFILES, (no_disturbance, tau_d1, tau_d2,
                                                                              square_wave, steps_and_chirps)))


def disturbance_profile(name: str) -> Callable[[float], float]:
    """The scalar torque profile ``name`` (``none``, ``td1``, ``td2``) as a function of time."""
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"unknown disturbance profile {name!r}; known: {', '.join(PROFILES)}") from None


@dataclass(frozen=True)
class GatedDisturbance:
    """Profile ``profile`` on the joint(s) ``joint`` of ``joint_names`` while ``t − time_offset < active_until``.

    ``joint`` names one joint or several, comma separated (seed 001 disturbs both). The gate is
    plant time (seed 000's "during the first control phase", 2.0 s; ``inf`` for none), not the
    controller's phase topic, whose arrival order relative to the states is not deterministic.
    ``square_amplitude`` and ``square_period`` shape the ``square`` profile (seed 001).
    """

    profile: str
    joint: str
    joint_names: tuple[str, ...]
    active_until: float = seed000.DISTURBANCE_ACTIVE_UNTIL
    time_offset: float = 0.0
    square_amplitude: float = seed001.SQUARE_WAVE_AMPLITUDE
    square_period: float = seed001.SQUARE_WAVE_PERIOD

    def __post_init__(self) -> None:
        disturbance_profile(self.profile)  # raises on an unknown name
        if not self.joints:
            raise ValueError("the disturbance needs a joint")
        for joint in self.joints:
            if joint not in self.joint_names:
                raise ValueError(f"disturbance joint {joint!r} is not a joint of the model {list(self.joint_names)}")
        if math.isnan(self.active_until) or not math.isfinite(self.time_offset):
            raise ValueError("active_until must be a number (inf: always on) and time_offset finite")
        if not (math.isfinite(self.square_amplitude) and self.square_period > 0.0
                and math.isfinite(self.square_period)):
            raise ValueError(f"square_amplitude must be finite and square_period > 0, got "
                             f"{self.square_amplitude}, {self.square_period}")

    @cached_property
    def joints(self) -> tuple[str, ...]:
        return tuple(part.strip() for part in self.joint.split(",") if part.strip())

    @property
    def joint_index(self) -> int:
        """Index of the first disturbed joint."""
        return self.joint_names.index(self.joints[0])

    @cached_property  # (read at every period: parsed once)
    def joint_indices(self) -> tuple[int, ...]:
        return tuple(self.joint_names.index(joint) for joint in self.joints)

    def is_open(self, t: float) -> bool:
        """Whether the gate is open at plant time ``t`` (s) (else :meth:`at` is all zeros)."""
        return t - self.time_offset < self.active_until

    def torque(self, local_time: float) -> float:
        """The scalar torque (N·m) at experiment time ``local_time`` (s) (0 once the gate closed)."""
        if not local_time < self.active_until:
            return 0.0
        if self.profile == SQUARE:
            return square_wave(local_time, self.square_amplitude, self.square_period)
        return disturbance_profile(self.profile)(local_time)

    def at(self, t: float) -> list[float]:
        """Torque per joint (N·m) at plant time ``t`` (s): the profile on :attr:`joints`, zeros elsewhere."""
        values = [0.0] * len(self.joint_names)
        value = self.torque(t - self.time_offset)
        for index in self.joint_indices:
            values[index] = value
        return values

    __call__ = at
