"""The readings of eq. 28 the seed leaves open, each computed on the same recorded run (issue 20.3).

Eq. 28 prints ``E_τ = ∫₀^T_f |τ(t)| dt`` and ``L2 = ((1/T_f) ∫₀^T_f ‖e‖² dt)^½``; what the seed does
not say, and what each reading here takes instead of the contract's (:mod:`.metrics`):

- ``|τ|`` of a vector: the contract sums ``|τ_j|`` over the joints; ``E_tau_euclidean`` takes the
  Euclidean norm ``‖τ‖₂`` (the two agree while one joint moves);
- whether the disturbance is part of τ: on a rig that injects it through the motor
  (``disturbance_input: motor``) the reported effort carries it; ``E_tau_command`` integrates the
  controller's own command instead (the torque answered to each state, applied over the next period;
  joints whose effort is zero throughout — passive — are not counted);
- ``T_f``: the contract's is the experiment window (5 s, seed000.FINAL_TIME, not printed);
  ``*_until`` stop at ``until_s`` (default 4 s, the end of the last printed trajectory time T2);
- chatter: ``E_tau_mean`` integrates the torque averaged over the trailing ``mean_s`` (10 ms) per
  joint (:func:`.smoothing.moving_average`), i.e. the effort without its kHz band — not a reading
  of the seed, a measure of how much of E_τ is chatter.

Every integral uses the contract's rule (right endpoint over the recorded periods, :mod:`.metrics`).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from .. import seed000
from .bagdata import RunData
from .metrics import periods_s, score_run
from .paper import law_name, paper_value
from .smoothing import moving_average

__all__ = ["Readings", "readings_of", "torque_integral", "command_integral", "until",
           "format_readings"]

#: ``T_f`` of the ``*_until`` readings: the end of the seed's last trajectory time (T2 = [2.0 4.0] s).
UNTIL_S: float = seed000.PHASE2_END
#: Averaging window of ``E_tau_mean`` (s).
MEAN_S: float = 0.010


def torque_integral(stamps_ns: np.ndarray, effort: np.ndarray, norm: str = "sum") -> float:
    """``Σ_{k≥1} |τ(t_k)| Δt_k`` with ``|τ|`` = ``sum`` (Σ_j |τ_j|, the contract's) or
    ``euclidean`` (‖τ‖₂)."""
    tau = np.asarray(effort, dtype=float)[1:]
    if norm == "sum":
        size = np.abs(tau).sum(axis=1)
    elif norm == "euclidean":
        size = np.sqrt((tau * tau).sum(axis=1))
    else:
        raise ValueError(f"norm must be 'sum' or 'euclidean', got {norm!r}")
    return float(np.sum(size * periods_s(stamps_ns)))


def command_integral(stamps_ns: np.ndarray, command: np.ndarray, effort: np.ndarray) -> float:
    """``Σ_{k≥1} Σ_j |u_j(t_{k−1})| Δt_k`` over the joints whose effort is not zero throughout: the
    command answered to state ``k − 1`` is what the plant applies over ``(t_{k−1}, t_k]``. A state
    with no recorded answer counts 0."""
    u = np.nan_to_num(np.asarray(command, dtype=float)[:-1], nan=0.0)
    driven = np.any(np.asarray(effort, dtype=float) != 0.0, axis=0)
    return float(np.sum(np.abs(u[:, driven]).sum(axis=1) * periods_s(stamps_ns)))


def until(run: RunData, seconds: float) -> RunData:
    """``run`` cut at ``seconds`` after its first sample (samples with ``t ≤ seconds`` kept)."""
    keep = slice(0, int(np.searchsorted(run.time_s, seconds + 1e-9, side="right")))
    return replace(run, stamps_ns=run.stamps_ns[keep], position=run.position[keep], effort=run.effort[keep],
                   reference=run.reference[keep], velocity=None if run.velocity is None else run.velocity[keep],
                   disturbance_torque=None if run.disturbance_torque is None else run.disturbance_torque[keep],
                   command=None if run.command is None else run.command[keep])


@dataclass(frozen=True)
class Readings:
    """The readings of one run (module doc); ``E_tau``, ``L2_deg``, ``L2_sq_deg`` are the contract's."""

    bag: str
    controller: str | None
    disturbance: str | None
    E_tau: float
    E_tau_euclidean: float
    E_tau_command: float | None
    E_tau_until: float
    E_tau_mean: float
    L2_deg: float
    L2_sq_deg: float
    L2_deg_until: float
    L2_sq_deg_until: float
    T_f: float
    until_s: float


def readings_of(run: RunData, until_s: float = UNTIL_S, mean_s: float = MEAN_S) -> Readings:
    """Every reading of ``run`` (an experiment window, as the study scores it)."""
    score, short = score_run(run), score_run(until(run, until_s))
    mean = moving_average(run.stamps_ns, run.effort, mean_s, trailing=True)
    command = None if run.command is None else command_integral(run.stamps_ns, run.command, run.effort)
    return Readings(bag=run.bag, controller=run.controller, disturbance=run.disturbance, E_tau=score.E_tau,
                    E_tau_euclidean=torque_integral(run.stamps_ns, run.effort, "euclidean"),
                    E_tau_command=command, E_tau_until=short.E_tau,
                    E_tau_mean=torque_integral(run.stamps_ns, mean), L2_deg=score.L2_deg,
                    L2_sq_deg=score.L2_sq_deg, L2_deg_until=short.L2_deg, L2_sq_deg_until=short.L2_sq_deg,
                    T_f=score.T_f, until_s=until_s)


#: Columns of :func:`format_readings`: attribute, header, paper column (0 E_τ, 1 L2).
COLUMNS = (("E_tau", "E_τ Σ|τ_j|", 0), ("E_tau_euclidean", "E_τ ‖τ‖₂", 0),
           ("E_tau_command", "E_τ command (no τ_d)", 0), ("E_tau_until", "E_τ to T2 end", 0),
           ("E_tau_mean", "E_τ 10-ms mean", 0), ("L2_deg", "L2 (°)", 1), ("L2_sq_deg", "L2² (°²)", 1),
           ("L2_deg_until", "L2 (°) to T2 end", 1), ("L2_sq_deg_until", "L2² (°²) to T2 end", 1))


def _fit(rows: Sequence[Readings], attribute: str, column: int) -> str:
    logs = [math.log(getattr(r, attribute) / v[column]) for r in rows
            if (v := paper_value(r.controller, r.disturbance)) is not None and getattr(r, attribute)]
    return f"{sum(map(abs, logs)) / len(logs):.3f}" if logs else "–"


def format_readings(rows: Sequence[Readings]) -> str:
    """A markdown table, one row per run, and per reading the mean |ln(ours/seed)| over the runs the
    seed prints a value for."""
    header = ["law", "disturbance"] + [title for _, title, _ in COLUMNS]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        values = [getattr(r, a) for a, _, _ in COLUMNS]
        lines.append("| " + " | ".join([law_name(r.controller), r.disturbance or "?"]
                                       + ["–" if v is None else f"{v:.3f}" for v in values]) + " |")
    lines.append("| mean \\|ln(ours/seed)\\| | | " + " | ".join(_fit(rows, a, c) for a, _, c in COLUMNS) + " |")
    until_s = rows[0].until_s if rows else UNTIL_S
    return ("\n".join(lines) + f"\n\nT_f = the experiment window; 'to T2 end' stops at {until_s:g} s. E_τ command: "
            "the controller's commands (the disturbance never part of them). 10-ms mean: the effort averaged "
            "over 10 ms per joint.\n")
