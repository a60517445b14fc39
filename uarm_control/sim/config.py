"""The rig's settings (:class:`RigConfig`) and the checks of its inputs, without the simulator."""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..contract import UARM2
from ..kernels import AUTO, KERNELS
from ..models.base import FloatArray

__all__ = ["DEFAULT_ENCODER_RESOLUTION", "RigConfig", "checked_vector", "per_joint", "parse_configuration"]

#: Encoder resolution of the emulated rig: 51 200 counts per joint revolution (rad).
DEFAULT_ENCODER_RESOLUTION = 2.0 * math.pi / 51200.0


def checked_vector(data: Iterable[float], n: int, what: str) -> list[float]:
    """``data`` as a list of ``n`` finite floats, or ``ValueError`` saying what is wrong (every
    input of the rig, from the simulator's API or from a message, is checked by this)."""
    try:
        values = [float(v) for v in data]
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be {n} numbers, got {data!r}") from None
    if len(values) != n:
        raise ValueError(f"{what} has {len(values)} entries, expected {n} (one per joint in model order)")
    bad = [i for i, v in enumerate(values) if not math.isfinite(v)]
    if bad:
        raise ValueError(f"{what} has non-finite entries at indices {bad}: {values}")
    return values


@dataclass(frozen=True)
class RigConfig:
    """Every setting of the emulated rig. ``ideal=True`` switches all non-idealities off.

    Per-joint settings accept one value for all joints or one per joint; ``None`` means the
    model's own default. Reasons for the defaults: ``docs/assumptions.md``.
    """

    model: str = UARM2
    rate_hz: float = 1000.0
    substeps: int | None = None
    ideal: bool = False
    gravity: float | None = None
    payload_mass: float | None = None
    #: Factors on the model's link masses and central inertias (one per link; ``None``: nominal).
    link_mass_scale: tuple[float, ...] | None = None
    link_inertia_scale: tuple[float, ...] | None = None
    friction_viscous: tuple[float, ...] | None = None
    friction_coulomb: tuple[float, ...] | None = None
    #: Break-away level per joint (N·m); below friction_coulomb: no Stribeck excess. ``None``: none.
    friction_static: tuple[float, ...] | None = None
    friction_stribeck_velocity: float = 0.02
    torque_limit: tuple[float, ...] | None = None
    encoder_resolution: float = DEFAULT_ENCODER_RESOLUTION
    #: Standard deviation of the encoder reading's noise (rad), and its generator's seed.
    encoder_noise: float = 0.0
    noise_seed: int = 0
    velocity_cutoff_hz: float = 100.0
    velocity_from_encoder: bool = True
    #: The drive (:mod:`.actuator`): delay in whole periods, torque lag (s), deadzone per joint (N·m).
    command_delay: int = 0
    actuator_time_constant: float = 0.0
    amplifier_deadzone: tuple[float, ...] | None = None
    #: ``external`` (a torque of its own) or ``motor`` (added to the command at the amplifier).
    disturbance_input: str = "external"
    brake_engage_delay: float = 0.015
    #: Emergency stop when a joint's speed exceeds this (rad/s): a runaway, not a motion.
    max_velocity: float = 100.0
    brake_release_delay: float = 0.010
    #: Implementation of the plant period: ``compiled`` (numba, :mod:`uarm_control.kernels`), ``python``
    #: (the reference), ``auto`` (compiled when numba imports). Models without a kernel run in Python.
    kernel: str = AUTO

    def __post_init__(self) -> None:
        if self.kernel not in KERNELS:
            raise ValueError(f"kernel must be one of {', '.join(KERNELS)}, got {self.kernel!r}")
        if not (self.rate_hz > 0.0 and math.isfinite(self.rate_hz)):
            raise ValueError(f"rate_hz must be a positive number, got {self.rate_hz}")
        if self.substeps is not None and (int(self.substeps) != self.substeps or self.substeps < 1):
            raise ValueError(f"substeps must be a positive integer, got {self.substeps}")
        if not (self.max_velocity > 0.0):
            raise ValueError(f"max_velocity must be > 0, got {self.max_velocity}")
        for name in ("brake_engage_delay", "brake_release_delay", "encoder_resolution", "encoder_noise",
                     "actuator_time_constant"):
            value = getattr(self, name)
            if not (value >= 0.0 and math.isfinite(value)):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")

    @property
    def period(self) -> float:
        """Control / publish period T (s)."""
        return 1.0 / self.rate_hz

    def effective(self) -> RigConfig:
        """This configuration with the non-idealities removed if ``ideal`` is set."""
        if not self.ideal:
            return self
        return replace(self, payload_mass=0.0, link_mass_scale=None, link_inertia_scale=None, friction_viscous=(0.0,),
                       friction_coulomb=(0.0,), friction_static=(0.0,), torque_limit=(math.inf,),
                       encoder_resolution=0.0, encoder_noise=0.0, velocity_cutoff_hz=0.0, velocity_from_encoder=False,
                       command_delay=0, actuator_time_constant=0.0, amplifier_deadzone=(0.0,),
                       brake_engage_delay=0.0, brake_release_delay=0.0)


def per_joint(values: float | Sequence[float], n: int, name: str) -> FloatArray:
    """``values`` as one float per joint: a single value for all ``n`` joints, or ``n`` values."""
    array = np.asarray(values, dtype=float).ravel()
    if array.size == 1:
        return np.full(n, float(array[0]))
    if array.size != n:
        raise ValueError(f"{name} needs 1 or {n} values, got {array.size}")
    return array


def parse_configuration(configuration: str, n: int) -> FloatArray:
    """``'APA'`` → motor-enabled mask ``[1, 0, 1]``; raises ``ValueError`` on bad input."""
    text = configuration.strip().upper()
    if len(text) != n or set(text) - {"A", "P"}:
        raise ValueError(f"configuration {configuration!r} must have {n} letters A (active) or P (passive)")
    return np.array([1.0 if c == "A" else 0.0 for c in text])
