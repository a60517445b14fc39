"""A calibration from start to report: fit, find what the targets do not identify, hold it, fit again.

1. every parameter named is fitted (:func:`.fit.fit_rig`: differential evolution, then a compass
   search to convergence or to its budget);
2. at the fitted rig (:mod:`.identifiability`): the sensitivity matrix (singular values, per
   parameter its sensitivity, the collinearity index) and per parameter its slice across the
   whole range; a parameter with a flat slice, or the weakest of a collinear set, is **held** at
   its start value;
3. if any is held, the rest is fitted again from the first fit's values (the compass search: the
   global search has found their region), and analysed again;
4. per fitted parameter its profile (the loss against its value, the others re-fitted).

The objective must offer ``residuals(x)`` besides ``__call__(x)`` (the calibration objectives do).
"""
from __future__ import annotations

import copy
import dataclasses
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from .fit import FitOptions, FitResult, fit_rig, parallel_map
from .identifiability import (
    FLAT_PROFILE,
    MAX_COLLINEARITY,
    Mapper,
    Sensitivity,
    collinearity_index,
    identifiable_subset,
    profile,
    sensitivity,
)
from .space import FitParameter

__all__ = ["AnalysisOptions", "Calibration", "ResidualObjective", "calibrate_rig", "sensitivity_report"]


class ResidualObjective(Protocol):
    """A calibration objective: the loss and the residuals at the optimizer's coordinates, over ``fit``."""

    fit: list[FitParameter]

    def __call__(self, x: np.ndarray) -> float: ...

    def residuals(self, x: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class AnalysisOptions:
    """What the identifiability analysis does."""

    hold_unidentified: bool = True
    """Hold the parameters the targets do not identify and fit the rest again (else: report only)."""
    slice_points: int = 5
    """Points of each parameter's slice across its range (the hold decision; at least 2)."""
    profile_points: int = 5
    """Points per profile of a fitted parameter (0: no profiles)."""
    profile_rounds: int = 1
    """Compass rounds re-fitting the other parameters at each profile point."""
    max_collinearity: float = MAX_COLLINEARITY


@dataclass
class Calibration:
    """The outcome: the fit and its identifiability report."""

    result: FitResult
    fitted: list[FitParameter]
    held: dict[str, str]
    report: dict[str, Any] = field(default_factory=dict)


def sensitivity_report(sens: Sensitivity, fitted: Sequence[str]) -> dict[str, Any]:
    """The JSON form of a sensitivity matrix: per parameter δ, the singular values, the fitted set's γ."""
    gamma = collinearity_index(sens.columns(list(fitted)))
    return {"parameters": sens.labels, "sensitivity": [float(d) for d in sens.measures],
            "singular_values": [float(s) for s in sens.singular_values],
            "collinearity_index_fitted": float(gamma) if np.isfinite(gamma) else None,
            "residuals_rms": float(np.sqrt(np.mean(sens.residuals ** 2))) if sens.residuals.size else None}


def _restricted(objective: ResidualObjective, keep: Sequence[FitParameter]) -> ResidualObjective:
    """The objective over the parameters ``keep`` only (the others at its base rig's values)."""
    clone = copy.copy(objective)
    clone.fit = list(keep)
    return clone


def _analyse(objective: ResidualObjective, plant: Mapping[str, Any], loss: float, analysis: AnalysisOptions,
             mapper: Mapper) -> tuple[Sensitivity, list[dict[str, Any]]]:
    """The sensitivity matrix of every parameter of ``objective`` at ``plant`` and their slices."""
    every = objective.fit
    x = np.array([p.to_unit(p.current(plant)) for p in every])
    sens = sensitivity(objective.residuals, x, every, mapper)
    slices = [profile(objective, x, loss, every, i, max(2, analysis.slice_points), 0, mapper)
              for i in range(len(every))]
    return sens, slices


def calibrate_rig(objective: ResidualObjective, base_plant: Mapping[str, Any], options: FitOptions | None = None,
                  analysis: AnalysisOptions | None = None, progress: bool = True,
                  log: Callable[[str], None] = lambda message: None) -> Calibration:
    """Steps 1–4 of the module docstring on ``objective`` (whose ``fit`` names what may be fitted)."""
    options, analysis = options or FitOptions(), analysis or AnalysisOptions()
    workers = options.workers or os.cpu_count() or 1
    with parallel_map(workers) as mapper:  # one set of worker processes for every step
        return _calibrate(objective, base_plant, options, analysis, progress, log, mapper)


def _calibrate(objective: ResidualObjective, base_plant: Mapping[str, Any], options: FitOptions,
               analysis: AnalysisOptions, progress: bool, log: Callable[[str], None],
               mapper: Mapper) -> Calibration:
    every = list(objective.fit)
    result = fit_rig(objective, every, base_plant, options, progress=progress, pool=mapper)
    first = result
    sens, slices = _analyse(objective, result.plant, result.loss, analysis, mapper)
    flat = [s["label"] for s in slices if s["flat"]]
    keep, held = identifiable_subset(sens, flat, analysis.max_collinearity)
    if not analysis.hold_unidentified:
        keep, held = [p.label for p in every], {}
    fitted = [p for p in every if p.label in keep]
    report: dict[str, Any] = {"first_fit": {"loss": first.loss, "parameters": first.parameters,
                                            "sensitivity": sensitivity_report(sens, keep), "slices": slices}}
    if held:
        for label, why in held.items():
            log(f"held {label} at its start value: {why}")
        # the first fit's identified values as the start, the held ones back at theirs
        start = {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in result.plant.items()}
        for p in every:
            if p.label in held:
                p.apply(start, p.current(base_plant))
        refit = _restricted(objective, fitted)
        if fitted:  # from the first fit's optimum, which the global search found: a local refit
            local = dataclasses.replace(options, global_search=False)
            result = fit_rig(refit, fitted, start, local, progress=progress, pool=mapper)
        else:
            loss = float(_restricted(objective, [])(np.zeros(0)))
            result = FitResult({}, dict(base_plant), loss, first.start_loss, 0, 0, 0.0, "nothing identifiable to fit")
        result.start_loss = first.start_loss
        result.evaluations += first.evaluations
        result.wall_s += first.wall_s
        for p in fitted:  # the user's start, not the first fit's
            result.parameters[p.label]["start"] = p.current(base_plant)
        sens, slices = _analyse(objective, result.plant, result.loss, analysis, mapper)
    for p in every:
        if p.label in held:
            result.parameters[p.label] = {"held": p.current(base_plant), "start": p.current(base_plant),
                                          "bounds": [p.lower, p.upper], "scale": p.scale, "why": held[p.label]}
    profiles = _profiles(objective, fitted, result, analysis, mapper)
    report.update(fitted=[p.label for p in fitted], held=held, fitted_rig=sensitivity_report(sens, keep),
                  slices=slices, profiles=profiles,
                  thresholds={"flat_profile": FLAT_PROFILE, "max_collinearity": analysis.max_collinearity})
    return Calibration(result, fitted, held, report)


def _profiles(objective: ResidualObjective, fitted: list[FitParameter], result: FitResult,
              analysis: AnalysisOptions, mapper: Mapper) -> list[dict[str, Any]]:
    if analysis.profile_points <= 0 or not fitted:
        return []
    restricted = _restricted(objective, fitted)
    x = np.array([p.to_unit(p.current(result.plant)) for p in fitted])
    return [profile(restricted, x, result.loss, fitted, i, analysis.profile_points, analysis.profile_rounds, mapper)
            for i in range(len(fitted))]
