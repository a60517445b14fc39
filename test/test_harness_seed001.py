"""``study --seed 001``: the Chen–Lee–Feng cases through the nodes in lockstep, recorded and scored."""
from __future__ import annotations

import json

import numpy as np
import pytest

from uarm_control import seed001
from uarm_control.cli.study import main as study
from uarm_control.experiment import run_without_ros
from uarm_control.harness.seed001 import UARM_CASE, seed001_runs
from uarm_control.scoring import load_run

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker.
pytestmark = pytest.mark.xdist_group("seed001")

CASES = [case for case, _, _ in seed001.CASES]


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("seed001") / "study"
    assert study(["--seed", "001", "--output", str(out), "--no-progress"]) == 0
    return out, json.loads((out / "results.json").read_text())


def test_every_run_is_recorded_with_the_contracts_record(results):
    out, data = results
    keys = {"case", "model", "gamma", "R", "bag", "rms_error_rad", "max_abs_error_rad", "peak_torque", "E_tau",
            "rms_error_steady_rad"}
    assert [r["case"] for r in data["runs"]] == CASES + [seed001.JOHANSSON_REFERENCE_CASE, UARM_CASE]
    for record in data["runs"]:
        assert keys <= set(record) and (out / "bags" / record["case"] / "metadata.yaml").exists()
    design = json.loads((out / "design.json").read_text())
    for case in CASES:
        assert design["cases"][case]["T0"][0][0] == pytest.approx(seed001.PRINTED_T0_DIAGONAL[case], abs=1e-4)
    assert len(list((out / "figures").glob("*.png"))) == 9


def test_the_scores_are_those_of_the_bags(results):
    """rms and max error, peak torque and E_τ recomputed from each bag by hand."""
    _, data = results
    for record in data["runs"]:
        run = load_run(record["bag"])
        e, dt = (run.reference - run.position)[1:], np.diff(run.stamps_ns) * 1e-9
        n = e.shape[1]
        assert record["rms_error_rad"] == pytest.approx(np.sqrt(np.sum((e ** 2).sum(1) * dt) / (n * dt.sum())),
                                                        rel=1e-12)
        assert record["max_abs_error_rad"] == pytest.approx(np.abs(e).max(), rel=1e-12)
        assert record["peak_torque"] == pytest.approx(np.abs(run.effort[1:]).max(), rel=1e-12)
        assert record["E_tau"] == pytest.approx(np.sum(np.abs(run.effort[1:]).sum(1) * dt), rel=1e-12)
        assert record["T_f"] == pytest.approx(10.0 if record["model"] == "chen2link" else 5.0)
        if record["model"] == "chen2link":          # the steady window, 5–10 s: samples from 5 s on
            t = (run.stamps_ns - run.stamps_ns[0]) * 1e-9
            k = np.nonzero(t >= seed001.STEADY_WINDOW[0] - 1e-9)[0]
            es, ws = (run.reference - run.position)[k], (np.diff(run.stamps_ns) * 1e-9)[k - 1]
            steady = np.sqrt(np.sum((es ** 2).sum(1) * ws) / (n * ws.sum()))
            assert record["rms_error_steady_rad"] == pytest.approx(steady, rel=1e-12)
            assert record["steady_rms_error_rad"] == record["rms_error_steady_rad"]   # the earlier name
        else:
            assert record["rms_error_steady_rad"] is None


def test_a_smaller_gamma_gives_a_smaller_error_as_the_seed_claims(results):
    _, data = results
    by_case = {r["case"]: r for r in data["runs"]}
    rms = [by_case[c]["rms_error_rad"] for c in CASES]
    steady = [by_case[c]["rms_error_steady_rad"] for c in CASES]
    assert rms == sorted(rms, reverse=True) and steady == sorted(steady, reverse=True), (rms, steady)
    torque = [by_case[c]["peak_torque"] for c in CASES]
    assert torque == sorted(torque)  # … at a higher torque


def test_the_uarm_in_configuration_AAA_reaches_its_targets(results):
    _, data = results
    uarm = next(r for r in data["runs"] if r["case"] == UARM_CASE)
    assert max(abs(x) for x in uarm["final_error_deg"]) < 0.2, uarm["final_error_deg"]
    assert uarm["peak_torque"] < 2.0  # inside the motors' limit
    # what is left is stiction's dead band: every joint at rest, held with less than its static
    # level (config/plant.yaml: 0.002 N·m) although the law still pushes toward the target
    run = load_run(uarm["bag"])
    assert np.all(run.position[-200:] == run.position[-1]) and np.all(np.abs(run.effort[-1]) < 0.002), run.effort[-1]
    assert np.all(np.abs(run.effort[-1]) > 0.0)


def test_the_nodes_compute_what_the_ros_free_experiment_computes(results, tmp_path):
    out, data = results
    run = next(r for r in seed001_runs(out, out / "design.json") if r.case == "case2")
    bare = run_without_ros(run.parameters)
    recorded = load_run(out / "bags" / "case2")
    assert np.array_equal(recorded.position, bare.position) and np.array_equal(recorded.effort, bare.effort)
