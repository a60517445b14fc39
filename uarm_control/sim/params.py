"""The rig's parameters: everything fixed for a run, resolved once from its settings.

:class:`RigParams` is to the rig what MuJoCo's ``mjModel`` is to a simulation (or a Drake System's
parameters to its Context): the true robot model, the period and its substeps, friction, drive,
sensors, brake delays and the kernel in effect, frozen. :func:`rig_params` builds it from a
:class:`~.config.RigConfig` and is the one place where a setting left ``None`` takes its default
(the model's friction and torque limit; no static friction, no deadzone; the model's payload and
substeps). :meth:`RigParams.packed` is the flat array the compiled period reads
(:data:`uarm_control.kernels.P_K` …). What changes while the rig runs is :class:`~.state.RigState`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np

from .. import kernels
from ..models import RobotModel, build_model, default_payload
from .actuator import DriveSettings
from .config import RigConfig, per_joint
from .friction import StickSlipFriction

if TYPE_CHECKING:
    from ..models.planar_chain import PlanarChain

__all__ = ["RigParams", "rig_params", "has_kernel"]


@dataclass(frozen=True)
class RigParams:
    """The rig's fixed part (build it with :func:`rig_params`)."""

    config: RigConfig
    """The effective settings it was made from (``ideal`` applied)."""
    model: RobotModel
    """The plant's true model (payload, link scales and gravity applied)."""
    period_ns: int
    """The control period in whole nanoseconds: plant time is ``step_index * period_ns`` exactly."""
    substeps: int
    """RK4 substeps per period."""
    friction: StickSlipFriction
    drive: DriveSettings
    lag_decay: float
    """The drive lag's decay over one substep (0: no lag), :meth:`DriveSettings.lag_constants`."""
    lag_weight: float
    """The mean of the lag's decay over one substep (0: no lag)."""
    velocity_alpha: float
    """The velocity filter's pole ``e^{−2π f_c T}`` (0: plain backward difference)."""
    engage_ticks: int
    """Brake engagement delay in whole substeps (rounded up)."""
    release_ticks: int
    """Brake release delay in whole substeps (rounded up)."""
    kernel: str
    """The implementation of the period in effect: ``compiled`` or ``python`` (the reference)."""

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(self.model.joint_names)

    @property
    def period(self) -> float:
        """The control period T (s), ``period_ns * 1e-9``."""
        return self.period_ns * 1e-9

    @property
    def substep(self) -> float:
        """The integrator substep ``T / substeps`` (s)."""
        return self.period / self.substeps

    @property
    def torque_limit(self) -> tuple[float, ...]:
        return self.drive.torque_limit

    @property
    def friction_on(self) -> bool:
        return not self.friction.is_zero

    @property
    def watch_velocity(self) -> tuple[int, ...]:
        """The joints whose velocity reversals are located (those with a sliding level)."""
        return tuple(i for i, level in enumerate(self.friction.static_level) if level > 0.0)

    @property
    def has_kinks(self) -> bool:
        """Whether the model has switching functions of its own (a piecewise stiffness)."""
        return self.model.switching_functions([0.0] * self.n) is not None

    def packed(self) -> np.ndarray:
        """The flat parameter array of :func:`uarm_control.kernels.rig_period` (``P_SIZE`` floats).

        Raises ``ValueError`` for a rig without a kernel (:func:`has_kernel`).
        """
        if not has_kernel(self.model):
            raise ValueError(f"no compiled kernel for model {self.config.model!r} with {self.n} joints")
        K = kernels
        p = np.zeros(K.P_SIZE)
        # has_kernel() checked that the model is a plain PlanarChain (its dynamics) with kernel constants
        p[K.P_K:K.P_K + K.MODEL_CONSTANTS] = cast("PlanarChain", self.model).kernel_constants()
        f, watch = self.friction, self.watch_velocity
        p[K.P_VISCOUS:K.P_VISCOUS + 3] = f.viscous
        p[K.P_COULOMB:K.P_COULOMB + 3] = f.coulomb
        p[K.P_STATIC:K.P_STATIC + 3] = f.static
        p[K.P_LEVEL:K.P_LEVEL + 3] = f.static_level
        p[K.P_STICKS:K.P_STICKS + 3] = f.sticks
        p[K.P_WATCH:K.P_WATCH + 3] = [i in watch for i in range(3)]
        p[K.P_STRIBECK] = f.stribeck_velocity
        p[K.P_FRICTION_ON] = self.friction_on
        p[K.P_HAS_WATCH] = self.friction_on and bool(watch)
        p[K.P_DECAY], p[K.P_WEIGHT] = self.lag_decay, self.lag_weight
        p[K.P_CONSTANT] = self.drive.ideal
        p[K.P_H] = self.substep
        p[K.P_RESOLUTION] = self.config.encoder_resolution
        p[K.P_NOISE_ON] = self.config.encoder_noise != 0.0
        p[K.P_FROM_ENCODER] = bool(self.config.velocity_from_encoder)
        p[K.P_ALPHA] = self.velocity_alpha
        p[K.P_INV_PERIOD] = 1.0 / self.period
        p[K.P_MAX_VELOCITY] = self.config.max_velocity
        return p


def has_kernel(model: RobotModel) -> bool:
    """Whether ``model`` has a compiled period: the three-link relative-angle planar chain, no kinks,
    its dynamics not changed by a subclass."""
    from ..models.planar_chain import PlanarChain  # noqa: F811 - at run time, not only for the checker
    constants = getattr(model, "kernel_constants", None)
    return (model.n == 3 and model.switching_functions([0.0] * 3) is None and constants is not None
            and constants() is not None
            and type(model).mass_matrix_and_bias_lists is PlanarChain.mass_matrix_and_bias_lists)


def rig_params(config: RigConfig | None = None, model: RobotModel | None = None) -> RigParams:
    """The parameters of the rig ``config`` describes (``model``: a ready-made true model instead of
    ``config.model`` with its payload and scales). Raises ``ValueError`` for a setting that makes no rig."""
    cfg = (config or RigConfig()).effective()
    if model is None:
        payload = default_payload(cfg.model) if cfg.payload_mass is None else cfg.payload_mass
        model = build_model(cfg.model, payload_mass=payload, gravity=cfg.gravity,
                            link_mass_scale=cfg.link_mass_scale, link_inertia_scale=cfg.link_inertia_scale)
    n = model.n
    period_ns = round(1e9 / cfg.rate_hz)
    substeps = int(cfg.substeps or model.recommended_substeps)
    substep = period_ns * 1e-9 / substeps
    viscous = model.rig_friction[0] if cfg.friction_viscous is None else cfg.friction_viscous
    coulomb = model.rig_friction[1] if cfg.friction_coulomb is None else cfg.friction_coulomb
    static = 0.0 if cfg.friction_static is None else cfg.friction_static
    friction = StickSlipFriction(_joints(viscous, n, "friction_viscous"), _joints(coulomb, n, "friction_coulomb"),
                                 _joints(static, n, "friction_static"), float(cfg.friction_stribeck_velocity))
    limit = model.default_torque_limit if cfg.torque_limit is None else cfg.torque_limit
    deadzone = 0.0 if cfg.amplifier_deadzone is None else cfg.amplifier_deadzone
    drive = DriveSettings(_joints(limit, n, "torque_limit"), int(cfg.command_delay), float(cfg.actuator_time_constant),
                          _joints(deadzone, n, "amplifier_deadzone"), cfg.disturbance_input)
    decay, weight = drive.lag_constants(substep)
    period = period_ns * 1e-9
    cutoff = cfg.velocity_cutoff_hz
    alpha = math.exp(-2.0 * math.pi * cutoff * period) if cutoff > 0.0 else 0.0
    kernel = kernels.resolve_kernel(cfg.kernel)
    if kernel == kernels.COMPILED and not has_kernel(model):
        kernel = kernels.PYTHON
    return RigParams(cfg, model, period_ns, substeps, friction, drive, decay, weight, alpha,
                     math.ceil(cfg.brake_engage_delay / substep - 1e-9),
                     math.ceil(cfg.brake_release_delay / substep - 1e-9), kernel)


def _joints(values: float | tuple[float, ...], n: int, name: str) -> tuple[float, ...]:
    return tuple(per_joint(values, n, name).tolist())
