"""The seed's performance indexes (seed 000, eq. 28) over recorded samples.

With samples at stamps t_0 < t_1 < ... < t_N, sample k ≥ 1 owns the period (t_{k-1}, t_k]:

- E_τ = Σ_{k=1..N} Σ_j |τ_j(t_k)| (t_k − t_{k−1})  [N·m·s]. The plant reports in ``effort``
  the torque it applied over the period that *ended* at the stamp (zero-order hold), so this
  rectangle rule is the exact integral of the applied torque; t_0's effort (applied before the
  recording) is not counted.
- L2 = ( (1/T_f) Σ_{k=1..N} ‖e(t_k)‖² (t_k − t_{k−1}) )^½, in degrees, with e(t_k) =
  reference − measured position over the joints the reference of stamp t_k names (none: 0).
  For a point-sampled error this right-endpoint rule differs from the trapezoid rule only by
  (h/2)(‖e_N‖² − ‖e_0‖²) on a uniform grid of step h.
- T_f = t_N − t_0, the run's duration as recorded.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .bagdata import RunData


def periods_s(stamps_ns: np.ndarray) -> np.ndarray:
    """t_k − t_{k−1} in seconds, k = 1..N (exact integer differences, then scaled)."""
    return np.diff(np.asarray(stamps_ns, dtype=np.int64)).astype(float) * 1e-9


def total_torque(stamps_ns: np.ndarray, effort: np.ndarray) -> float:
    """E_τ (N·m·s): Σ_{k≥1} Σ_j |τ_j(t_k)| Δt_k.

    Parameters
    ----------
    stamps_ns
        Strictly increasing sample stamps, shape ``(N + 1,)``.
    effort
        Applied torque per sample and joint (torque over the period ending at the stamp),
        shape ``(N + 1, n)``.
    """
    return float(np.sum(np.abs(np.asarray(effort, dtype=float)[1:]).sum(axis=1) * periods_s(stamps_ns)))


def squared_error(position: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """‖e(t_k)‖² (rad²) per sample over the joints with a reference (NaN entries: no reference)."""
    error = np.asarray(reference, dtype=float) - np.asarray(position, dtype=float)
    return np.where(np.isnan(error), 0.0, error * error).sum(axis=1)


def rms_error_deg(stamps_ns: np.ndarray, position: np.ndarray, reference: np.ndarray) -> float:
    """L2 (°): ((1/T_f) Σ_{k≥1} ‖e(t_k)‖² Δt_k)^½ converted from radians."""
    periods = periods_s(stamps_ns)
    duration = float(periods.sum())
    integral = float(np.sum(squared_error(position, reference)[1:] * periods))
    return math.degrees(math.sqrt(integral / duration))


@dataclass(frozen=True)
class RunScore:
    """The scores of one bag (:meth:`record` is the contract's JSON record).

    Attributes
    ----------
    bag, controller, disturbance
        As in the record (labels from the bag's ``custom_data``; ``None`` if absent).
    E_tau
        Total applied torque (N·m·s).
    L2_deg
        RMS position error (°).
    T_f
        Recorded duration (s).
    samples
        Distinct joint-state samples.
    missing_periods
        Periods absent from the grid (a step longer than 1.5 × the median counts as
        round(step / median) − 1): the torque of the next sample is held over them.
    complete
        False if the bag was left open by a killed recorder or its run never reached phase 3
        (faulted, cut short): its scores are not the whole experiment's.
    """

    bag: str
    controller: str | None
    disturbance: str | None
    E_tau: float
    L2_deg: float
    T_f: float
    samples: int
    missing_periods: int
    complete: bool

    @property
    def L2_sq_deg(self) -> float:
        """The mean square error (1/T_f) ∫ ‖e‖² dt in deg² (= L2_deg²): the reading of the seed's
        column heading [°]² (docs/assumptions.md)."""
        return self.L2_deg ** 2

    def record(self) -> dict[str, object]:
        """``{bag, controller, disturbance, E_tau, L2_deg, L2_sq_deg, T_f, complete}`` (``score --json``)."""
        return {"bag": self.bag, "controller": self.controller, "disturbance": self.disturbance,
                "E_tau": self.E_tau, "L2_deg": self.L2_deg, "L2_sq_deg": self.L2_sq_deg, "T_f": self.T_f,
                "complete": self.complete}


def missing_periods(stamps_ns: np.ndarray) -> int:
    """Periods missing from a grid whose usual step is its median step."""
    # two statements: nested in np.diff, mypy infers np.asarray(..., dtype=np.int64) from diff's
    # datetime64 overload and types the steps timedelta64
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    steps = np.diff(stamps)
    median = float(np.median(steps))
    long = steps[steps > 1.5 * median]
    return int(np.sum(np.rint(long / median) - 1))


def score_run(run: RunData) -> RunScore:
    """E_τ, L2 and T_f of ``run`` (see the module doc for the quadrature)."""
    return RunScore(bag=run.bag, controller=run.controller, disturbance=run.disturbance,
                    E_tau=total_torque(run.stamps_ns, run.effort),
                    L2_deg=rms_error_deg(run.stamps_ns, run.position, run.reference),
                    T_f=float(run.stamps_ns[-1] - run.stamps_ns[0]) * 1e-9,
                    samples=int(run.stamps_ns.size), missing_periods=missing_periods(run.stamps_ns),
                    complete=run.complete)
