"""Figures of seed 000's runs: one per run (joint positions and torques, the torque as its 25-ms
moving average over the raw samples, the disturbance dashed) and one comparison chart; the seed's
Figs. 4–7 themselves, one per controller, are drawn by :mod:`.paper_figures`.

matplotlib with the non-interactive Agg backend; every file is written to a temporary name
and renamed, so a figure on disk is always complete.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..atomic import save_figure  # noqa: E402
from ..figures import fixed_margins, text_width  # noqa: E402
from .bagdata import RunData  # noqa: E402
from .metrics import RunScore  # noqa: E402
from .paper import DISTURBANCE_TABLES, LAW_NAMES, law_name, paper_value  # noqa: E402
from .report import grouped  # noqa: E402
from .smoothing import TORQUE_MEAN_S, moving_average  # noqa: E402

PHASE_NAMES = {0: "idle", 1: "phase 1", 2: "phase 2", 3: "done", 255: "fault"}
#: x labels of the comparison chart: the seed's table and the disturbance.
SHORT_LABELS = {d: f"{number} ({d})" for d, (number, _) in DISTURBANCE_TABLES.items()}
#: The legend's name of a torque's moving average, and the note on the raw trace under it.
MEAN_LABEL = f"{TORQUE_MEAN_S * 1e3:g}-ms mean"
RAW_NOTE = "light: raw 1-kHz samples\n(may leave the axes)"


def phase_changes(run: RunData) -> list[tuple[float, int]]:
    """(seconds since the first sample, new phase) for every change of phase after the first value."""
    changes = []
    last = None
    for stamp, phase in run.phases:
        if last is not None and phase != last:
            changes.append(((stamp - int(run.stamps_ns[0])) * 1e-9, phase))
        last = phase
    return changes


def _save(figure: plt.Figure, path: Path) -> None:
    save_figure(figure, path, dpi=120)
    plt.close(figure)


#: How the raw torque is drawn under its moving average: thin and light, so the mean reads over it.
RAW_STYLE: dict[str, float] = {"linewidth": 0.5, "alpha": 0.25}
#: The box behind the phase names: white, no edge.
LABEL_BOX = {"boxstyle": "square,pad=0.1", "facecolor": "white",
             "edgecolor": "none", "alpha": 0.8}  # not a contract name: matplotlib


def draw_torque(axis: plt.Axes, run: RunData, joint: int, color: str, label: str | None, *,
                raw: bool = True, mean: bool = True, raw_alpha: float = RAW_STYLE["alpha"],
                linewidth: float = 1.4) -> np.ndarray | None:
    """Joint ``joint``'s torque of ``run`` on ``axis``: the raw samples thin and light (``raw``),
    their :data:`~.smoothing.TORQUE_MEAN_S` moving average (:func:`~.smoothing.moving_average`,
    ``mean``) over them. Several runs on one axis: draw all raw traces first, then the means.
    Returns the mean drawn (for :func:`torque_limits`), ``None`` without one."""
    t = run.time_s
    if raw:
        axis.plot(t, run.effort[:, joint], color=color, linewidth=RAW_STYLE["linewidth"], alpha=raw_alpha)
    if not mean:
        return None
    average = moving_average(run.stamps_ns, run.effort[:, joint])
    axis.plot(t, average, color=color, linewidth=linewidth, label=label)
    return average


def driven_joints(runs: Sequence[RunData]) -> list[int]:
    """The joints with a torque other than zero in some run (a passive joint has none)."""
    return [j for j in range(len(runs[0].joint_names)) if any(np.any(r.effort[:, j] != 0.0) for r in runs)]


def disturbed_joints(run: RunData) -> list[int]:
    """The joints on which ``run`` recorded a disturbance torque other than zero."""
    d = run.disturbance_torque
    if d is None:
        return []
    return [j for j in range(d.shape[1]) if np.any(np.nan_to_num(d[:, j]) != 0.0)]


def torque_limits(values: Sequence[np.ndarray | None], margin: float = 0.15) -> tuple[float, float]:
    """y limits that hold every moving average in ``values`` (``None``s skipped; the raw chatter may
    leave the axes: the figures are about the mean), widened by ``margin`` of their span on both sides."""
    finite = [v[np.isfinite(v)] for v in values if v is not None]
    finite = [v for v in finite if v.size]
    if not finite:
        return -1.0, 1.0
    lo, hi = min(float(v.min()) for v in finite), max(float(v.max()) for v in finite)
    pad = max(hi - lo, 0.05) * margin
    return lo - pad, hi + pad


def mark_phases(axes: Sequence[plt.Axes], changes: Sequence[tuple[float, int]], label_on: Sequence[plt.Axes]) -> None:
    """Dotted vertical lines at the phase ``changes`` (s, new phase) on ``axes``, named on ``label_on``."""
    for axis in axes:
        for when, _phase in changes:
            axis.axvline(when, color="0.4", linestyle=":", linewidth=1.0)
    for axis in label_on:
        low, high = axis.get_xlim()
        for when, phase in changes:
            right = when > low + 0.9 * (high - low)  # near the right edge: the name left of its line
            axis.annotate(PHASE_NAMES.get(phase, f"phase {phase}"), xy=(when, 1.0),
                          xycoords=("data", "axes fraction"), xytext=(-3 if right else 3, -12),
                          textcoords="offset points", ha="right" if right else "left",
                          fontsize=8, color="0.3", bbox=LABEL_BOX)


def plot_run(run: RunData, path: Path | str, score: RunScore | None = None) -> Path:
    """Joint positions (references dashed, phase changes marked) and torques of one run: each
    torque's 25-ms moving average over its raw samples (light), the recorded disturbance dashed.

    Parameters
    ----------
    run
        The run.
    path
        PNG file to write.
    score
        If given, its E_τ and L2 go into the title.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    t = run.time_s
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(9.0, 6.0))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    means: list[np.ndarray | None] = []
    for j, joint in enumerate(run.joint_names):
        color = colors[j % len(colors)]
        top.plot(t, np.degrees(run.position[:, j]), color=color, label=f"q{j + 1} ({joint})")
        if not np.all(np.isnan(run.reference[:, j])):
            top.plot(t, np.degrees(run.reference[:, j]), color=color, linestyle="--", linewidth=1.0,
                     label=f"q{j + 1} reference")
    for j in driven_joints([run]):  # a passive joint's zero torque would hide the disturbance's zero
        means.append(draw_torque(bottom, run, j, colors[j % len(colors)], f"τ{j + 1}, {MEAN_LABEL}"))
    for j in disturbed_joints(run):
        assert run.disturbance_torque is not None  # disturbed_joints found some
        bottom.plot(t, run.disturbance_torque[:, j], color="black", linestyle="--", linewidth=1.0,
                    label=f"τd on joint {j + 1}")
        means.append(run.disturbance_torque[:, j])
    bottom.set_ylim(*torque_limits(means))
    for axis in (top, bottom):
        axis.grid(True, alpha=0.3)
    mark_phases((top, bottom), phase_changes(run), (top,))
    top.set_ylabel("joint position (°)")
    bottom.set_ylabel("motor torque (N·m)")
    bottom.set_xlabel("time (s)")
    for axis in (top, bottom):
        axis.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    bottom.text(1.01, 0.0, RAW_NOTE, transform=bottom.transAxes, fontsize=7, color="0.3", va="bottom")
    title = f"{law_name(run.controller)}, disturbance {run.disturbance or '?'} — {Path(run.bag).name}"
    if score is not None:
        title += f"\nE_τ = {score.E_tau:.3f} N·m·s, L2 = {score.L2_deg:.2f}°, T_f = {score.T_f:.2f} s"
    top.set_title(title, fontsize=10)
    legend = text_width([f"q{len(run.joint_names)} reference", f"τ1, {MEAN_LABEL}"], 8) + 0.6  # handle, padding
    fixed_margins(figure, left=0.75, right=legend, bottom=0.5, top=0.55, hspace=0.15)
    _save(figure, path)
    return path


#: The comparison chart's panels: the record's metric, its axis label, the seed's column (0 E_τ, 1 L2).
#: The seed prints one L2 number per cell; it is marked in both readings (docs/assumptions.md, S1).
COMPARISON_PANELS = (("E_tau", "E_τ (N·m·s)", 0),
                     ("L2_deg", "L2 = RMS ‖e‖ (°), eq. 28", 1),
                     ("L2_sq_deg", "L2² = mean ‖e‖² (°²), the header's [°]²", 1))


def _comparison_panel(axis: plt.Axes, groups: list, laws: list[str], metric: str, column: int,
                      paper: bool) -> None:
    """One panel of :func:`plot_comparison`: a bar per law and disturbance, the seed's value as a
    black line over it."""
    width = 0.8 / max(1, len(laws))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    paper_label: str | None = "seed 000"  # on the first scatter only
    for i, law in enumerate(laws):
        xs, ys, paper_xs, paper_ys = [], [], [], []
        for g, (disturbance, rows) in enumerate(groups):
            values = [getattr(s, metric) for s in rows if (s.controller or "") == law]
            if not values:
                continue
            x = g - 0.4 + width * (i + 0.5)
            xs.append(x)
            ys.append(float(np.mean(values)))
            published = paper_value(law or None, disturbance)
            if paper and published is not None:
                paper_xs.append(x)
                paper_ys.append(published[column])
        axis.bar(xs, ys, width=width * 0.9, color=colors[i % len(colors)], label=law_name(law or None))
        if paper_xs:
            axis.scatter(paper_xs, paper_ys, marker="_", s=300, color="black", linewidths=2.0, zorder=3,
                         label=paper_label)
            paper_label = None


def plot_comparison(scores: Sequence[RunScore], path: Path | str, *, paper: bool = False) -> Path:
    """Bars of E_τ, L2 (°) and L2² (°²) per controller, grouped by disturbance; with ``paper`` the
    seed's values as black lines (its one L2 number in both panels: both readings shown).

    Several bags of one (controller, disturbance) are averaged into one bar (count in the label).
    """
    path = Path(path)
    groups = grouped(scores)
    laws = sorted({s.controller or "" for s in scores},
                  key=lambda law: (list(LAW_NAMES).index(law) if law in LAW_NAMES else len(LAW_NAMES), law))
    figure, axes = plt.subplots(1, len(COMPARISON_PANELS), figsize=(14.0, 4.4))
    labels = [SHORT_LABELS.get(d, d or "unlabelled") if d else "unlabelled" for d, _ in groups]
    for axis, (metric, unit, column) in zip(axes, COMPARISON_PANELS):
        _comparison_panel(axis, groups, laws, metric, column, paper)
        axis.set_xticks(range(len(groups)), labels, fontsize=8)
        axis.set_ylabel(unit, fontsize=9)
        axis.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    figure.suptitle("Performance indexes per controller and disturbance" +
                    (" (black: seed 000, Tables 6–8; its L2 in both readings)" if paper else ""), fontsize=10)
    fixed_margins(figure, left=0.7, right=0.15, bottom=0.4, top=0.45, wspace=0.75)
    _save(figure, path)
    return path


def figure_names(runs: Sequence[RunData]) -> list[str]:
    """One unique PNG name per run (the bag directory's name, numbered if two share it)."""
    names: list[str] = []
    for run in runs:
        base = Path(run.bag).name or "run"
        name, k = f"{base}.png", 1
        while name in names:
            k += 1
            name = f"{base}_{k}.png"
        names.append(name)
    return names
