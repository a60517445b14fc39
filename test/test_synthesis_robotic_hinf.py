"""Seed 001's design (Chen, Lee & Feng, Corollary 1): T0, K from γ, R, Q, against the seed's numbers."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from uarm_control import seed001
from uarm_control.synthesis.robotic_hinf import (
    RoboticHinfError,
    design_file_content,
    load_design_case,
    robotic_hinf_design,
    seed001_designs,
    weights_from_Q,
)


@pytest.mark.parametrize("case, gamma, r", seed001.CASES)
def test_T0_equals_the_seeds_printed_matrices(case, gamma, r):
    design = robotic_hinf_design(gamma, r * np.eye(2), Q=np.eye(4))
    t = seed001.PRINTED_T0_DIAGONAL[case]
    printed = np.array([[t, 0, t, 0], [0, t, 0, t], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(design.T0, printed, atol=1e-4)
    np.testing.assert_array_equal(design.K, np.eye(2))  # "according to (54), we get K = I"
    assert design.residual < 1e-9


def test_eq43_holds_for_general_weights():
    """A non-diagonal R and Q with Q1'Q2 - Q12 symmetric: eq. 43 written out independently."""
    rng = np.random.default_rng(4)
    A = rng.normal(size=(3, 3))
    R = A @ A.T + 0.5 * np.eye(3)
    Q1 = np.triu(rng.normal(size=(3, 3))) + 3 * np.eye(3)
    Q2 = Q1 @ (np.eye(3) * 0.7)                      # Q1'Q2 symmetric
    S = rng.normal(size=(3, 3))
    Q12 = 0.1 * (S + S.T)                            # symmetric: Q1'Q2 - Q12 stays symmetric
    gamma = 3.0 * math.sqrt(np.linalg.eigvalsh(R).max())
    d = robotic_hinf_design(gamma, R, Q1=Q1, Q2=Q2, Q12=Q12)
    Q = np.block([[Q1.T @ Q1, Q12], [Q12.T, Q2.T @ Q2]])
    B = np.vstack([np.eye(3), np.zeros((3, 3))])
    X = np.linalg.inv(R) - np.eye(3) / gamma ** 2
    lhs = np.block([[np.zeros((3, 3)), d.K], [d.K, np.zeros((3, 3))]]) + Q - d.T0.T @ B @ X @ B.T @ d.T0
    assert np.abs(lhs).max() < 1e-9 and d.residual < 1e-9
    np.testing.assert_allclose(d.R1.T @ d.R1, np.linalg.inv(X), atol=1e-12)
    np.testing.assert_allclose(d.feedback_gain, -np.linalg.solve(R, d.T0[:3]), atol=1e-12)


@pytest.mark.parametrize("gamma, R, match", [
    (0.19, 0.04 * np.eye(2), r"gamma\^2 I > R"),       # γ² = 0.0361 < 0.04
    (0.1, 0.04 * np.eye(2), r"gamma\^2 I > R"),
    (-1.0, 0.04 * np.eye(2), "gamma must be > 0"),
    (1.0, np.array([[0.04, 0.1], [0.0, 0.04]]), "symmetric"),
    (1.0, -0.04 * np.eye(2), "positive definite"),
])
def test_bad_gamma_or_R_is_refused_with_the_reason(gamma, R, match):
    with pytest.raises(RoboticHinfError, match=match):
        robotic_hinf_design(gamma, R)


def test_conditions_55_and_43_are_checked():
    # Q = I, factored with Q2 = -I: Q > 0 but K = (Q1'Q2 + Q2'Q1)/2 = -I is not (eq. 55)
    with pytest.raises(RoboticHinfError, match="eq. 55"):
        robotic_hinf_design(math.inf, 0.09 * np.eye(2), Q1=np.eye(2), Q2=-np.eye(2))
    with pytest.raises(RoboticHinfError, match="residual"):  # Q1'Q2 - Q12 not symmetric
        robotic_hinf_design(math.inf, 0.09 * np.eye(2), Q1=np.eye(2), Q2=np.eye(2),
                            Q12=np.array([[0.0, 0.3], [-0.3, 0.0]]))


def test_Q_factors_reproduce_Q():
    Q = np.diag([1.0, 2.0, 3.0, 4.0])
    Q1, Q2, Q12 = weights_from_Q(Q)
    np.testing.assert_allclose(np.block([[Q1.T @ Q1, Q12], [Q12.T, Q2.T @ Q2]]), Q)


def test_the_design_file_round_trips_and_refuses_tampering(tmp_path):
    path = tmp_path / "design.json"
    content = design_file_content(seed001_designs())
    path.write_text(json.dumps(content))
    for case, gamma, r in seed001.CASES:
        np.testing.assert_array_equal(load_design_case(path, case).T0,
                                      robotic_hinf_design(gamma, r * np.eye(2), Q=np.eye(4)).T0)
    assert content["cases"]["case1"]["gamma"] is None  # inf as null
    content["cases"]["case2"]["T0"][0][0] = 0.25
    path.write_text(json.dumps(content))
    with pytest.raises(RoboticHinfError, match="not the design"):
        load_design_case(path, "case2")
    with pytest.raises(RoboticHinfError, match="no case"):
        load_design_case(path, "case9")
    (tmp_path / "other.json").write_text(json.dumps({"format": "uarm_control-design", "phases": {}}))
    with pytest.raises(RoboticHinfError, match="not a seed-001 design file"):
        load_design_case(tmp_path / "other.json", "case1")


def test_design_seed_001_writes_the_cases(tmp_path):
    from uarm_control.cli.design import main as design

    path = tmp_path / "d.json"
    assert design(["--seed", "001", "--json", str(path), "-q"]) == 0
    data = json.loads(path.read_text())
    assert data["seed"] == "001" and data["method"] == "chen_hinf"
    assert set(data["cases"]) == {"case1", "case2", "case3", "case4", "johansson"}
    for case, gamma, r in seed001.CASES:
        entry = data["cases"][case]
        assert entry["R"] == (r * np.eye(2)).tolist() and entry["Q"] == np.eye(4).tolist()
        assert entry["residual_eq43"] < 1e-9 and entry["K"] == np.eye(2).tolist()
        assert (entry["gamma"] is None) == math.isinf(gamma)
