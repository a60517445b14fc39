"""``study --seed 004``: the LMI designs of problems (14) and (22), their SSV peaks and the nonlinear
runs (through the nodes for (14), ROS-free for (22)), checked against the seed's claims and against
physics the code does not compute."""
from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as signal
from _seed004_common import seed004_design

from uarm_control import seed004
from uarm_control.cli.study import main as study
from uarm_control.contract import LMI_HINF, LMI_HINF_NOMINAL, SEED004_METHODS
from uarm_control.experiment import run_without_ros
from uarm_control.harness.seed004 import STATIONARY_WINDOW_S, seed004_parameters
from uarm_control.laws.disturbances import steps_and_chirps
from uarm_control.scoring import load_run

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker
#: (with the other seed-004 files: one design).
pytestmark = pytest.mark.xdist_group("seed004")

P = seed004.TABLE_1


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("seed004") / "study"
    design_file = seed004_design()[2]               # the session's design (design --seed 004)
    assert study(["--seed", "004", "--output", str(out), "--no-progress", "--jobs", "2",
                  "--design-file", design_file]) == 0
    return out


@pytest.fixture(scope="module")
def results(study_dir):
    return json.loads((study_dir / "results.json").read_text())


def _runs(results):
    """{(problem, method): run record} of (14) and (22)."""
    out = {("14", r["method"]): r for r in results["runs"]}
    out.update({("22", a["method"]): a["run"] for a in results["design"]["problem_22"] if a["solved"]})
    return out


def test_the_files_of_the_contract_are_written(study_dir, results):
    design = json.loads((study_dir / "design.json").read_text())
    assert set(design["methods"]) == set(SEED004_METHODS) and design["feedback"].startswith("u = K y")
    for method in SEED004_METHODS:
        entry = design["methods"][method]
        assert {"generalized_plant", "discrete_controller", "sampled_controller"} <= set(entry)
        d = results["design"]["methods"][method]
        assert all(d["ssv"][k]["peak"] > 0 and d["exported"]["ssv"][k]["peak"] > 0 for k in ("RS", "NP", "RP"))
        assert d["ssv"]["rs_peak"] == d["ssv"]["RS"]["peak"] and 0 < d["ssv"]["rs_real_peak"] <= d["ssv"]["rs_peak"]
        assert d["gamma"] > 0 and d["solve_seconds"] > 0
    assert [r["method"] for r in results["runs"]] == list(SEED004_METHODS)
    attempts = results["design"]["problem_22"]
    assert [a["robust_lmi_14d"] for a in attempts] == [True, False]
    for a in attempts:                              # contract: {robust_lmi_14d, solved, gamma, …}
        assert a["solved"] and a["error"] is None and a["gamma"] > 0, a
        assert a["ssv"]["rs_peak"] > 0 and a["ssv"]["rs_real_peak"] > 0 and a["run"]["finite"]
    problem_22 = json.loads((study_dir / "design_22.json").read_text())
    assert set(problem_22["methods"]) == set(SEED004_METHODS)
    assert all((study_dir / "bags" / m / "metadata.yaml").exists() for m in SEED004_METHODS)
    assert {p.split("/")[-1] for p in results["figures"]} >= {
        "seed004_gain.png", "seed004_mu_rs.png", "seed004_mu_k.png", "seed004_steps.png", "seed004_fig7_nonlinear.png",
        "seed004_fig7_problem22.png"}


def test_robust_stability_as_the_seed_claims(results):
    K, Kh = results["design"]["methods"][LMI_HINF], results["design"]["methods"][LMI_HINF_NOMINAL]
    assert K["exported"]["order"] == 6
    assert K["ssv"]["rs_real_peak"] < 1.0 and K["exported"]["ssv"]["rs_real_peak"] < 1.0     # seed: μ_RS < 1 (real δ)
    # seed, Fig. 4: K̂'s μ_RS ≈ 15 dB, read off a plot with a 5-dB grid (±2 dB); it matches the complex-δ
    # bound (the real-δ peak, 7.7 dB here, is below it but above 0 dB: K̂ is not robustly stable)
    assert Kh["ssv"]["RS"]["peak_db"] == pytest.approx(15.0, abs=2.0)
    assert Kh["ssv"]["rs_real_peak"] > 1.0 and Kh["ssv"]["rs_real_peak"] < 10 ** (Kh["ssv"]["RS"]["peak_db"] / 20)
    assert K["sampled_data_stable"] == {"k_low": True, "k_high": True}


def test_the_recorded_run_is_the_ros_free_experiment_bit_for_bit(study_dir):
    """Messaging adds nothing: the bag of K equals the same experiment without ROS (its first 5 s,
    deterministic lockstep: the rest follows from the same state)."""
    recorded = load_run(study_dir / "bags" / LMI_HINF)
    bare = run_without_ros(seed004_parameters(LMI_HINF, str(study_dir / "design.json")), duration=5.0)
    n = bare.position.shape[0]
    assert recorded.position.shape[0] > n and np.array_equal(bare.position, recorded.position[:n])
    assert np.array_equal(bare.effort, recorded.effort[:n])


def test_the_nonlinear_runs_stay_bounded_and_visit_every_spring_segment(results, study_dir):
    for (_problem, _method), record in _runs(results).items():
        assert record["finite"] and record["duration_s"] == pytest.approx(seed004.FIG7_DURATION, abs=2e-3)
        assert record["peak_torque"] <= seed004.TORQUE_LIMIT + 1e-12
        assert record["max_abs_arm_rad"] < 2 * np.pi, record
        assert all(share > 0 for share in record["segment_share"]), record
    K = results["runs"][0]
    # seed Fig. 7: beyond Ψ only briefly while the small disturbances act, almost always under the 4 N·m
    assert K["high_stiffness_share_before"] < 0.2 and K["high_stiffness_share_after"] > 0.9, K
    run = load_run(study_dir / "bags" / LMI_HINF)
    t = (run.stamps_ns - run.stamps_ns[0]) * 1e-9
    recorded = run.disturbance_torque[:, 0]
    assert np.array_equal(recorded[1:], [steps_and_chirps(x) for x in t[1:]])   # the arm's w_a as read


def _independent_A(k):
    Ja, Jm, d, fm = P["J_a"], P["J_m"], P["d"], P["f_m"]
    Mi = np.linalg.inv(np.diag([Ja, Jm]))
    return np.block([[np.zeros((2, 2)), np.eye(2)],
                     [-Mi @ np.array([[k, -k], [-k, k]]), -Mi @ np.array([[d, -d], [-d, d + fm]])]])


def _linear_window_mean(controller: dict, dt: float = 1e-3) -> float:
    """Mean q_m over the stationary window of the joint linearised at k_high (eqs. 15–18, exact ZOH)
    with the exported discrete controller, under the same disturbance, from rest."""
    Ak, Bk, Ck, Dk = (np.atleast_2d(np.asarray(controller[x], float)) for x in "ABCD")
    B = np.array([[0, 0], [0, 0], [1 / P["J_a"], 0], [0, 1 / P["J_m"]]])        # [w_a, u]
    E = sla.expm(np.block([[_independent_A(P["k_high"]), B], [np.zeros((2, 6))]]) * dt)
    Ad, Bw, Bu = E[:4, :4], E[:4, 4:5], E[:4, 5:6]
    Cm = np.array([[0.0, 1.0, 0.0, 0.0]])                     # y = −q_m, u = C_K x_K + D_K y
    Acl = np.block([[Ad - Bu @ Dk @ Cm, Bu @ Ck], [-Bk @ Cm, Ak]])
    Bcl = np.vstack([Bw, np.zeros((Ak.shape[0], 1))])
    t = np.arange(round(seed004.FIG7_DURATION / dt) + 1) * dt
    d = np.array([steps_and_chirps(x) for x in t])
    _, q_m, _ = signal.dlsim((Acl, Bcl, np.hstack([Cm, np.zeros((1, Ak.shape[0]))]), [[0.0]], dt), d)
    window = (t >= STATIONARY_WINDOW_S[0]) & (t < STATIONARY_WINDOW_S[1])
    return float(np.mean(q_m[window, 0]))


def test_the_stationary_motor_error(results, study_dir):
    """The seed: "q_m(t) does not have any stationary error". At rest a constant arm disturbance d is
    balanced by u = −d (arm: τ_s = −d; motor: u = τ_s); the mean q_m of the last 5 s is recorded per
    controller and equals the prediction of the linearised joint (k_high: the spring stays beyond Ψ
    after 25 s) with the exported controller — an independent model — to 2 mrad. Whether it meets the
    issue's 0.02 rad is reported (docs/seed004.md), not asserted."""
    run = load_run(study_dir / "bags" / LMI_HINF)
    t = (run.stamps_ns - run.stamps_ns[0]) * 1e-9
    window = (t >= STATIONARY_WINDOW_S[0]) & (t < STATIONARY_WINDOW_S[1])
    d = np.nanmean(run.disturbance_torque[window, 0])
    assert d == pytest.approx(4.0)
    assert np.mean(run.effort[window, 1]) == pytest.approx(-d, rel=0.02)           # the static balance
    assert results["runs"][0]["mean_motor_rad"] == pytest.approx(float(np.mean(run.position[window, 1])), abs=1e-12)
    files = {"14": json.loads((study_dir / "design.json").read_text())["methods"],
             "22": json.loads((study_dir / "design_22.json").read_text())["methods"]}
    for (problem, method), record in _runs(results).items():
        predicted = _linear_window_mean(files[problem][method]["discrete_controller"])
        assert record["mean_motor_rad"] == pytest.approx(predicted, abs=2e-3), (problem, method)
        K = results["design"]["methods"][method] if problem == "14" else next(
            a["design"] for a in results["design"]["problem_22"] if a["method"] == method)
        assert 0.0 < K["stationary_q_m_per_N_m"] < np.inf
