"""``study --seed 004``: the LMI designs, their SSV peaks and the nonlinear runs through the nodes
(issue 13), checked against the seed's claims and against physics the code does not compute."""
from __future__ import annotations

import json

import numpy as np
import pytest

from uarm_control import seed004
from uarm_control.cli.study import main as study
from uarm_control.contract import LMI_HINF, LMI_HINF_NOMINAL, SEED004_METHODS
from uarm_control.experiment import run_without_ros
from uarm_control.harness.seed004 import STATIONARY_WINDOW_S, seed004_parameters
from uarm_control.laws.disturbances import steps_and_chirps
from uarm_control.scoring import load_run


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("seed004") / "study"
    assert study(["--seed", "004", "--output", str(out), "--no-progress", "--jobs", "2"]) == 0
    return out


@pytest.fixture(scope="module")
def results(study_dir):
    return json.loads((study_dir / "results.json").read_text())


def test_the_files_of_the_contract_are_written(study_dir, results):
    design = json.loads((study_dir / "design.json").read_text())
    assert set(design["methods"]) == set(SEED004_METHODS) and design["feedback"].startswith("u = K y")
    for method in SEED004_METHODS:
        entry = design["methods"][method]
        assert {"generalized_plant", "discrete_controller", "sampled_controller"} <= set(entry)
        d = results["design"]["methods"][method]
        assert all(d["ssv"][k]["peak"] > 0 and d["exported"]["ssv"][k]["peak"] > 0 for k in ("RS", "NP", "RP"))
        assert d["gamma"] > 0 and d["solve_seconds"] > 0
    assert [r["method"] for r in results["runs"]] == list(SEED004_METHODS)
    attempts = results["design"]["problem_22"]
    assert [a["robust_lmi_14d"] for a in attempts] == [True, False]
    assert all(a["solved"] == (a["error"] is None) and (not a["solved"] or a["gamma"] > 0) for a in attempts)
    assert all((study_dir / "bags" / m / "metadata.yaml").exists() for m in SEED004_METHODS)
    assert {p.split("/")[-1] for p in results["figures"]} >= {
        "seed004_gain.png", "seed004_mu_rs.png", "seed004_mu_k.png", "seed004_steps.png", "seed004_fig7_nonlinear.png"}


def test_robust_stability_as_the_seed_claims(results):
    K, Kh = results["design"]["methods"][LMI_HINF], results["design"]["methods"][LMI_HINF_NOMINAL]
    assert K["exported"]["order"] == 6 and K["exported"]["ssv"]["RS"]["peak"] < 1.0   # seed: mu_RS < 1
    assert Kh["ssv"]["RS"]["peak_db"] > 10.0                                           # seed: ≈ 15 dB
    assert K["sampled_data_stable"] == {"k_low": True, "k_high": True}


def test_the_recorded_run_is_the_ros_free_experiment_bit_for_bit(study_dir):
    """Messaging adds nothing: the bag of K equals the same experiment without ROS."""
    recorded = load_run(study_dir / "bags" / LMI_HINF)
    bare = run_without_ros(seed004_parameters(LMI_HINF, str(study_dir / "design.json")))
    assert bare.position.shape == recorded.position.shape and np.array_equal(bare.position, recorded.position)
    assert np.array_equal(bare.effort, recorded.effort)


def test_the_nonlinear_runs_stay_bounded_and_visit_every_spring_segment(results, study_dir):
    for record in results["runs"]:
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


def test_the_stationary_error_of_k(results, study_dir):
    """At rest a constant arm disturbance d is balanced by u = −d (arm: τ_s = −d; motor: u = τ_s), so a
    controller of DC gain K(1) leaves q_m = d/K(1). The seed claims no stationary error; K's DC gain is
    finite (2.2 N·m/rad), and in the seed's 50 s the mean q_m of the last 5 s is recorded as a finding."""
    run = load_run(study_dir / "bags" / LMI_HINF)
    t = (run.stamps_ns - run.stamps_ns[0]) * 1e-9
    window = (t >= STATIONARY_WINDOW_S[0]) & (t < STATIONARY_WINDOW_S[1])
    d = np.nanmean(run.disturbance_torque[window, 0])
    assert d == pytest.approx(4.0)
    assert np.mean(run.effort[window, 1]) == pytest.approx(-d, rel=0.02)           # the static balance
    K = results["design"]["methods"][LMI_HINF]
    assert 0.0 < K["stationary_q_m_per_N_m"] < np.inf
    finding = results["runs"][0]["mean_motor_rad"]
    assert 0.0 < finding < d * K["stationary_q_m_per_N_m"]  # on its way to d/K(1): the seed's claim fails
