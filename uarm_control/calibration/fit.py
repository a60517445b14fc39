"""The optimizer: scipy's differential evolution over the fitted parameters, in parallel workers.

Why differential evolution (Storn & Price 1997, ``scipy.optimize.differential_evolution``): the
loss of a stick–slip rig is piecewise and noisy in its parameters (a joint sticks or does not, a
delay is a whole number of periods), which rules out gradient methods; DE is global, needs no
gradient, takes integer variables (``integrality``), evaluates a whole generation at once (one
candidate per worker process) and is reproducible from its seed. It ships with scipy, which the
package needs anyway (optuna's TPE or nevergrad would add a dependency for no measured gain at
the budgets here: a few hundred evaluations). The base rig's values seed the first generation.
DE's last steps are slow, so its best point is then refined by a compass search (Kolda, Lewis &
Torczon 2003): the ± step along every coordinate is evaluated at once (in the workers), the best
improvement is taken, and the steps halve when none improves; integer coordinates move by ±1.
"""
from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from typing import Any, TypedDict

import numpy as np
from scipy.optimize import differential_evolution

from ..progress import ProgressBar
from .objective import candidate_plant
from .space import FitParameter

#: ``mapper(function, points) -> values``, in order (:func:`parallel_map`).
PoolMap = Callable[[Callable[[Any], Any], list[Any]], list[Any]]

__all__ = ["CONVERGED", "TOLERANCE", "FitOptions", "FitResult", "fit_rig", "parallel_map", "PoolMap", "Progress"]

#: The refinement's convergence tolerance: every compass step below this (in the optimizer's
#: coordinates: log10 units for a log-scaled parameter, 1e-3 ≈ 0.23 %) without an improvement.
TOLERANCE = 1e-3
CONVERGED = f"converged (no compass step ≥ {TOLERANCE:g} improves)"


@dataclass(frozen=True)
class FitOptions:
    """The optimizer's budget and parallelism."""

    workers: int = 0
    """Worker processes (0: one per CPU core)."""
    max_evaluations: int = 120
    """Differential evolution's budget (the refinement adds at most :attr:`refine_evaluations`)."""
    time_limit_s: float = 540.0
    """Stop after the generation (or refinement round) that passes this wall time."""
    seed: int = 0
    refine_evaluations: int = 40
    """Budget of the compass-search refinement around DE's best (0: none)."""
    global_search: bool = True
    """Differential evolution first (else the compass search alone, from the start: a local refit)."""


@dataclass
class FitResult:
    parameters: dict[str, dict[str, Any]]
    """Per fitted label: ``{fitted, start, bounds}``."""
    plant: dict[str, Any]
    loss: float
    start_loss: float
    evaluations: int
    generations: int
    wall_s: float
    stopped_by: str


class Progress(ProgressBar):
    """The evaluations' progress bar with the best loss so far."""

    def __init__(self, total: int, enabled: bool = True) -> None:
        super().__init__(total, "evaluations", enabled=enabled)
        self.best = math.inf

    def update(self, count: int, losses: Sequence[float]) -> None:  # type: ignore[override]
        self.best = min([self.best, *losses])
        super().update(count, f"best loss {self.best:.4g}")


def _population(dims: int, workers: int) -> int:
    """Members per generation: at least 4 per dimension and a whole number of rounds of workers."""
    size = max(8, 4 * dims)
    return int(math.ceil(size / workers) * workers)


class _SearchState(TypedDict):
    generations: int
    stopped_by: str


def fit_rig(objective: Callable[[np.ndarray], float], fit: Sequence[FitParameter],
            base_plant: Mapping[str, Any], options: FitOptions = FitOptions(),
            progress: bool = True, pool: PoolMap | None = None) -> FitResult:
    """Minimize ``objective`` over ``fit``'s coordinates; returns the fitted rig and the figures.
    ``pool``: a :func:`parallel_map` mapper to evaluate in (default: one of ``options.workers``
    opened for this fit; a caller that fits and analyses several times passes its own, so the
    worker processes start once)."""
    workers = options.workers or os.cpu_count() or 1
    dims = len(fit)
    members = _population(dims, workers)
    generations = max(0, options.max_evaluations // members - 1)
    start = np.array([p.to_unit(p.current(base_plant)) for p in fit])
    bounds = [p.unit_bounds for p in fit]
    integrality = np.array([p.scale == "integer" for p in fit])
    bar = Progress(members * (generations + 1) + options.refine_evaluations, enabled=progress)
    t0 = time.perf_counter()
    state: _SearchState = {"generations": 0, "stopped_by": "evaluation budget"}
    with nullcontext(pool) if pool is not None else parallel_map(workers) as pool_map:
        def mapper(function, candidates):
            losses = pool_map(function, list(candidates))
            bar.update(len(losses), losses)
            return losses

        start_loss = float(pool_map(objective, [start])[0])

        def callback(intermediate_result) -> bool:
            state["generations"] += 1
            if time.perf_counter() - t0 > options.time_limit_s:
                state["stopped_by"] = f"time limit {options.time_limit_s:g} s"
                return True
            return False

        if options.global_search:
            result = differential_evolution(objective, bounds, x0=start, integrality=integrality, workers=mapper,
                                            updating="deferred", popsize=max(1, members // max(1, dims)),
                                            maxiter=generations, seed=options.seed, polish=False, tol=0.0,
                                            init="latinhypercube", callback=callback)
            best_x, best_loss = ((np.array(result.x), float(result.fun)) if result.fun <= start_loss
                                 else (start, start_loss))
            evaluations = int(result.nfev) + 1
        else:  # a local refit from the start: the compass search only
            best_x, best_loss, evaluations = start, start_loss, 1
        if options.refine_evaluations and state["stopped_by"] == "evaluation budget":
            best_x, best_loss, used, state["stopped_by"] = _compass(
                objective, best_x, best_loss, fit, mapper, options.refine_evaluations,
                lambda: time.perf_counter() - t0 > options.time_limit_s)
            evaluations += used
    bar.close()
    plant = candidate_plant(base_plant, fit, best_x)
    parameters = {p.label: {"fitted": p.from_unit(float(x)), "start": p.current(base_plant),
                            "bounds": [p.lower, p.upper], "scale": p.scale} for p, x in zip(fit, best_x)}
    return FitResult(parameters, plant, best_loss, start_loss, evaluations, state["generations"],
                     time.perf_counter() - t0, state["stopped_by"])


def _compass(objective, x: np.ndarray, loss: float, fit: Sequence[FitParameter], mapper, budget: int,
             out_of_time: Callable[[], bool]) -> tuple[np.ndarray, float, int, str]:
    """Compass search from ``x`` (see the module docstring); returns ``(x, loss, evaluations, why it
    stopped)``: :data:`CONVERGED` when no step of :data:`TOLERANCE` or more improves."""
    lower = np.array([p.unit_bounds[0] for p in fit])
    upper = np.array([p.unit_bounds[1] for p in fit])
    integer = np.array([p.scale == "integer" for p in fit])
    step = np.where(integer, 1.0, (upper - lower) / 16.0)
    used, why = 0, "refinement budget"
    while not out_of_time():
        if used >= budget:
            break
        trials = []
        for i in range(len(fit)):
            if step[i] <= 0.0:
                continue
            for sign in (1.0, -1.0):
                y = x.copy()
                y[i] = min(max(y[i] + sign * step[i], lower[i]), upper[i])
                if y[i] != x[i]:
                    trials.append(y)
        if not trials:
            why = CONVERGED
            break
        trials = trials[:budget - used]
        losses = mapper(objective, trials)
        used += len(trials)
        k = int(np.argmin(losses))
        if losses[k] < loss:
            x, loss = trials[k], float(losses[k])
        else:
            step = np.where(integer, 0.0, step / 2.0)   # integers: ±1 found nothing better
            if np.all(step < TOLERANCE):  # (integer steps are 0 now)
                why = CONVERGED
                break
    else:
        why = "time limit"
    return x, loss, used, why


@contextmanager
def parallel_map(workers: int) -> Iterator[PoolMap]:
    """A ``mapper(function, points) -> values`` over ``workers`` spawned processes (in order)."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # workers: no BLAS oversubscription on few cores
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        yield lambda function, points: list(pool.map(function, list(points)))
