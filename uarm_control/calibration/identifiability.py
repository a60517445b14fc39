"""Which fitted parameters the targets determine: practical identifiability of a calibration.

After Brun, Reichert & Künsch (2001), *Practical identifiability analysis of large environmental
simulation models* (Water Resour. Res. 37(4)):

- the **sensitivity matrix** ``S`` (residuals × parameters) by central differences in the
  optimizer's coordinates (log10 for a log-scaled parameter), each column the change of the
  residuals when its parameter moves by :data:`STEP_SHARE` of its search range either way;
- per parameter the **sensitivity measure** ``δ_j = ‖S_j‖ / √m`` (the RMS change of the residuals
  per step; for the tables' ln ratios 0.01 is a 1 % change);
- the **collinearity index** of a parameter set, ``γ = 1 / √λ_min(S̃ᵀ S̃)`` with ``S̃`` the columns
  scaled to unit length (``γ = 1``: orthogonal effects; ``γ = 10``: a change of the residuals
  caused by one parameter can be undone to 10 % by the others); above :data:`MAX_COLLINEARITY`
  the parameter most involved in the weakest direction is held, until the rest is identifiable;
- the singular values of ``S`` (unscaled), and per parameter its **profile**: the loss against
  its value across its whole range with the others re-fitted (a short compass search from the
  optimum; with no re-fit, its *slice*), **flat** when it rises by less than :data:`FLAT_PROFILE`
  of its minimum (Raue et al. 2009: a flat profile is a practically non-identifiable parameter).
  A parameter with a flat slice has a flat profile (a profile never lies above its slice), so
  the slice decides what is held, at little cost; local sensitivities alone would hold a
  parameter whose start sits in a flat region of a range that elsewhere is visible.

Everything here works on any residual function of the coordinates (a calibration's objective or
a test's synthetic one) and evaluates through a ``mapper(function, points) -> values`` that the
caller may run in worker processes.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .space import FitParameter

__all__ = ["MAX_COLLINEARITY", "STEP_SHARE", "FLAT_PROFILE", "Sensitivity", "sensitivity",
           "collinearity_index", "identifiable_subset", "profile", "serial_map"]

#: The difference step: this share of the parameter's range (in its coordinate), either way.
STEP_SHARE = 0.05
#: Above this collinearity index a parameter set is not identifiable as a whole (Brun et al.: 10–15).
MAX_COLLINEARITY = 10.0
#: A profile that rises by less than this share of its minimum over the whole range is flat.
FLAT_PROFILE = 0.05

Mapper = Callable[[Callable[[np.ndarray], Any], list[np.ndarray]], list[Any]]


def serial_map(function: Callable[[np.ndarray], Any], points: list[np.ndarray]) -> list[Any]:
    """The mapper of one process."""
    return [function(p) for p in points]


@dataclass
class Sensitivity:
    """The sensitivity matrix of the parameters ``labels`` at coordinates ``x``."""

    labels: list[str]
    x: np.ndarray
    matrix: np.ndarray
    """``(residuals, parameters)``: the central difference per step of each parameter."""
    residuals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """The residuals at ``x`` (when they were evaluated; else empty)."""

    @property
    def measures(self) -> np.ndarray:
        """``δ_j``: the RMS change of the residuals per step of each parameter."""
        m = max(1, self.matrix.shape[0])
        return np.linalg.norm(self.matrix, axis=0) / math.sqrt(m)

    @property
    def singular_values(self) -> np.ndarray:
        return np.linalg.svd(self.matrix, compute_uv=False) if self.matrix.size else np.zeros(0)

    def columns(self, labels: Sequence[str]) -> np.ndarray:
        return self.matrix[:, [self.labels.index(label) for label in labels]]


def sensitivity(residuals: Callable[[np.ndarray], np.ndarray], x: np.ndarray, fit: Sequence[FitParameter],
                mapper: Mapper = serial_map, step_share: float = STEP_SHARE) -> Sensitivity:
    """``S`` at ``x`` by central differences (steps clipped at the bounds: one-sided there)."""
    x = np.asarray(x, float)
    points: list[np.ndarray] = [x.copy()]
    spans = []
    for i, p in enumerate(fit):
        lo, hi = p.unit_bounds
        h = step_share * (hi - lo)
        if p.scale == "integer":
            h = max(1.0, round(h))
        up, down = x.copy(), x.copy()
        up[i], down[i] = min(hi, x[i] + h), max(lo, x[i] - h)
        points += [up, down]
        spans.append((up[i] - down[i]) / (2.0 * h) if h > 0 else 0.0)
    values = [np.asarray(v, float) for v in mapper(residuals, points)]
    centre = values[0]
    columns = []
    for i in range(len(fit)):
        up, down = values[1 + 2 * i], values[2 + 2 * i]
        # per step h: (r(x + a) − r(x − b)) / ((a + b) / h), the central difference where both sides fit
        columns.append((up - down) / (2.0 * spans[i]) if spans[i] > 0 else np.zeros_like(centre))
    matrix = np.stack(columns, axis=1) if columns else np.zeros((centre.size, 0))
    return Sensitivity([p.label for p in fit], x, matrix, centre)


def collinearity_index(matrix: np.ndarray) -> float:
    """``1 / √λ_min(S̃ᵀ S̃)`` of the columns of ``matrix`` scaled to unit length (∞ for a zero column)."""
    if matrix.shape[1] == 0:
        return 1.0
    norms = np.linalg.norm(matrix, axis=0)
    if np.any(norms == 0.0):
        return math.inf
    s = np.linalg.svd(matrix / norms, compute_uv=False)
    smallest = s[-1] if s.size == matrix.shape[1] else 0.0
    return math.inf if smallest == 0.0 else float(1.0 / smallest)


def identifiable_subset(sens: Sensitivity, flat: Sequence[str] = (),
                        max_collinearity: float = MAX_COLLINEARITY) -> tuple[list[str], dict[str, str]]:
    """``(fitted, held)``: the labels the targets identify, and per held label why it is held.

    Held: a parameter whose slice or profile is ``flat`` (the targets do not see it over its whole
    range), or whose sensitivity is exactly zero; then, while the rest has a collinearity index
    above ``max_collinearity``, the parameter most involved in the weakest direction (of those, the
    least sensitive): its effect is the others'.
    """
    measures = dict(zip(sens.labels, sens.measures))
    held = {label: "flat over its whole range: the targets do not see it" for label in sens.labels if label in flat}
    held.update({label: "no effect at all (sensitivity 0): the targets do not see it"
                 for label, d in measures.items() if d == 0.0 and label not in held})
    keep = [label for label in sens.labels if label not in held]
    while len(keep) > 1:
        columns = sens.columns(keep)
        gamma = collinearity_index(columns)
        if gamma <= max_collinearity:
            break
        scaled = columns / np.linalg.norm(columns, axis=0)
        weakest = np.linalg.svd(scaled)[2][-1]  # the right singular vector of the smallest singular value
        loading = np.abs(weakest)
        involved = [i for i in range(len(keep)) if loading[i] >= 0.5 * loading.max()]
        drop = min(involved, key=lambda i: measures[keep[i]])  # of those most involved, the least seen
        partners = ", ".join(keep[i] for i in involved if i != drop) or "the others"
        held[keep[drop]] = (f"collinearity index {gamma:.3g} > {max_collinearity:g} with {partners}: "
                            "its effect is another parameter's")
        keep.pop(drop)
    return keep, held


def profile(objective: Callable[[np.ndarray], float], x: np.ndarray, loss: float, fit: Sequence[FitParameter],
            index: int, points: int, refit_rounds: int, mapper: Mapper = serial_map) -> dict[str, Any]:
    """Parameter ``index``'s profile: at ``points`` values across its range the loss with the other
    parameters re-fitted (``refit_rounds`` rounds of a compass search from ``x``, each round all ±
    steps at once through ``mapper``). ``{values, losses, flat, rise}``."""
    lo, hi = fit[index].unit_bounds
    grid = np.linspace(lo, hi, points) if points > 1 else np.array([x[index]])
    if fit[index].scale == "integer":
        grid = np.unique(np.round(grid))
    others = [i for i in range(len(fit)) if i != index]
    starts = []
    for u in grid:
        y = np.asarray(x, float).copy()
        y[index] = u
        starts.append(y)
    losses = [float(v) for v in mapper(objective, starts)]
    best = list(starts)
    step = np.array([(p.unit_bounds[1] - p.unit_bounds[0]) / 16.0 for p in fit])
    for _ in range(refit_rounds):
        trials, owners = [], []
        for k, y in enumerate(best):
            for i in others:
                for sign in (1.0, -1.0):
                    z = y.copy()
                    z[i] = min(max(z[i] + sign * step[i], fit[i].unit_bounds[0]), fit[i].unit_bounds[1])
                    if z[i] != y[i]:
                        trials.append(z)
                        owners.append(k)
        if not trials:
            break
        values = [float(v) for v in mapper(objective, trials)]
        for k in range(len(best)):
            mine = [(v, t) for v, t, o in zip(values, trials, owners) if o == k]
            if mine:
                v, t = min(mine, key=lambda pair: pair[0])
                if v < losses[k]:
                    losses[k], best[k] = v, t
        step = step / 2.0
    floor, top = min([loss, *losses]), max(losses)
    rise = (top - floor) / floor if floor > 0 else (0.0 if top == floor else math.inf)
    return {"label": fit[index].label, "values": [fit[index].from_unit(float(u)) for u in grid],
            "losses": losses, "rise": rise if math.isfinite(rise) else None, "flat": bool(rise < FLAT_PROFILE)}
