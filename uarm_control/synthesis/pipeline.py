"""The complete design of seed 000: every phase (1, 2) and method (h2, hinf, h2hinf, mu).

:func:`design_phase` builds the generalized plant of one phase (:class:`~.methods.PhaseContext`),
runs each requested method of :mod:`.methods`, turns each continuous controller into the digital
controller the node runs (:func:`~.digital.digitalize`: reduction with an error bound + Tustin at
the control period, or direct discrete-time synthesis where that is not within the tolerance),
and evaluates continuous and sampled-data loops.  :func:`design_all` does both phases.
Nothing here imports ROS.
"""
from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .closed_loop import ClosedLoopNorms, band_limited_h2, closed_loop_norms
from .digital import DigitalRoute, digitalize
from .discretize import (
    SampledDataNorms,
    d2c_tustin,
    discrete_design_plant,
    residualize_states,
    weight_band_error,
)
from .generalized_plant import GeneralizedPlant, build_generalized_plant
from .hinf import check_hinf_assumptions
from .lti import SS
from .methods import METHODS, REGISTRY, PhaseContext, SynthesisPlant
from .methods.base import MethodDetails
from .mu import DKIteration
from .options import DesignOptions
from .weights import PhaseParameters, seed_mixed_weights, seed_phase_parameters

__all__ = ["DesignOptions", "DesignProgress", "MethodDesign", "MethodTimings", "PhaseDesign", "design_phase",
           "design_all", "phase_context", "seed_mixed_weights", "METHODS", "closed_loop_norms",
           "band_limited_h2", "ClosedLoopNorms"]

#: The default options (a frozen dataclass of immutable values: one instance serves every default).
_DEFAULT_OPTIONS = DesignOptions()


@dataclass(frozen=True)
class MethodTimings:
    """Seconds spent on the continuous synthesis and on the digital controller."""

    synthesis: float
    digital: float

    def as_dict(self) -> dict:
        """The design file's ``timing_s``."""
        return dict(synthesis=self.synthesis, digital=self.digital)


@dataclass
class MethodDesign:
    """One designed controller: continuous, digital, norms and method details."""

    phase: int
    method: str
    K: SS
    Kd: SS
    gamma: float | None
    continuous: ClosedLoopNorms
    sampled: SampledDataNorms
    digital: DigitalRoute
    details: MethodDetails
    synthesis_plant: SynthesisPlant
    seconds: MethodTimings | None = None

    @property
    def exported_gamma(self) -> float | None:
        """γ of the exported discrete controller (the design file's ``gamma``)."""
        return self.digital.exported_gamma(self.gamma)


@dataclass
class PhaseDesign:
    """All designs of one phase."""

    phase: int
    params: PhaseParameters
    plant: GeneralizedPlant
    discrete_plant: GeneralizedPlant
    methods: dict[str, MethodDesign]
    notes: dict
    seconds: float = 0.0


@dataclass(frozen=True)
class DesignProgress:
    """One step of the design as it ends (:func:`design_all`'s ``on_progress``): a method of a
    phase designed (``iteration`` None), or one of its D-K iterations (μ)."""

    phase: int
    method: str
    seconds: float
    """Since the method started."""
    iteration: DKIteration | None = None
    route: str = ""
    """The iteration's plant: ``continuous`` (``P``) or ``direct`` (``Pt``, the direct route)."""


#: ``on_progress(step)`` of :func:`design_phase` and :func:`design_all`.
OnProgress = Callable[[DesignProgress], None]


def _method_context(ctx: PhaseContext, name: str, on_progress: OnProgress | None, t0: float) -> PhaseContext:
    """``ctx`` reporting ``name``'s iterations (the method started at ``t0``) to ``on_progress``
    (``ctx`` itself without one)."""
    if on_progress is None:
        return ctx

    def iteration(route: str, it: DKIteration) -> None:
        on_progress(DesignProgress(ctx.phase, name, time.perf_counter() - t0, it, route))
    return dataclasses.replace(ctx, on_iteration=iteration)


def phase_context(phase: int, opts: DesignOptions = _DEFAULT_OPTIONS
                  ) -> tuple[PhaseContext, PhaseParameters, GeneralizedPlant]:
    """The generalized plants of one phase: ``P``, ``Pr`` (``W_Δ → W_Δ(0)``), ``Pd``, ``Pt``."""
    params = seed_phase_parameters(phase, kv_phase1=opts.kv_phase1, eps=opts.eps)
    plant = build_generalized_plant(params)
    n = plant.nu
    P = SS(plant.A, plant.B, plant.C, plant.D)
    Pr = residualize_states(P, np.arange(2 * n, 3 * n))   # W_Delta -> W_Delta(0), continuous
    check_hinf_assumptions(P, plant.ny, plant.nu)
    dplant = discrete_design_plant(plant, opts.dt)
    Pd = SS(dplant.A, dplant.B, dplant.C, dplant.D, opts.dt)
    Pt = d2c_tustin(Pd)      # bilinear image of the discrete plant (direct discrete synthesis)
    return PhaseContext(phase, opts, plant, P, Pr, Pd, Pt), params, dplant


def design_phase(phase: int, opts: DesignOptions = _DEFAULT_OPTIONS,
                 methods: tuple[str, ...] = METHODS,
                 log: Callable[[str], None] | None = None,
                 on_progress: OnProgress | None = None) -> PhaseDesign:
    """Design every requested method for one phase.

    Parameters
    ----------
    phase : {1, 2}
    opts : DesignOptions
    methods : tuple of str
        Subset of :data:`METHODS` (designed in the order of :data:`METHODS`).
    log : callable, optional
        Receives one progress line per method (with timings).
    on_progress : callable, optional
        Receives a :class:`DesignProgress` as each method, and each of its D-K iterations, ends
        (it changes nothing designed).
    """
    t_phase = time.perf_counter()
    ctx, params, dplant = phase_context(phase, opts)
    ny, nu = ctx.ny, ctx.nu
    out: dict[str, MethodDesign] = {}
    notes = dict(weight_band_error=weight_band_error(ctx.plant, opts.dt))
    for name in METHODS:
        if name not in methods:
            continue
        t_method = time.perf_counter()
        syn = REGISTRY[name].synthesize(_method_context(ctx, name, on_progress, t_method))
        cont = closed_loop_norms(ctx.P, syn.K, ny, nu, band=np.pi / opts.dt)
        Kd, sd, dig = digitalize(syn.K, ctx.P, ctx.Pr, ctx.Pd, ny, nu, opts, cont, syn.direct,
                                 syn.objective, syn.compare_direct)
        if syn.finish is not None:
            syn.finish(Kd)
        out[name] = MethodDesign(phase, name, syn.K, Kd, syn.gamma, cont, sd, dig, syn.details,
                                 syn.synthesis_plant, MethodTimings(syn.seconds, dig.seconds))
        if log:
            log(f"phase {phase} {name:7s} synthesis {syn.seconds:6.2f} s, digital "
                f"{dig.seconds:5.2f} s ({dig.route}): continuous ||.||inf = "
                f"{cont.hinf_norm:.4f}, sampled-data ||.||inf = {sd.hinf:.4f}"
                + (f", gamma = {syn.gamma:.4f}" if syn.gamma is not None else ""))
        if on_progress:
            on_progress(DesignProgress(phase, name, time.perf_counter() - t_method))
    return PhaseDesign(phase, params, ctx.plant, dplant, out, notes,
                       time.perf_counter() - t_phase)


def design_all(opts: DesignOptions = _DEFAULT_OPTIONS, phases=(1, 2),
               methods: tuple[str, ...] = METHODS,
               log: Callable[[str], None] | None = None,
               on_progress: OnProgress | None = None) -> dict[int, PhaseDesign]:
    """:func:`design_phase` for every phase."""
    return {ph: design_phase(ph, opts, methods, log, on_progress) for ph in phases}
