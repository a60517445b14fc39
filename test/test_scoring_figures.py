"""The figures' torque moving average (against independent facts) and the per-controller figure
(like seed 000's Figs. 4–7) read back from its matplotlib Figure and its file."""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from uarm_control.contract import MU, NO_DISTURBANCE, SEED000_DISTURBANCE_PROFILES, UARM_JOINTS, Phase
from uarm_control.scoring.bagdata import RunData
from uarm_control.scoring.smoothing import moving_average

MS = 1_000_000  # ns


def _uniform(n: int, step_ns: int = MS) -> np.ndarray:
    return np.arange(n, dtype=np.int64) * step_ns


# -- the moving average -----------------------------------------------------------------------------


def test_a_constant_stays_that_constant_up_to_the_ends_on_any_grid():
    rng = np.random.default_rng(1)
    stamps = np.cumsum(rng.integers(MS // 2, 3 * MS, size=400)).astype(np.int64)  # uneven steps
    values = np.full((400, 3), [0.7, -2.0, 0.0])
    assert np.allclose(moving_average(stamps, values), values, rtol=0, atol=1e-12)


def test_interior_is_numpy_convolve_with_25_samples_and_the_ends_average_what_exists():
    """At 1 kHz the 25-ms window holds the samples k − 12 … k + 12 (numpy.convolve's 'valid' part);
    at the ends the window is cut to the samples that exist."""
    rng = np.random.default_rng(2)
    x = rng.normal(size=(300, 2))
    mean = moving_average(_uniform(300), x, 0.025)
    for j in range(2):
        assert np.allclose(mean[12:-12, j], np.convolve(x[:, j], np.ones(25) / 25, mode="valid"), atol=1e-12)
    assert np.allclose(mean[0], x[:13].mean(axis=0)) and np.allclose(mean[5], x[:18].mean(axis=0))
    assert np.allclose(mean[-1], x[-13:].mean(axis=0))
    assert np.allclose(moving_average(_uniform(300), x[:, 1]), mean[:, 1])  # a 1-D series: the same column


def test_a_square_wave_of_period_2_ms_averages_to_its_mean():
    """±A about m, switching every sample at 1 kHz: a window of whole periods (24 ms) gives m exactly;
    the 25-ms window holds one sample more of one sign, m ± A/25."""
    m, a = 0.3, 1.0
    x = m + a * np.where(np.arange(200) % 2 == 0, 1.0, -1.0)
    whole = moving_average(_uniform(200), x, 0.024)
    assert np.allclose(whole[12:-12], m, atol=1e-12)
    odd = moving_average(_uniform(200), x, 0.025)
    assert np.allclose(np.abs(odd[12:-12] - m), a / 25, atol=1e-12)


def test_the_window_is_in_time_not_in_samples():
    """At 500 Hz the 25-ms window holds 13 samples (offsets −12, −10, …, +12 ms); across a gap in the
    stamps it holds only those on the recorded side."""
    rng = np.random.default_rng(3)
    x = rng.normal(size=200)
    mean = moving_average(_uniform(200, 2 * MS), x, 0.025)
    assert np.allclose(mean[6:-6], np.convolve(x, np.ones(13) / 13, mode="valid"), atol=1e-12)
    stamps = np.concatenate([_uniform(100), 200 * MS + _uniform(100)])  # 0–99 ms, then 200–299 ms
    gap = moving_average(stamps, x, 0.025)
    assert gap[99] == pytest.approx(x[87:100].mean()) and gap[100] == pytest.approx(x[100:113].mean())


def test_nan_samples_are_left_out_and_a_window_of_nothing_is_nan():
    x = np.arange(60, dtype=float)
    x[30:] = np.nan
    mean = moving_average(_uniform(60), x, 0.005)  # offsets −2 … +2
    assert mean[10] == pytest.approx(10.0) and mean[29] == pytest.approx(np.mean([27, 28, 29]))
    assert np.all(np.isnan(mean[32:]))


@pytest.mark.parametrize(("stamps", "values", "window"), [
    (_uniform(10), np.zeros(10), 0.0), (_uniform(10), np.zeros(9), 0.025), (_uniform(10), np.zeros((9, 2)), 0.025)])
def test_a_window_of_no_length_or_values_off_the_stamps_are_refused(stamps, values, window):
    with pytest.raises(ValueError):
        moving_average(stamps, values, window)


# -- the per-controller figure ---------------------------------------------------------------------------

N, SWITCH = 3001, 1500  # 3 s at 1 kHz; phase 2 from 1.5 s


def synthetic_run(disturbance: str, *, controller: str = MU, passive: bool = True, chatter: float = 0.4) -> RunData:
    """An APA-like run: joint 2 passive (zero torque) when ``passive``, joints 1 and 3 with a slow torque
    plus sample-to-sample chatter, a disturbance on joint 1 unless ``none``."""
    t = np.arange(N) * 1e-3
    k = SEED000_DISTURBANCE_PROFILES.index(disturbance)
    position = np.column_stack([np.sin(t) * (1 + 0.1 * k), np.minimum(t, 0.35), np.maximum(t - 1.5, 0.0)])
    effort = np.column_stack([0.2 * np.sin(3 * t), 0.1 * np.cos(t), 0.05 * np.sin(2 * t)])
    effort += chatter * np.where(np.arange(N) % 2 == 0, 1.0, -1.0)[:, None]
    if passive:
        effort[:, 1] = 0.0
    reference = np.full((N, 3), np.nan)
    reference[:SWITCH, 1] = 0.35
    reference[SWITCH:, [0, 2]] = 0.5
    disturbance_torque = np.zeros((N, 3))
    if disturbance != NO_DISTURBANCE:
        disturbance_torque[:, 0] = 0.1 * k * np.exp(-t) * np.sin(4 * np.pi * t)
    stamps = np.arange(N, dtype=np.int64) * MS
    phases = [(0, Phase.PHASE1), (int(stamps[SWITCH]), Phase.PHASE2), (int(stamps[-1]), Phase.DONE)]
    return RunData(f"bags/{controller}_{disturbance}", list(UARM_JOINTS), stamps, position, effort, reference,
                   phases, {"controller": controller, "disturbance": disturbance},
                   disturbance_torque=disturbance_torque)


def _lines(axis) -> list:
    """The data lines of ``axis`` (not the phase marks, which are vertical, nor the zero line)."""
    return [line for line in axis.get_lines() if len(line.get_xdata()) > 2]


def test_the_law_figure_overlays_the_disturbances_in_the_seeds_layout():
    from uarm_control.scoring.paper_figures import law_figure
    runs = [synthetic_run(d) for d in reversed(SEED000_DISTURBANCE_PROFILES)]  # any order given
    figure = law_figure(runs)
    visible = [axis for axis in figure.axes if axis.get_visible()]
    assert [axis.get_ylabel() for axis in visible] == ["q1 (°)", "τ1 (N·m)", "q2 (°)", "τ3 (N·m)", "q3 (°)",
                                                       "τd (N·m), joint 1"]
    q1, tau1, q2, tau3, q3, tau_d = visible
    assert "Fig. 7" in figure.get_suptitle()  # μ is the seed's Fig. 7
    ordered = sorted(runs, key=lambda r: SEED000_DISTURBANCE_PROFILES.index(r.disturbance))
    for axis, j in ((q1, 0), (q2, 1), (q3, 2)):  # three runs and the reference (dashed)
        lines = _lines(axis)
        assert len(lines) == 4 and lines[-1].get_linestyle() == "--"
        for line, run in zip(lines, ordered):  # drawn in the seed's order: none, τd1, τd2
            assert np.allclose(line.get_ydata(), np.degrees(run.position[:, j]))
    for axis, j in ((tau1, 0), (tau3, 2)):  # three raw traces (light) under three 25-ms means
        lines = _lines(axis)
        assert len(lines) == 6 and all(line.get_alpha() < 0.2 for line in lines[:3])
        for line, run in zip(lines[3:], ordered):
            assert np.allclose(line.get_ydata(), moving_average(run.stamps_ns, run.effort[:, j]))
            assert np.max(np.abs(line.get_ydata() - run.effort[:, j])) > 0.3  # the chatter is averaged out
        low, high = axis.get_ylim()
        assert low < min(line.get_ydata().min() for line in lines[3:]) and high < 0.75  # the means, not the raw ±0.4
    assert len(_lines(tau_d)) == 2  # τd1 and τd2; none has no disturbance
    phase_marks = [line for line in q1.get_lines() if len(line.get_xdata()) == 2 and line.get_linestyle() == ":"]
    assert sorted(line.get_xdata()[0] for line in phase_marks) == pytest.approx([1.5, 3.0])
    legend = [text.get_text() for text in figure.legends[0].get_texts()]
    assert len(legend) == 4 and legend[0].startswith("without disturbance") and legend[-1] == "reference"
    assert "τd1, eq. (26)" in legend[1] and "E_τ" in legend[1] and "L2" in legend[1]


def test_every_joint_driven_adds_a_row_and_hides_the_empty_position_panel():
    from uarm_control.scoring.paper_figures import law_figure
    figure = law_figure([synthetic_run(d, passive=False) for d in SEED000_DISTURBANCE_PROFILES])
    assert len(figure.axes) == 8 and [a.get_visible() for a in figure.axes].count(False) == 1
    assert [a.get_ylabel() for a in figure.axes[1::2]] == ["τ1 (N·m)", "τ2 (N·m)", "τ3 (N·m)", "τd (N·m), joint 1"]
    assert not figure.axes[6].get_visible()  # the left column has three joints for four rows
    assert figure.axes[4].get_xlabel() == "time (s)"  # the last position panel carries the time axis


def _png_size(path: Path) -> tuple[int, int]:
    header = path.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", header[16:24])


def test_plot_laws_writes_one_file_per_controller_whole(tmp_path):
    from uarm_control.contract import H2
    from uarm_control.scoring.paper_figures import DPI, plot_laws
    runs = [synthetic_run(d) for d in SEED000_DISTURBANCE_PROFILES] + [synthetic_run(NO_DISTURBANCE, controller=H2)]
    written = plot_laws(runs, tmp_path)
    assert [p.name for p in written] == [f"law_{MU}.png", f"law_{H2}.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in written)  # no temporary files
    assert _png_size(written[0]) == (11 * DPI, round((1.0 + 2.15 * 3) * DPI))
    assert written[0].stat().st_size > 50_000  # drawn, not blank
    with pytest.raises(ValueError, match="more than one controller"):
        from uarm_control.scoring.paper_figures import plot_law
        plot_law(runs, tmp_path / "mixed.png")


def test_the_run_figure_draws_the_torque_mean_over_the_raw_trace_and_the_disturbance(tmp_path, monkeypatch):
    from uarm_control.scoring import plots
    kept = {}
    monkeypatch.setattr(plots, "_save", lambda figure, path: kept.setdefault("figure", figure))
    run = synthetic_run(SEED000_DISTURBANCE_PROFILES[1])
    plots.plot_run(run, tmp_path / "run.png")
    torque = kept["figure"].axes[1]
    labels = [line.get_label() for line in _lines(torque) if not line.get_label().startswith("_")]
    assert labels == ["τ1, 25-ms mean", "τ3, 25-ms mean", "τd on joint 1"]  # the passive joint 2 left out
    means = [line for line in _lines(torque) if line.get_label().endswith("mean")]
    assert np.allclose(means[0].get_ydata(), moving_average(run.stamps_ns, run.effort[:, 0]))
    raw = [line for line in _lines(torque) if line.get_label().startswith("_")]
    assert len(raw) == 2 and all(line.get_alpha() <= 0.25 for line in raw)
    assert np.allclose(_lines(torque)[-1].get_ydata(), run.disturbance_torque[:, 0])
