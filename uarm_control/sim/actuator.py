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

__all__ = ["DISTURBANCE_INPUTS", "EXTERNAL", "MOTOR", "DriveSettings", "Drive", "deadzone"]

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


class Drive:
    """The drives' state (delay line, lagged torque) and one period's torque profile."""

    def __init__(self, settings: DriveSettings, substep: float) -> None:
        self.settings = settings
        self.n = n = len(settings.torque_limit)
        self._limit = list(settings.torque_limit)
        self._deadzone = list(settings.deadzone) or [0.0] * n
        self._motor_disturbance = settings.disturbance_input == MOTOR
        self._ideal = settings.command_delay == 0 and settings.time_constant == 0.0 and not any(self._deadzone)
        T = settings.time_constant
        if T > 0.0:
            self._decay = math.exp(-substep / T)
            self._mean_weight = (T / substep) * (1.0 - self._decay)  # mean of e^{-t/T} over a substep
        else:
            self._decay = self._mean_weight = 0.0
        self.reset()

    @property
    def motor_disturbance(self) -> bool:
        """Whether the disturbance enters at the amplifier (``disturbance_input: motor``)."""
        return self._motor_disturbance

    @property
    def ideal(self) -> bool:
        """No delay, no lag, no deadzone: the torque is the saturated command, constant over a period."""
        return self._ideal

    def reset(self) -> None:
        self._queue: deque[list[float]] = deque([[0.0] * self.n for _ in range(self.settings.command_delay)])
        self.torque = [0.0] * self.n  # the lagged motor torque now

    def target(self, command: Sequence[float], disturbance: Sequence[float] | None,
               enabled: Sequence[float]) -> list[float]:
        """Feed this period's command; returns the amplifier's saturated target torque τ* per joint."""
        if self.settings.command_delay:
            self._queue.append(list(command))
            command = self._queue.popleft()
        if self._motor_disturbance and disturbance is not None:
            command = [c + d for c, d in zip(command, disturbance)]
        dz, limit = self._deadzone, self._limit
        return [min(max(deadzone(c, dz[i]) * enabled[i], -limit[i]), limit[i]) for i, c in enumerate(command)]

    def substep_torque(self, target: list[float]) -> list[float]:
        """The mean torque over the next substep, advancing the lag by one substep."""
        if self._decay == 0.0:
            self.torque = list(target)
            return self.torque
        decay, weight = self._decay, self._mean_weight
        previous = self.torque
        self.torque = [t + (p - t) * decay for t, p in zip(target, previous)]
        return [t + (p - t) * weight for t, p in zip(target, previous)]
