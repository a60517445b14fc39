"""Seed 004's Fig. 7 from recorded flexible-joint runs: the disturbance on the arm, the arm and
motor angles, the motor torque and the spring deflection against its segment breakpoints.

A matplotlib ``Figure`` (no pyplot state), written whole (:func:`uarm_control.atomic.save_figure`).
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..atomic import save_figure
from ..contract import DISTURBANCE
from ..models.flexible_joint import FlexibleJointParameters, spring_breakpoints
from .bagdata import RunData
from .flexible_joint import ARM, MOTOR

__all__ = ["plot_flexible_joint_runs"]


def plot_flexible_joint_runs(runs: Mapping[str, RunData], path: Path | str, title: str = "",
                             parameters: FlexibleJointParameters | None = None) -> Path:
    """One figure, a column of four panels, every run (label → run) overlaid, the first on top."""
    p = FlexibleJointParameters() if parameters is None else parameters
    figure = Figure(figsize=(9.0, 10.0))
    FigureCanvasAgg(figure)
    axes = figure.subplots(4, 1, sharex=True)
    for label, run in reversed(list(runs.items())):
        t = (run.stamps_ns - run.stamps_ns[0]) * 1e-9
        if run.disturbance_torque is not None:
            axes[0].plot(t, run.disturbance_torque[:, ARM], lw=0.8, label=label)
        line, = axes[1].plot(t, run.position[:, ARM], lw=0.9, label=f"{label}: q_a")
        axes[1].plot(t, run.position[:, MOTOR], lw=0.9, ls="--", color=line.get_color(), label=f"{label}: q_m")
        axes[2].plot(t, run.effort[:, MOTOR], lw=0.7, label=label)
        axes[3].plot(t, run.position[:, MOTOR] - run.position[:, ARM], lw=0.7, label=label)
    breaks = spring_breakpoints(p)
    for i, level in enumerate(breaks):
        for sign in (1.0, -1.0):
            axes[3].axhline(sign * level, color="0.6" if i < len(breaks) - 1 else "0.2", lw=0.6, ls=":")
    axes[2].axhline(p.torque_limit, color="0.3", lw=0.6, ls=":")
    axes[2].axhline(-p.torque_limit, color="0.3", lw=0.6, ls=":")
    labels = [("w_a (N·m)", f"(a) disturbance on the arm, as recorded on {DISTURBANCE}"),
              ("angle (rad)", "(b) arm q_a and motor q_m"),
              ("u (N·m)", "(c) motor torque (limit dotted)"),
              ("Δq = q_m − q_a (rad)", "(d) spring deflection; dotted: segment breaks iΨ/4, dark: Ψ (k_high beyond)")]
    for axis, (ylabel, panel) in zip(axes, labels):
        axis.set_ylabel(ylabel, fontsize=8)
        axis.set_title(panel, fontsize=9, loc="left")
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7, loc="upper left")
    axes[-1].set_xlabel("plant time (s)")
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    return save_figure(figure, path)
