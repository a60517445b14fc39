"""Scores of a tracking run (seed 001): errors in radians over every joint, peak torque, E_τ.

On the same time grid and quadrature as seed 000's indexes (:mod:`.metrics`): sample k ≥ 1 owns
the period (t_{k−1}, t_k]. With ``e_j = q_r,j − q_j`` over the ``n`` joints the reference names:

- ``rms_error_rad`` = ( (1/(n T_f)) Σ_k Σ_j e_j(t_k)² Δt_k )^½ — the root mean square over the
  run and the joints (= L2 / √n in radians);
- ``max_abs_error_rad`` = max over samples k ≥ 1 and joints of |e_j(t_k)|;
- ``peak_torque`` = max over samples k ≥ 1 and joints of |τ_j(t_k)| (N·m);
- ``E_tau`` as in :func:`.metrics.total_torque` (N·m·s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .bagdata import BagError, RunData
from .metrics import periods_s, total_torque

__all__ = ["TrackingScore", "score_tracking"]


@dataclass(frozen=True)
class TrackingScore:
    """The scores of one tracking run."""

    bag: str
    rms_error_rad: float
    max_abs_error_rad: float
    peak_torque: float
    E_tau: float
    T_f: float
    joints: int

    def record(self) -> dict[str, float]:
        return {"rms_error_rad": self.rms_error_rad, "max_abs_error_rad": self.max_abs_error_rad,
                "peak_torque": self.peak_torque, "E_tau": self.E_tau, "T_f": self.T_f}


def score_tracking(run: RunData, start_s: float = 0.0) -> TrackingScore:
    """The scores of ``run`` over the samples at or after ``start_s`` seconds from its first.

    Raises
    ------
    BagError
        A sample lacks the reference of some joint (every joint is tracked in these runs).
    """
    t = (run.stamps_ns - run.stamps_ns[0]) * 1e-9
    first = int(np.searchsorted(t, start_s - 1e-12))
    first = max(first, 1) - 1  # the window's first period is owned by the sample after it
    stamps, error = run.stamps_ns[first:], (run.reference - run.position)[first:]
    if np.isnan(error[1:]).any():
        raise BagError(f"{run.bag}: samples without a reference for every joint: not a tracking run")
    periods = periods_s(stamps)
    duration = float(periods.sum())
    n = error.shape[1]
    rms = math.sqrt(float(np.sum((error[1:] ** 2).sum(axis=1) * periods)) / (n * duration))
    effort = run.effort[first:]
    return TrackingScore(run.bag, rms, float(np.abs(error[1:]).max()), float(np.abs(effort[1:]).max()),
                         total_torque(stamps, effort), duration, n)
