"""The sweep: the perturbation model, one run, the results file, and small sweeps on a LocalCluster,
on a scheduler with two workers started as separate processes, killed and resumed."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pytest

from uarm_control.campaign.perturbation import (
    NOISE_SEED,
    PERTURBATIONS,
    perturbed_plant,
    sample_parameters,
)
from uarm_control.campaign.records import RUN_FIELDS, load_results, run_key, save_results
from uarm_control.campaign.sweep import SweepOptions, nominal_nodes, run_sweep, sweep_run
from uarm_control.campaign.task import SweepRun, judge, run_sweep_task
from uarm_control.harness.selfcheck import DIRECT, SelfCheckError, checked_keys
from uarm_control.harness.selfcheck import NODES as THROUGH_NODES
from uarm_control.scoring import load_run, score_run
from uarm_control.scoring.bagdata import experiment_window
from uarm_control.sim.parameters import rig_from

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker.
pytestmark = pytest.mark.xdist_group("campaign_sweep")

NODES = nominal_nodes("calibrated")
NOMINAL = NODES[0]


# -- the perturbation model -------------------------------------------------------------------------------
def test_a_sample_depends_on_seed_and_index_only():
    forward = [sample_parameters(7, i, NOMINAL) for i in range(5)]
    backward = [sample_parameters(7, i, NOMINAL) for i in reversed(range(5))][::-1]
    assert forward == backward
    assert sample_parameters(7, 2, NOMINAL) != sample_parameters(7, 3, NOMINAL)
    assert sample_parameters(7, 2, NOMINAL) != sample_parameters(8, 2, NOMINAL)
    # a parameter's draw does not depend on the others: dropping one leaves the rest as they were
    fewer = sample_parameters(7, 2, NOMINAL, [p for p in PERTURBATIONS if p.name != "payload_mass"])
    assert {k: v for k, v in sample_parameters(7, 2, NOMINAL).items() if k != "payload_mass"} == fewer


def test_every_draw_is_in_its_range_and_the_ranges_are_covered():
    draws = [sample_parameters(1, i, NOMINAL) for i in range(400)]
    for p in PERTURBATIONS:
        values = np.array([d[p.name] for d in draws], dtype=float)
        if p.kind == "periods":
            assert set(np.unique(values)) == set(range(int(p.low), int(p.high) + 1))
            continue
        base = (np.array([d[p.of] for d in draws], dtype=float) if p.kind == "ratio_to"
                else np.asarray(NOMINAL[p.name], dtype=float))
        factor = values / base
        assert factor.min() >= p.low and factor.max() <= p.high, p.name
        # 400 uniform draws reach within 2 % of the range's ends (fails with probability < 1e-3)
        span = (math.log(p.high) - math.log(p.low)) if p.kind == "log_factor" else (p.high - p.low)
        low = (np.log(factor).min() - math.log(p.low)) if p.kind == "log_factor" else factor.min() - p.low
        assert low < 0.02 * span, p.name
    payload = np.array([d["payload_mass"] for d in draws]) / NOMINAL["payload_mass"]
    assert abs(payload.mean() - 1.0) < 3 * 0.6 / math.sqrt(12 * 400)  # U[0.7, 1.3]: sd 0.6/sqrt(12)
    assert len({d[NOISE_SEED] for d in draws}) == 400


def test_a_perturbed_rig_builds_and_differs_from_the_nominal_one():
    params = sample_parameters(3, 0, NOMINAL)
    true_rig, nominal_rig = rig_from(perturbed_plant(NOMINAL, params)), rig_from(NOMINAL)
    q = np.array([0.3, -0.2, 0.5])
    assert not np.allclose(true_rig.model.mass_matrix(q), nominal_rig.model.mass_matrix(q))
    assert list(true_rig.config.torque_limit) == params["torque_limit"]
    with pytest.raises(KeyError, match="does not have"):
        perturbed_plant(NOMINAL, {"link_mass": 1.0})


# -- judging one run ---------------------------------------------------------------------------------------
def test_failures_are_judged_by_the_issue_rules():
    effort = np.array([[0.5, 0.0, -1.9], [2.0, 0.0, 1.0]])
    limits, active = [2.0, 2.0, 2.0], [True, False, True]
    assert judge([0.5, -1.0, 0.5], effort[:1], limits, active, "") == []  # exactly 0.5 / 1.0 / 0.5 deg: not missed
    assert judge([0.0, 1.01, 0.0], effort[:1], limits, active, "") == ["target: joint 2 off by +1.010 deg"]
    reasons = judge([0.51, 0.0, 0.0], effort, limits, active, "")
    assert [r.split(":")[0] for r in reasons] == ["target", "torque_limit"]
    assert "joint 1 in 1 samples" in reasons[1]
    passive_at_limit = np.array([[0.0, 2.0, 0.0]])
    assert judge([0.0] * 3, passive_at_limit, limits, active, "") == []            # a passive joint has no motor
    assert judge([0.0] * 3, None, limits, active, "plant stopped")[0] == "fault: plant stopped"


# -- the results file --------------------------------------------------------------------------------------
def test_results_are_written_whole_or_not_at_all(tmp_path):
    path = tmp_path / "results.json"
    record = {field: None for field in RUN_FIELDS} | {"sample": 1, "law": "ct", "disturbance": "none"}
    save_results(path, {"identity": {"seed": 1}}, [record])
    before = path.read_text()
    with pytest.raises(ValueError):
        save_results(path, {"identity": {"seed": 1}}, [record | {"E_tau": float("nan")}])
    assert path.read_text() == before and load_results(path) == ({"identity": {"seed": 1}}, [record])
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]  # no temporary left behind
    (tmp_path / "other.json").write_text('{"runs": 3}')
    with pytest.raises(ValueError, match="not a sweep"):
        load_results(tmp_path / "other.json")


# -- one run -----------------------------------------------------------------------------------------------
def _run(sample: int, law: str, disturbance: str, seed: int = 5, bag: str = "", through: str = DIRECT,
         check: bool = False) -> SweepRun:
    return sweep_run(seed, sample, law, disturbance, NODES, bag=bag, through=through, check=check)


def _scores(record: dict) -> tuple:
    return tuple(record[k] for k in ("E_tau", "L2_deg", "L2_sq_deg", "final_error_deg", "failed", "failure"))


def test_the_same_sample_gives_the_same_scores_by_either_path_and_its_bag_is_kept(tmp_path):
    first = run_sweep_task(_run(0, "ct", "td1", bag=str(tmp_path / "bag")))  # direct, and recorded through the nodes
    second = run_sweep_task(_run(0, "ct", "td1"))
    through = run_sweep_task(_run(0, "ct", "td1", through=THROUGH_NODES))
    assert _scores(first) == _scores(second) == _scores(through)
    assert (first["through"], first["checked"], second["checked"]) == (DIRECT, True, False)
    assert (through["through"], through["checked"]) == (THROUGH_NODES, False) and second["domain"] is None
    assert set(RUN_FIELDS) <= set(first)
    data = load_run(tmp_path / "bag", need_phase=True)
    assert score_run(experiment_window(data)).E_tau == first["E_tau"]
    assert data.controller == "ct" and data.disturbance == "td1"
    # the true rig of the sample ran: its torque limit bounds the recorded effort of joint 1
    assert np.abs(data.effort[:, 0]).max() <= first["params"]["torque_limit"][0] + 1e-12
    other = run_sweep_task(_run(1, "ct", "td1"))
    assert _scores(other) != _scores(first)


def _run_in_child(run: SweepRun) -> dict:
    return run_sweep_task(run)


def test_concurrent_runs_never_see_each_others_topics():
    """Two runs at the same time in two processes, each on its own domain: each gives exactly what it
    gives alone. A message of the other run (a state, a command, a disturbance) would change its
    lockstep exchange and so its scores; each bag also holds one plant's states only."""
    runs = [_run(2, "ct", "none", through=THROUGH_NODES), _run(3, "ct", "td2", through=THROUGH_NODES)]
    alone = [_scores(run_sweep_task(run)) for run in runs]
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        together = list(pool.map(_run_in_child, runs))
    assert [_scores(r) for r in together] == alone
    assert together[0]["domain"] != together[1]["domain"]


# -- the direct path's self-check ---------------------------------------------------------------------------
def test_the_checked_runs_are_seeded_one_in_n_and_at_least_one_per_law():
    keys = [(s, law, d) for s in range(400) for law in ("ct", "h2", "mu") for d in ("none", "td1")]
    chosen = checked_keys(keys, 20, seed=4, law=lambda k: k[1])
    assert chosen == checked_keys(list(reversed(keys)), 20, seed=4, law=lambda k: k[1])  # the keys alone decide
    assert chosen != checked_keys(keys, 20, seed=5, law=lambda k: k[1])
    # binomial(2400, 1/20): mean 120, sd 10.7; +3 for the per-law picks
    assert 120 - 4 * 10.7 < len(chosen) < 123 + 4 * 10.7
    few = [(0, "ct", "none"), (0, "mu", "none"), (1, "mu", "none")]
    assert {k[1] for k in checked_keys(few, 20, seed=4, law=lambda k: k[1])} == {"ct", "mu"}
    assert checked_keys(few, 1, seed=4, law=lambda k: k[1]) == set(few)
    with pytest.raises(ValueError, match="every >= 1"):
        checked_keys(few, 0, seed=4, law=lambda k: k[1])


def test_a_direct_run_that_differs_from_the_nodes_by_one_ulp_stops_the_check(monkeypatch):
    import uarm_control.campaign.task as task

    real = task.run_without_ros

    def off_by_one_ulp(parameters, **kwargs):
        run = real(parameters, **kwargs)
        run.effort[2500, 0] = np.nextafter(run.effort[2500, 0], np.inf)
        return run
    monkeypatch.setattr(task, "run_without_ros", off_by_one_ulp)
    assert run_sweep_task(_run(0, "ct", "none"))["checked"] is False  # unchecked: nothing to compare with
    with pytest.raises(SelfCheckError, match=r"effort differs first at t = 2\.500 s"):
        run_sweep_task(_run(0, "ct", "none", check=True))


class _FakeCluster:
    """What the sweep asks of a cluster it runs nothing on; counts its closes."""

    workers, dashboard = 1, ""

    def __init__(self) -> None:
        self.closed = 0

    def close(self) -> None:
        self.closed += 1


def test_a_failed_self_check_stops_the_sweep_and_keeps_what_finished(tmp_path, monkeypatch, design_file):
    """The cluster is replaced by one that returns a real record, then a run whose check failed."""
    import uarm_control.campaign.execution as execution

    def run_on_cluster(cluster, tasks, design_text, needs_design):
        yield run_sweep_task(tasks[0], design_text)
        yield execution.RunError(tasks[1], SelfCheckError("sample 0 ct/none: effort differs"))
        pytest.fail("the sweep went on after a failed self-check")
    monkeypatch.setattr(execution, "open_cluster", lambda *args: _FakeCluster())
    monkeypatch.setattr(execution, "run_on_cluster", run_on_cluster)
    options = SweepOptions(output=tmp_path, samples=3, laws=("ct",), disturbances=("none",), seed=2,
                           design_file=str(design_file), progress=False, report=False)
    with pytest.raises(SelfCheckError, match="self-check failed, sweep stopped: sample 0 ct/none: effort differs"):
        run_sweep(options, log=lambda m: None)
    assert [run_key(r) for r in load_results(tmp_path / "results.json")[1]] == [(0, "ct", "none")]


def test_a_cluster_started_early_is_closed_when_preparing_the_runs_fails(tmp_path, monkeypatch, design_file):
    """With the design given the cluster starts while the runs are prepared: an error there must not
    leave it running (the sweep's workers would outlive the command)."""
    import uarm_control.campaign.execution as execution
    import uarm_control.campaign.sweep as sweep
    cluster = _FakeCluster()

    def broken_run(*args, **kwargs):
        raise ValueError("a sample that makes no run")
    monkeypatch.setattr(execution, "open_cluster", lambda *args: cluster)
    monkeypatch.setattr(sweep, "sweep_run", broken_run)
    options = SweepOptions(output=tmp_path, samples=1, laws=("ct",), disturbances=("none",), seed=2,
                           design_file=str(design_file), progress=False, report=False)
    with pytest.raises(ValueError, match="makes no run"):
        run_sweep(options, log=lambda m: None)
    assert cluster.closed == 1


# -- sweeps ------------------------------------------------------------------------------------------------
def _small(tmp_path: Path, design_file: Path, **kwargs) -> SweepOptions:
    return SweepOptions(output=tmp_path, samples=3, laws=("ct", "hinf"), disturbances=("td1",), seed=11,
                        design_file=str(design_file), progress=False, dashboard_address=":0", **kwargs)


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory, design_file):
    out = tmp_path_factory.mktemp("local_sweep")
    outcome = run_sweep(_small(out, design_file, workers=2, bags=True, through=THROUGH_NODES), log=lambda m: None)
    return out, outcome


def test_a_small_sweep_on_a_local_cluster(local_sweep, design_file):
    out, outcome = local_sweep
    header, runs = load_results(out / "results.json")
    assert outcome.ran == 6 and not outcome.errors and outcome.workers == 2
    assert sorted(run_key(r) for r in runs) == [(s, law, "td1") for s in range(3) for law in ("ct", "hinf")]
    for record in runs:
        assert set(RUN_FIELDS) <= set(record)
        assert record["worker"].startswith("tcp://") and record["wall_s"] > 0 and record["through"] == THROUGH_NODES
        assert record["params"] == sample_parameters(11, record["sample"], NOMINAL)
        assert (out / "bags" / f"s{record['sample']:04d}_{record['law']}_td1").is_dir()
    assert len({r["worker"] for r in runs}) == 2  # both workers ran some
    assert (out / "report.md").is_file() and "hinf" in (out / "report.md").read_text()
    # the same run in this process gives the same scores as on the cluster
    record = next(r for r in runs if r["sample"] == 1 and r["law"] == "ct")
    alone = run_sweep_task(_run(1, "ct", "td1", seed=11, through=THROUGH_NODES))
    assert _scores(alone) == _scores(record)
    # the same command again runs nothing; another seed in the same folder is refused
    again = run_sweep(_small(out, design_file, workers=2, bags=True, through=THROUGH_NODES), log=lambda m: None)
    assert (again.ran, again.kept) == (0, 6) and load_results(out / "results.json")[1] == runs
    with pytest.raises(ValueError, match="another seed"):
        run_sweep(SweepOptions(output=out, samples=3, laws=("ct",), disturbances=("td1",), seed=12,
                               design_file=str(design_file), progress=False), log=lambda m: None)
    # and so is another rig (the nominal plant the samples perturb), with the folder left as it was
    other_rig = "default" if header["identity"]["rig"] != "default" else "calibrated"
    with pytest.raises(ValueError, match="another nominal_plant_sha256, rig"):
        run_sweep(replace(_small(out, design_file, workers=2, bags=True, through=THROUGH_NODES), rig=other_rig),
                  log=lambda m: None)
    assert load_results(out / "results.json")[1] == runs


def _dask(*args: str, log: Path) -> subprocess.Popen:
    return subprocess.Popen([str(Path(sys.executable).with_name("dask")), *args], stdout=log.open("w"),
                            stderr=subprocess.STDOUT, start_new_session=True)


def test_the_same_sweep_on_a_scheduler_and_two_worker_processes(tmp_path, local_sweep, design_file):
    scheduler_file = tmp_path / "scheduler.json"
    processes = [_dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address", ":0",
                       "--scheduler-file", str(scheduler_file), log=tmp_path / "scheduler.log")]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        env_workers = [_dask("worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                             log=tmp_path / f"worker{i}.log") for i in range(2)]
        processes += env_workers
        from distributed import Client
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
            worker_addresses = set(client.scheduler_info(n_workers=-1)["workers"])
        out = tmp_path / "sweep"
        outcome = run_sweep(_small(out, design_file, scheduler=address), log=lambda m: None)  # direct
        assert outcome.ran == 6 and not outcome.errors and outcome.workers == 2
        runs = load_results(out / "results.json")[1]
        assert {r["worker"] for r in runs} <= worker_addresses
        # the direct path on another cluster gives the scores of the local sweep through the nodes
        local = {run_key(r): _scores(r) for r in load_results(local_sweep[0] / "results.json")[1]}
        assert {run_key(r): _scores(r) for r in runs} == local
        assert {r["through"] for r in runs} == {DIRECT}
        checked = {r["law"] for r in runs if r["checked"]}
        assert checked == {"ct", "hinf"}  # at least one run of each law went through the nodes too
    finally:
        for process in reversed(processes):
            os.killpg(process.pid, signal.SIGTERM)
        for process in processes:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)


def test_a_killed_sweep_resumes_without_running_finished_runs_again(tmp_path):
    out = tmp_path / "sweep"
    samples = 24  # direct runs (a third of a second each), so that the kill finds some done and some not
    command = [sys.executable, "-m", "uarm_control.cli.sweep", "--samples", str(samples), "--laws", "ct",
               "--disturbances", "none", "--seed", "3", "--workers", "1", "--output", str(out),
               "--no-progress", "--no-report", "--dashboard-address", ":0"]
    first = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    results = out / "results.json"
    deadline = time.monotonic() + 180
    try:
        while time.monotonic() < deadline:
            if results.is_file() and 1 <= len(load_results(results)[1]) < samples:
                break
            assert first.poll() is None, first.stdout.read().decode()
            time.sleep(0.05)
        else:
            pytest.fail("no run finished in time")
    finally:
        os.killpg(first.pid, signal.SIGKILL)  # the client, its cluster and its workers, at once
        first.wait()
    time.sleep(1.0)
    before = load_results(results)[1]
    assert 1 <= len(before) < samples
    second = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stdout + second.stderr
    assert f"{len(before)} already done, {samples - len(before)} to run" in second.stdout
    header, after = load_results(results)
    assert sorted(run_key(r) for r in after) == [(s, "ct", "none") for s in range(samples)]
    kept = {run_key(r): r for r in after}
    assert all(kept[run_key(r)] == r for r in before)  # untouched, not run again
    assert header["invocations"][-1]["ran"] == samples - len(before)


def _profiler_enabled() -> bool:
    import dask
    return bool(dask.config.get("distributed.worker.profile.enabled"))


def test_the_local_workers_run_without_the_statistical_profiler():
    """Its history (1 000 one-second cycles of samples) grew a worker by ≈ 0.16 MB a run through the
    nodes (issue 24's flat-memory target: ≤ 10 MB over 1 000 runs); off unless the user's environment
    turns it on."""
    from uarm_control.campaign.execution import PROFILER_VARIABLE, open_cluster
    cluster = open_cluster(workers=1, dashboard_address=":0")
    try:
        enabled = cluster.client.run(_profiler_enabled)
    finally:
        cluster.close()
    assert len(enabled) == 1
    assert list(enabled.values()) == [os.environ.get(PROFILER_VARIABLE, "False").lower() in ("1", "true")]
