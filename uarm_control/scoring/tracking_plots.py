"""Figures of tracking runs: seed 001's Figs. 2–9 (positions, velocities, torques of the four cases
and the Johansson reference) and one figure per run.

matplotlib ``Figure`` objects (no pyplot state), written whole (temporary name, then rename).
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..atomic import save_figure
from .bagdata import RunData

__all__ = ["SEED001_FIGURES", "plot_seed001_figures", "plot_tracking_run"]

#: (file stem, seed's figure, quantity, joint index, time window or None for the whole run)
SEED001_FIGURES = (
    ("fig2_q1", "Fig. 2", "position", 0, None), ("fig3_q2", "Fig. 3", "position", 1, None),
    ("fig4_qd1", "Fig. 4", "velocity", 0, None), ("fig5_qd2", "Fig. 5", "velocity", 1, None),
    ("fig6_tau1_transient", "Fig. 6", "effort", 0, "transient"),
    ("fig7_tau2_transient", "Fig. 7", "effort", 1, "transient"),
    ("fig8_tau1_steady", "Fig. 8", "effort", 0, "steady"), ("fig9_tau2_steady", "Fig. 9", "effort", 1, "steady"),
)
_LABELS = {"position": ("q", "rad"), "velocity": ("q̇", "rad/s"), "effort": ("τ", "N·m")}


def _save(figure: Figure, path: Path) -> Path:
    FigureCanvasAgg(figure)
    return save_figure(figure, path)


def _series(run: RunData, quantity: str) -> np.ndarray:
    values = getattr(run, quantity)
    if values is None:
        raise ValueError(f"{run.bag}: no {quantity} recorded")
    return values


def plot_seed001_figures(runs: Mapping[str, RunData], reference_case: str, out_dir: Path | str,
                         windows: Mapping[str, tuple[float, float]]) -> list[Path]:
    """Seed 001's Figs. 2–9 from the runs of its cases (``reference_case`` dotted, as the seed's
    Johansson curves; the reference trajectory dashed on the position figures).

    ``windows`` maps ``transient`` and ``steady`` to time intervals (s).
    """
    out_dir = Path(out_dir)
    written = []
    for stem, title, quantity, joint, window in SEED001_FIGURES:
        figure = Figure(figsize=(7.0, 3.6))
        axis = figure.add_subplot(1, 1, 1)
        symbol, unit = _LABELS[quantity]
        for case, run in runs.items():
            t = (run.stamps_ns - run.stamps_ns[0]) * 1e-9
            keep = slice(None) if window is None else (t >= windows[window][0]) & (t <= windows[window][1])
            style = dict(ls=":", lw=1.6, color="black") if case == reference_case else dict(lw=1.1)
            axis.plot(t[keep], _series(run, quantity)[keep, joint], label=case, **style)
        if quantity == "position":
            run = next(iter(runs.values()))
            t = (run.stamps_ns - run.stamps_ns[0]) * 1e-9
            axis.plot(t, run.reference[:, joint], ls="--", lw=1.0, color="grey", label="q_r")
        axis.set_xlabel("t (s)")
        axis.set_ylabel(f"{symbol}{joint + 1} ({unit})")
        axis.set_title(f"{title}: {symbol}{joint + 1}" + ("" if window is None else f" ({window})"))
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=7, loc="best")
        figure.tight_layout()
        written.append(_save(figure, out_dir / f"{stem}.png"))
    return written


def plot_tracking_run(run: RunData, path: Path | str, title: str = "") -> Path:
    """Positions with their references (dashed) and torques of one tracking run."""
    figure = Figure(figsize=(7.0, 5.2))
    top, bottom = figure.add_subplot(2, 1, 1), figure.add_subplot(2, 1, 2, sharex=None)
    t = (run.stamps_ns - run.stamps_ns[0]) * 1e-9
    for j, name in enumerate(run.joint_names):
        line, = top.plot(t, np.degrees(run.position[:, j]), lw=1.1, label=name)
        top.plot(t, np.degrees(run.reference[:, j]), ls="--", lw=0.9, color=line.get_color())
        bottom.plot(t, run.effort[:, j], lw=1.0, label=name)
    top.set_ylabel("q (deg), reference dashed")
    bottom.set_ylabel("τ (N·m)")
    bottom.set_xlabel("t (s)")
    for axis in (top, bottom):
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=7, loc="best")
    top.set_title(title or Path(run.bag).name)
    figure.tight_layout()
    return _save(figure, Path(path))
