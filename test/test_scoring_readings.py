"""Both readings of the seed's L2 beside its value, the fit summary per reading, the comparison chart's
panels, and the readings of eq. 28's E_τ (issue 20.3), against closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest

from uarm_control.scoring import RunData, RunScore, format_tables, paper_fit
from uarm_control.scoring import plots as plots_module
from uarm_control.scoring.readings import (
    command_integral,
    format_readings,
    readings_of,
    torque_integral,
    until,
)
from uarm_control.scoring.smoothing import moving_average

#: Seed 000, Table 6 (no disturbance), typed from the paper: (E_τ N·m·s, L2 as printed).
SEED_TABLE_6 = {"h2": (1.78, 4.9), "hinf": (1.09, 3.6), "h2hinf": (1.41, 3.1), "mu": (1.31, 3.8)}
#: Tables 7 and 8 likewise.
SEED_TABLES_7_8 = {("h2", "td1"): (2.54, 12.6), ("hinf", "td1"): (1.13, 6.8), ("h2hinf", "td1"): (1.70, 6.1),
                   ("mu", "td1"): (1.20, 4.6), ("h2", "td2"): (2.76, 14.9), ("hinf", "td2"): (1.34, 7.7),
                   ("h2hinf", "td2"): (1.80, 7.2), ("mu", "td2"): (1.36, 6.7)}
SEED = {**{(law, "none"): v for law, v in SEED_TABLE_6.items()}, **SEED_TABLES_7_8}

H = 1e-3  # s
N = 5000  # samples 0..N: 5 s


def _score(law: str, disturbance: str, e_tau: float, l2_deg: float) -> RunScore:
    return RunScore(bag=f"{law}_{disturbance}", controller=law, disturbance=disturbance, E_tau=e_tau,
                    L2_deg=l2_deg, T_f=5.0, samples=N + 1, missing_periods=0, complete=True)


def test_the_table_shows_both_l2_readings_each_against_the_seed():
    text = format_tables([_score("h2", "none", 0.89, 7.0)], paper=True)
    assert "| L2 (°) / paper | L2² (°²) / paper |" in text
    # E_τ 0.89 / 1.78 = 0.50; L2 7 / 4.9 = 1.43 (RMS reading); 49 / 4.9 = 10.00 (mean-square reading)
    assert "| 1.78 | 4.9 | 0.50 | 1.43 | 10.00 |" in text
    assert "L2 read as eq. (28)'s RMS (°): mean |ln(ours/seed)| " in text
    assert "L2 read as the header's mean square (°²)" in text


def test_paper_fit_per_reading_on_known_ratios():
    """E_τ twice the seed's everywhere; L2 = √(seed): the mean square matches the seed exactly, the RMS
    is 1/√(seed) of it, within ×3 exactly where the seed's value is at most 9."""
    scores = [_score(law, d, 2 * e, math.sqrt(l2)) for (law, d), (e, l2) in SEED.items()]
    square, rms = paper_fit(scores, "L2_sq_deg"), paper_fit(scores, "L2_deg")
    assert square.cells == rms.cells == 24
    assert square.mean_abs_log_l2 == pytest.approx(0.0, abs=1e-12)
    assert square.mean_abs_log == pytest.approx(math.log(2) / 2)
    assert square.within == 24
    expected_l2 = sum(0.5 * math.log(l2) for _, l2 in SEED.values()) / 12
    assert rms.mean_abs_log_l2 == pytest.approx(expected_l2)
    assert rms.mean_abs_log == pytest.approx((math.log(2) + expected_l2) / 2)
    assert rms.within == 12 + sum(l2 <= 9 for _, l2 in SEED.values()) == 22
    assert paper_fit([_score("ct", "none", 1.0, 1.0)], "L2_deg") is None  # the seed has no ct row
    with pytest.raises(ValueError, match="reading"):
        paper_fit(scores, "L2")


def test_the_comparison_chart_marks_the_seeds_l2_in_both_readings(monkeypatch, tmp_path):
    captured = []
    monkeypatch.setattr(plots_module, "_save", lambda figure, path: captured.append(figure))
    scores = [_score("h2", "none", 1.5, 2.0), _score("mu", "td1", 1.2, 3.0)]
    plots_module.plot_comparison(scores, tmp_path / "c.png", paper=True)
    axes = captured[0].axes
    assert len(axes) == 3
    assert "(°)" in axes[1].get_ylabel() and "(°²)" in axes[2].get_ylabel()
    for axis, ours in ((axes[0], [1.5, 1.2]), (axes[1], [2.0, 3.0]), (axes[2], [4.0, 9.0])):
        assert sorted(p.get_height() for p in axis.patches) == pytest.approx(sorted(ours))
    for axis, column in ((axes[0], 0), (axes[1], 1), (axes[2], 1)):
        marks = sorted(float(y) for c in axis.collections for _, y in c.get_offsets())
        assert marks == pytest.approx(sorted([SEED[("h2", "none")][column], SEED[("mu", "td1")][column]]))


# -- E_τ readings ---------------------------------------------------------------------------------------------
def _run(disturbance_until: int = 2000) -> RunData:
    """Joint 1: 0.3 ± 0.1 N·m alternating every sample (a 500-Hz chatter), joint 2 passive (effort 0,
    commanded 0.7 that the plant ignores), joint 3: −0.4 N·m. A motor-side disturbance of 0.05 N·m on
    joint 1 answers states 0..disturbance_until−1: the command is the effort of the next period less it.
    Errors: joint 2 0.01 rad over (0, 2] s, joint 1 0.02 rad over (2, 5] s."""
    k = np.arange(N + 1)
    effort = np.column_stack([0.3 + 0.1 * (-1.0) ** k, np.zeros(N + 1), np.full(N + 1, -0.4)])
    disturbance = np.zeros((N + 1, 3))
    disturbance[:disturbance_until, 0] = 0.05
    command = np.full((N + 1, 3), np.nan)
    command[:-1] = effort[1:] - disturbance[:-1]
    command[:-1, 1] = 0.7
    reference = np.full((N + 1, 3), np.nan)
    reference[: 2001, 1] = 0.01
    reference[2001:, 0] = 0.02
    return RunData(bag="h2_td1", joint_names=["joint1", "joint2", "joint3"], stamps_ns=k * 1_000_000,
                   position=np.zeros((N + 1, 3)), effort=effort, reference=reference,
                   custom_data={"controller": "h2", "disturbance": "td1"}, disturbance_torque=disturbance,
                   command=command)


def test_torque_integrals_in_closed_form():
    run = _run()
    # Σ_{k=1..N} (0.3 + 0.1 (−1)^k + 0.4) h: the alternation sums to 0 over an even N
    assert torque_integral(run.stamps_ns, run.effort) == pytest.approx(0.7 * N * H, rel=1e-12)
    # ‖τ‖₂: half the samples √(0.4² + 0.4²), half √(0.2² + 0.4²)
    euclidean = N / 2 * H * (math.hypot(0.4, 0.4) + math.hypot(0.2, 0.4))
    assert torque_integral(run.stamps_ns, run.effort, "euclidean") == pytest.approx(euclidean, rel=1e-12)
    # the controller's own torque: |0.3 ± 0.1 − 0.05| = 0.25 ± 0.1 over 2000 periods, then 0.3 ± 0.1;
    # joint 2's 0.7 is not counted (its effort is 0 throughout: passive)
    expected = H * (0.25 * 2000 + 0.3 * (N - 2000) + 0.4 * N)
    assert command_integral(run.stamps_ns, run.command, run.effort) == pytest.approx(expected, rel=1e-12)
    with pytest.raises(ValueError, match="norm"):
        torque_integral(run.stamps_ns, run.effort, "max")


def test_moving_mean_removes_the_alternation_after_one_window():
    x = np.column_stack([0.3 + 0.1 * (-1.0) ** np.arange(40), np.arange(40.0)])
    mean = moving_average(np.arange(40) * 1_000_000, x, 0.010, trailing=True)  # 10 samples at 1 kHz
    np.testing.assert_allclose(mean[9:, 0], 0.3, rtol=0, atol=1e-15)
    # the first samples average what there is: 0.3 + 0.1 / (i + 1) for even i, 0.3 for odd i
    np.testing.assert_allclose(mean[:9, 0], [0.3 + (0.1 / (i + 1) if i % 2 == 0 else 0.0) for i in range(9)])
    np.testing.assert_allclose(mean[9:, 1], np.arange(9, 40) - 4.5)  # a ramp lags by half the window
    with pytest.raises(ValueError):
        moving_average(np.arange(40) * 1_000_000, x, 0.0, trailing=True)


def test_readings_of_a_run_in_closed_form():
    run = _run()
    r = readings_of(run, until_s=4.0, mean_s=0.010)
    assert r.E_tau == pytest.approx(0.7 * N * H, rel=1e-12)
    assert r.E_tau_until == pytest.approx(0.7 * 4000 * H, rel=1e-12)
    # 10-ms mean: samples 1..8 see partial windows (0.3 + 0.1/(i + 1) for even i), 0.3 from sample 9 on
    partial = sum(0.1 / (i + 1) for i in range(1, 9) if i % 2 == 0)
    assert r.E_tau_mean == pytest.approx(H * (0.3 * N + partial + 0.4 * N), rel=1e-12)
    # ‖e‖² = 1e-4 rad² over samples 1..2000, 4e-4 over 2001..5000
    square = (2000 * 1e-4 + 3000 * 4e-4) / N
    assert r.L2_sq_deg == pytest.approx(math.degrees(1) ** 2 * square, rel=1e-12)
    assert r.L2_deg == pytest.approx(math.degrees(math.sqrt(square)), rel=1e-12)
    assert r.L2_sq_deg_until == pytest.approx(math.degrees(1) ** 2 * (2000 * 1e-4 + 2000 * 4e-4) / 4000, rel=1e-12)
    assert until(run, 4.0).stamps_ns[-1] == 4000 * 1_000_000 and r.T_f == pytest.approx(5.0)
    text = format_readings([r])
    assert "| H2 | td1 | 3.500 |" in text
    # the seed's H2 / τd1 E_τ is 2.54: |ln(3.5 / 2.54)| in the first E_τ column of the summary row
    assert f"| mean \\|ln(ours/seed)\\| | | {abs(math.log(3.5 / 2.54)):.3f} |" in text


def test_no_command_recorded_leaves_that_reading_empty():
    run = _run()
    run.command = None
    assert readings_of(run).E_tau_command is None
    assert "| – |" in format_readings([readings_of(run)])
