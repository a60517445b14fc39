"""One figure per controller, like seed 000's Figs. 4–7 ("Joint positions and torques, <law> controller").

The seed's Figs. 4 (H2), 5 (H∞), 6 (H2/H∞) and 7 (μ) are one figure per law, and its text compares the
laws by how they hold up under the disturbances (Tables 6–8): here each law's runs under every
disturbance are overlaid, one colour per disturbance. Left column: the joint positions q1…q3 with
the reference dashed (joints 1 and 3 have none in phase 1, the seed's text). Right column: the torque
of each driven joint (the passive joint 2 of APA has none) as its 25-ms moving average over the
raw samples drawn light, then the recorded disturbance torque. Phase switches dotted on every panel.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..atomic import save_figure
from ..contract import ROBUST_LAWS, SEED000_DISTURBANCE_PROFILES
from ..figures import fixed_margins
from .bagdata import RunData, experiment_window, load_run
from .metrics import score_run
from .paper import DISTURBANCE_TABLES, law_name
from .plots import RAW_NOTE, disturbed_joints, draw_torque, driven_joints, mark_phases, phase_changes, torque_limits

__all__ = ["PAPER_FIGURE", "law_figure", "law_figure_name", "plot_law", "plot_laws", "plot_law_bags"]

#: The seed's figure number of each robust law (Figs. 4–7; computed torque has none).
PAPER_FIGURE = dict(zip(ROBUST_LAWS, range(4, 8)))
#: One colour per disturbance, in the seed's order (none, τd1, τd2); others take the next ones.
COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:brown", "tab:olive")
#: Resolution of the files (dots per inch), as the per-run figures.
DPI = 120
#: The raw torque's alpha for one run; ``k`` overlaid runs take it / √k each (three: ≈ 0.12).
RAW_ALPHA = 0.2


def law_figure_name(law: str | None) -> str:
    """The file name of a law's figure: ``law_<law>.png``."""
    return f"law_{law or 'unlabelled'}.png"


def _order(run: RunData) -> tuple[int, str]:
    d = run.disturbance or ""
    profiles = list(SEED000_DISTURBANCE_PROFILES)
    return (profiles.index(d) if d in profiles else len(profiles), d)


def _label(run: RunData) -> str:
    """The legend's name of a run: its disturbance (the seed's words) and its E_τ and L2."""
    d = run.disturbance
    name = DISTURBANCE_TABLES[d][1].removeprefix("disturbance ") if d in DISTURBANCE_TABLES else (d or "unlabelled")
    score = score_run(run)
    return f"{name}: E_τ {score.E_tau:.3f} N·m·s, L2 {score.L2_deg:.2f}°"


def _phase_changes(runs: Sequence[RunData]) -> list[tuple[float, int]]:
    """Every run's phase changes, those within 1 ms of one already listed merged (the runs of a law
    usually switch at the same time)."""
    merged: list[tuple[float, int]] = []
    for run in runs:
        for when, phase in phase_changes(run):
            if not any(abs(when - w) < 1e-3 and phase == p for w, p in merged):
                merged.append((when, phase))
    return sorted(merged)


def _widths(k: int) -> list[float]:
    """Line widths of ``k`` overlaid runs, the first widest: where the runs coincide (phase 2, after
    the disturbances), each earlier run still shows as an edge around the later ones."""
    return [2.4 - 1.4 * i / max(1, k - 1) for i in range(k)]


def _positions(axis: Axes, runs: Sequence[RunData], j: int, colors: Sequence[str]) -> None:
    for run, color, width in zip(runs, colors, _widths(len(runs))):
        axis.plot(run.time_s, np.degrees(run.position[:, j]), color=color, linewidth=width)
    with_reference = next((r for r in runs if not np.all(np.isnan(r.reference[:, j]))), None)
    if with_reference is not None:
        axis.plot(with_reference.time_s, np.degrees(with_reference.reference[:, j]),
                  color="black", linestyle="--", linewidth=1.0)
    axis.set_ylabel(f"q{j + 1} (°)")


def plot_law(runs: Sequence[RunData], path: Path | str) -> Path:
    """:func:`law_figure` of ``runs`` written to the PNG file ``path`` (atomically); returns ``path``."""
    figure = law_figure(runs)
    FigureCanvasAgg(figure)
    return save_figure(figure, path, dpi=DPI)


def law_figure(runs: Sequence[RunData]) -> Figure:
    """The figure of one law: its runs (one per disturbance, or more) overlaid (module docstring).

    Parameters
    ----------
    runs
        Runs of one controller, each cropped to its experiment (``experiment_window``), in any
        order (drawn in the seed's order of the disturbances).

    Returns
    -------
    matplotlib.figure.Figure
        Rows: one per joint (left: q_j) and per driven joint plus the disturbance (right: τ_j, τd);
        the unused panels hidden.

    Raises
    ------
    ValueError
        No runs, or runs of different controllers or joints.
    """
    if not runs:
        raise ValueError("plot_law needs at least one run")
    if len({r.controller for r in runs}) > 1 or len({tuple(r.joint_names) for r in runs}) > 1:
        raise ValueError(f"plot_law: runs of more than one controller or arm: {[r.bag for r in runs]}")
    runs = sorted(runs, key=_order)
    colors = [COLORS[i % len(COLORS)] for i in range(len(runs))]
    n = len(runs[0].joint_names)
    driven = driven_joints(runs)
    disturbed = [(run, color, j) for run, color in zip(runs, colors) for j in disturbed_joints(run)]
    rows = max(n, len(driven) + bool(disturbed))
    figure = Figure(figsize=(11.0, 1.0 + 2.15 * rows))
    axes = figure.subplots(rows, 2, sharex=True, squeeze=False)
    for j in range(n):
        _positions(axes[j, 0], runs, j, colors)
    for row, j in enumerate(driven):
        for run, color in zip(runs, colors):  # the raw traces under every mean
            draw_torque(axes[row, 1], run, j, color, None, mean=False, raw_alpha=RAW_ALPHA / len(runs) ** 0.5)
        means = [draw_torque(axes[row, 1], run, j, color, None, raw=False, linewidth=width)
                 for run, color, width in zip(runs, colors, _widths(len(runs)))]
        axes[row, 1].set_ylim(*torque_limits(means))
        axes[row, 1].set_ylabel(f"τ{j + 1} (N·m)")
    if disturbed:
        axis = axes[len(driven), 1]
        for run, color, j in disturbed:
            assert run.disturbance_torque is not None  # disturbed_joints found some
            axis.plot(run.time_s, run.disturbance_torque[:, j], color=color, linewidth=1.2)
        axis.set_ylabel("τd (N·m), joint " + ", ".join(sorted({str(j + 1) for _, _, j in disturbed})))
        axis.axhline(0.0, color="0.6", linewidth=0.8)
    used = [axes[j, 0] for j in range(n)] + [axes[r, 1] for r in range(len(driven) + bool(disturbed))]
    for axis in axes.flat:
        if axis in used:
            axis.grid(True, alpha=0.3)
        else:
            axis.set_visible(False)
    for column in (0, 1):  # the time axis under the last panel of each column
        last = max(r for r in range(rows) if axes[r, column] in used)
        axes[last, column].tick_params(labelbottom=True)
        axes[last, column].set_xlabel("time (s)")
    mark_phases(used, _phase_changes(runs), (axes[0, 0], axes[0, 1]))
    axes[0, 0].set_title("joint positions (dashed: reference)", fontsize=9)
    axes[0, 1].set_title("motor torques: 25-ms mean; " + RAW_NOTE.replace("\n", " "), fontsize=9)
    handles = [Line2D([], [], color=c, linewidth=w, label=_label(r))
               for r, c, w in zip(runs, colors, _widths(len(runs)))]
    handles.append(Line2D([], [], color="black", linestyle="--", linewidth=1.0, label="reference"))
    law = runs[0].controller
    paper = f"seed 000, Fig. {PAPER_FIGURE[law]}" if law in PAPER_FIGURE else "no figure in seed 000"
    figure.suptitle(f"{law_name(law)}: joint positions and torques under each disturbance ({paper})",
                    fontsize=11, y=1.0 - 0.12 / figure.get_figheight())
    legend_rows = -(-len(handles) // 2)
    figure.legend(handles=handles, loc="upper center", ncol=2, fontsize=8, frameon=False,
                  bbox_to_anchor=(0.5, 1.0 - 0.38 / figure.get_figheight()))
    fixed_margins(figure, left=0.75, right=0.35, bottom=0.55, top=0.75 + 0.2 * legend_rows, wspace=0.85,
                  hspace=0.15)
    return figure


def plot_laws(runs: Sequence[RunData], directory: Path | str) -> list[Path]:
    """:func:`plot_law` for each controller among ``runs`` into ``directory``
    (:func:`law_figure_name`), in the order the controllers first appear."""
    by_law: dict[str | None, list[RunData]] = {}
    for run in runs:
        by_law.setdefault(run.controller, []).append(run)
    directory = Path(directory)
    return [plot_law(group, directory / law_figure_name(law)) for law, group in by_law.items()]


def plot_law_bags(bags: Sequence[Path | str], directory: Path | str) -> list[Path]:
    """:func:`plot_laws` of recorded bags, each read and cropped to its experiment as the study scores it."""
    return plot_laws([experiment_window(load_run(bag, need_phase=True)) for bag in bags], directory)
