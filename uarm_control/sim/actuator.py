"""The drive between the controller's command and the joint: transport delay, amplifier deadzone,
saturation and a first-order torque lag, with the disturbance injected outside or at the amplifier.

Per joint and period (command ``u_k`` received with state k):

1. **delay**: the amplifier sees ``u_{k−d}`` (``d = command_delay`` whole periods; zeros before the
   first commands);
2. **disturbance input**: ``external`` — τ_d is a torque of its own on the joint (a torque device,
   seed 000's eqs. 26–27 as written); ``motor`` — τ_d is added to the delayed command at the
   amplifier input (a rig without a torque device injects it in software), so it is saturated,
   lagged and part of the reported effort;
3. **deadzone** ``δ``: ``u ↦ sign(u) max(0, |u| − δ)`` (amplifier offset / motor dead band);
4. **saturation** at ±torque_limit, and zero where the motor is off;
5. **lag**: the torque follows that target with time constant ``T_a``,
   ``τ(t+h) = τ* + (τ(t) − τ*) e^{−h/T_a}``; over each integrator substep of length ``h`` the joint
   gets the exact mean ``τ* + (τ(t) − τ*) (T_a/h)(1 − e^{−h/T_a})``. ``T_a = 0``: no lag.

The reported effort of a period is the mean torque the motor applied over it.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["DISTURBANCE_INPUTS", "EXTERNAL", "MOTOR", "DriveSettings", "deadzone", "empty_delay_line",
           "substep_torque", "target_torque"]

EXTERNAL, MOTOR = "external", "motor"
DISTURBANCE_INPUTS = (EXTERNAL, MOTOR)


def deadzone(u: float, width: float) -> float:
    """``sign(u) max(0, |u| − width)``: continuous, zero inside ``[−width, width]``."""
    if width <= 0.0:
        return u
    if u > width:
        return u - width
    if u < -width:
        return u + width
    return 0.0


@dataclass(frozen=True)
class DriveSettings:
    """Settings of the drives of every joint."""

    torque_limit: tuple[float, ...]
    command_delay: int = 0
    time_constant: float = 0.0
    deadzone: tuple[float, ...] = ()
    disturbance_input: str = EXTERNAL

    def __post_init__(self) -> None:
        n = len(self.torque_limit)
        if any(not (x >= 0.0) for x in self.torque_limit):
            raise ValueError("torque limits must be >= 0")
        if int(self.command_delay) != self.command_delay or self.command_delay < 0:
            raise ValueError(f"command_delay must be a whole number of periods >= 0, got {self.command_delay}")
        if not (self.time_constant >= 0.0 and math.isfinite(self.time_constant)):
            raise ValueError(f"actuator_time_constant must be finite and >= 0, got {self.time_constant}")
        if len(self.deadzone) not in (0, n) or any(not (x >= 0.0 and math.isfinite(x)) for x in self.deadzone):
            raise ValueError(f"amplifier_deadzone needs {n} finite values >= 0, got {list(self.deadzone)}")
        if self.disturbance_input not in DISTURBANCE_INPUTS:
            raise ValueError(f"disturbance_input must be one of {DISTURBANCE_INPUTS}, got {self.disturbance_input!r}")

    @property
    def motor_disturbance(self) -> bool:
        """Whether the disturbance enters at the amplifier (``disturbance_input: motor``)."""
        return self.disturbance_input == MOTOR

    @property
    def ideal(self) -> bool:
        """No delay, no lag, no deadzone: the torque is the saturated command, constant over a period."""
        return self.command_delay == 0 and self.time_constant == 0.0 and not any(self.deadzone)

    def lag_constants(self, substep: float) -> tuple[float, float]:
        """``(e^{−h/T_a}, (T_a/h)(1 − e^{−h/T_a}))`` for substeps of ``h`` s: the lag's decay over a
        substep and the mean of ``e^{−t/T_a}`` over it (both 0 without lag)."""
        T = self.time_constant
        if T > 0.0:
            decay = math.exp(-substep / T)
            return decay, (T / substep) * (1.0 - decay)
        return 0.0, 0.0


def empty_delay_line(settings: DriveSettings) -> deque[list[float]]:
    """The delay line at start: ``command_delay`` periods of zero command."""
    n = len(settings.torque_limit)
    return deque([[0.0] * n for _ in range(settings.command_delay)])


def target_torque(settings: DriveSettings, delay_line: deque[list[float]], command: Sequence[float],
                  disturbance: Sequence[float] | None, enabled: Sequence[float]) -> list[float]:
    """Feed this period's command through ``delay_line`` (advanced in place); returns the amplifier's
    saturated target torque τ* per joint."""
    if settings.command_delay:
        delay_line.append(list(command))
        command = delay_line.popleft()
    if settings.disturbance_input == MOTOR and disturbance is not None:
        command = [c + d for c, d in zip(command, disturbance)]
    dz, limit = settings.deadzone or (0.0,) * len(command), settings.torque_limit
    return [min(max(deadzone(c, dz[i]) * enabled[i], -limit[i]), limit[i]) for i, c in enumerate(command)]


def substep_torque(target: list[float], lag: list[float], decay: float, weight: float) -> list[float]:
    """The mean torque over the next substep; advances the lagged torque ``lag`` by one substep in place."""
    if decay == 0.0:
        lag[:] = target
        return list(target)
    mean = [t + (p - t) * weight for t, p in zip(target, lag)]
    lag[:] = [t + (p - t) * decay for t, p in zip(target, lag)]
    return mean
