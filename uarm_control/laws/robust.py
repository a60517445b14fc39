"""The robust part of the law: the discrete controller run each period, and loading a law.

The robust controllers are designed on the generalized plant whose error dynamics read
``ë = −K_p e − K_v ė + u`` with measurement ``y = e`` (``synthesis.generalized_plant``), while
computed torque closes ``ë = −K_p e − K_v ė − v`` (eq. 5 with the robust term ``v``). So the
term added to eq. 5 is ``v = −u``, ``u = K(y)`` (docs/assumptions.md, C4):
:func:`robust_correction` is the one place that says so.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .. import kernels, seed000
from ..contract import APA_LAWS, COMPUTED_TORQUE
from ..models.base import FloatArray
from ..synthesis.design_file import (
    DiscreteController,
    design_gains,
    load_discrete_controller,
)
from .computed_torque import PdGains

__all__ = ["RobustController", "DiscreteControllerRunner", "LawSetup", "robust_correction", "default_gains",
           "load_law"]

#: The two control phases of configuration APA.
PHASES = (1, 2)


class RobustController(Protocol):
    """A discrete linear controller ``u_k = K(y_k)`` run once per control period."""

    def reset(self) -> None:
        """Zero the controller state."""

    def update(self, y: Sequence[float]) -> FloatArray:
        """Output ``u_k`` for measurement ``y_k`` and advance the state one period."""


class DiscreteControllerRunner:
    """A :class:`~uarm_control.synthesis.design_file.DiscreteController` of the design file, run:
    ``update(e)`` once per control period returns ``u[k]`` and advances the state (a
    :class:`RobustController`)."""

    def __init__(self, controller: DiscreteController, kernel: str = kernels.AUTO) -> None:
        self.controller = controller
        #: ``compiled`` (:func:`uarm_control.kernels.state_space_step`) or ``python``
        #: (:meth:`DiscreteController.step`, numpy): the same sums, rounded in another order.
        self.kernel = kernels.resolve_kernel(kernel)
        if self.kernel == kernels.COMPILED:
            self._matrices = tuple(np.ascontiguousarray(m, dtype=float)
                                   for m in (controller.A, controller.B, controller.C, controller.D))
        self.x = controller.initial_state()

    @property
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` as the compiled kernel takes them (contiguous float64)."""
        if self.kernel != kernels.COMPILED:
            raise ValueError("the matrices are packed for the compiled kernel only")
        A, B, C, D = self._matrices
        return A, B, C, D

    def reset(self) -> None:
        """Back to ``x = 0`` (e.g. at a phase switch)."""
        self.x = self.controller.initial_state()

    def update(self, e: Sequence[float]) -> np.ndarray:
        """Controller output ``u[k]`` for the error sample ``e[k] = q_d − q`` (advances the state)."""
        if self.kernel == kernels.PYTHON:
            u, self.x = self.controller.step(self.x, e)
            return u
        A, B, C, D = self._matrices
        y = np.array(e, dtype=float).reshape(D.shape[1])
        u = np.empty(C.shape[0])
        x = self.x.copy()  # a new array per step, as the reference makes (a caller may keep the old one)
        kernels.state_space_step(A, B, C, D, x, y, u)
        self.x = x
        return u


def robust_correction(controller: RobustController, error: Sequence[float]) -> list[float]:
    """The computed-torque robust term ``v_k = −u_k``, ``u_k = K(e_k)`` (advances the controller)."""
    return [-float(u) for u in controller.update(error)]


@dataclass(frozen=True)
class LawSetup:
    """What a law needs at run time: the gains of each phase and its robust controllers."""

    gains: dict[int, PdGains]
    """``{1: PdGains (joint 2), 2: PdGains (joints 1, 3)}``."""
    robust: dict[int, RobustController | None]
    """``{1: K1, 2: K2}``; ``None`` for computed torque alone."""


def default_gains(kv_phase1: float | None = None) -> dict[int, PdGains]:
    """Table 2 of seed 000 with the phase-1 Kv read as :data:`~uarm_control.seed000.PHASE1_KV_READING`
    (``kv_phase1`` overrides it; ``None`` or NaN keep it)."""
    kv1 = seed000.PHASE1_KV_READING if kv_phase1 is None or math.isnan(kv_phase1) else float(kv_phase1)
    kv = {1: (kv1,), 2: seed000.TABLE_2_KV[2]}
    return {phase: PdGains.of(seed000.TABLE_2_KP[phase], kv[phase]) for phase in PHASES}


def load_law(law: str, design_file: str, period: float, kv_phase1: float | None = None,
             kernel: str = kernels.AUTO) -> LawSetup:
    """Gains and robust controllers of ``law``.

    The robust laws take the discrete controllers and the Kp, Kv they were designed for from
    the design file, which must have been discretized at the control period. ``ct`` takes its
    Kp, Kv from the design file too when one is given (the same gains as the robust laws),
    else Table 2's defaults. ``kernel`` selects how the discrete controllers run
    (:class:`DiscreteControllerRunner`).

    Raises
    ------
    ValueError
        Unknown law, or a robust law without a design file.
    DesignFileError
        The design file is unreadable, lacks the law, or was discretized at another period.
    """
    if law not in APA_LAWS:
        raise ValueError(f"unknown law {law!r} for the APA experiment; known: {', '.join(APA_LAWS)}")
    no_robust: dict[int, RobustController | None] = {phase: None for phase in PHASES}
    if not design_file:
        if law != COMPUTED_TORQUE:
            raise ValueError(f"law {law!r} needs design_file (write one with 'design --json PATH')")
        return LawSetup(default_gains(kv_phase1), no_robust)
    if law == COMPUTED_TORQUE:
        designed = design_gains(design_file)
        return LawSetup({ph: PdGains.of(*designed[ph]) for ph in PHASES}, no_robust)
    robust: dict[int, RobustController | None]
    gains, robust = {}, {}
    for phase in PHASES:
        controller = load_discrete_controller(design_file, phase, law, dt=period)
        gains[phase] = PdGains.of(controller.Kp, controller.Kv)
        robust[phase] = DiscreteControllerRunner(controller, kernel)
    return LawSetup(gains, robust)
