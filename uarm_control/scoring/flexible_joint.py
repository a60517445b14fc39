"""Scores of a flexible-joint run (seed 004, Fig. 7): bounds, torque, where the spring operated,
and the stationary motor-position error.

The spring of :mod:`uarm_control.models.flexible_joint` has five segments in ``|Δq|``,
``Δq = q_m − q_a``: segment 0 below Ψ/4 (stiffness k_low) … segment 4 beyond Ψ (k_high).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from ..models.flexible_joint import FlexibleJointParameters, spring_breakpoints
from .bagdata import BagError, RunData

__all__ = ["FlexibleJointScore", "spring_segments", "score_flexible_joint"]

#: The joints of the flexible-joint model, in order.
ARM, MOTOR = 0, 1


def spring_segments(deflection: np.ndarray, p: FlexibleJointParameters | None = None) -> np.ndarray:
    """The spring segment (0 … 4) of each ``Δq`` sample: how many of the breakpoints iΨ/4 it exceeds."""
    breaks = spring_breakpoints(FlexibleJointParameters() if p is None else p)
    return np.count_nonzero(np.abs(np.asarray(deflection, float))[:, None] > breaks[None, :], axis=1)


@dataclass(frozen=True)
class FlexibleJointScore:
    """One run's figures (angles in rad, torque in N·m, shares in [0, 1])."""

    duration_s: float
    max_abs_arm_rad: float
    max_abs_motor_rad: float
    peak_torque: float
    segment_share: list[float]
    """Share of the samples in each spring segment 0 … 4."""
    high_stiffness_share_before: float
    """Share of segment 4 (beyond Ψ) before ``split_s``, ..."""
    high_stiffness_share_after: float
    """... and from it on."""
    stationary_window_s: tuple[float, float]
    """``[start, end)`` in s from the first sample."""
    mean_motor_rad: float
    """Mean q_m over the stationary window: the stationary error of a regulation to q_m = 0."""
    max_abs_motor_window_rad: float
    finite: bool

    def record(self) -> dict:
        return {"duration_s": self.duration_s, "max_abs_arm_rad": self.max_abs_arm_rad,
                "max_abs_motor_rad": self.max_abs_motor_rad, "peak_torque": self.peak_torque,
                "segment_share": self.segment_share, "high_stiffness_share_before": self.high_stiffness_share_before,
                "high_stiffness_share_after": self.high_stiffness_share_after,
                "stationary_window_s": list(self.stationary_window_s), "mean_motor_rad": self.mean_motor_rad,
                "max_abs_motor_window_rad": self.max_abs_motor_window_rad, "finite": self.finite}


def score_flexible_joint(run: RunData, *, split_s: float, stationary_window_s: tuple[float, float],
                         parameters: FlexibleJointParameters | None = None) -> FlexibleJointScore:
    """Score a recorded flexible-joint run (joints ``arm``, ``motor``); times from the first sample."""
    if run.position.shape[1] != 2:
        raise BagError(f"{run.bag}: a flexible-joint run has 2 joints, this one {run.joint_names}")
    t = (run.stamps_ns - run.stamps_ns[0]) * 1e-9
    q_a, q_m = run.position[:, ARM], run.position[:, MOTOR]
    segments = spring_segments(q_m - q_a, parameters)
    before, after = t < split_s, t >= split_s
    window = (t >= stationary_window_s[0]) & (t < stationary_window_s[1])
    if not window.any():
        raise BagError(f"{run.bag}: no sample in the stationary window {stationary_window_s} s "
                       f"(run lasts {t[-1]:.3f} s)")

    def share(mask: np.ndarray) -> float:
        return float(np.mean(segments[mask] == 4)) if mask.any() else float("nan")

    return FlexibleJointScore(
        duration_s=float(t[-1]), max_abs_arm_rad=float(np.max(np.abs(q_a))),
        max_abs_motor_rad=float(np.max(np.abs(q_m))), peak_torque=float(np.max(np.abs(run.effort[:, MOTOR]))),
        segment_share=[float(np.mean(segments == s)) for s in range(5)],
        high_stiffness_share_before=share(before), high_stiffness_share_after=share(after),
        # tuple() of a (start, end) pair is a pair (mypy types it tuple[float, ...])
        stationary_window_s=cast("tuple[float, float]", tuple(stationary_window_s)),
        mean_motor_rad=float(np.mean(q_m[window])),
        max_abs_motor_window_rad=float(np.max(np.abs(q_m[window]))),
        finite=bool(np.isfinite(run.position).all() and np.isfinite(run.effort).all()))
