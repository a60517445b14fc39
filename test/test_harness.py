"""The harness: ROS domains, the shipped config, node processes, the study's helpers."""
from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uarm_control.contract import (
    CONTROLLER_NODE,
    DISTURBANCE_NODE,
    EXECUTABLES,
    PLANT_NODE,
)
from uarm_control.harness.config import (
    NODE_FILES,
    config_dir,
    experiment_parameters,
    node_parameters,
)
from uarm_control.harness.domain import (
    LOCK_DIR,
    claim_domain,
    private_domain,
    release_domain,
)
from uarm_control.harness.processes import NodeProcesses
from uarm_control.harness.study import MARKER, STARTED_MARKER, prepare_output


def test_a_claimed_domain_is_nobody_elses_until_released():
    with private_domain() as first, private_domain() as second:
        assert first != second
        # another process sees the lock: it cannot take the same domain
        code = ("import fcntl, os, sys; fd = os.open(sys.argv[1], os.O_RDWR)\n"
                "try:\n    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)\nexcept BlockingIOError:\n    sys.exit(3)")
        held = subprocess.run([sys.executable, "-c", code, str(LOCK_DIR / f"{first}.lock")])
        assert held.returncode == 3
    fd = os.open(LOCK_DIR / f"{first}.lock", os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # released: free again
    finally:
        os.close(fd)
    domain, lock = claim_domain()
    release_domain(lock)
    assert 1 <= domain < 200


def test_the_shipped_config_is_found_and_read():
    directory = config_dir()
    assert all((directory / name).is_file() for name in NODE_FILES.values())
    assert node_parameters(PLANT_NODE)["brakes_engaged"] == "joint3"
    assert node_parameters(CONTROLLER_NODE)["final_time"] == 5.0
    assert node_parameters(DISTURBANCE_NODE)["joint"] == "joint1"


def test_a_params_file_without_the_nodes_section_is_refused(tmp_path):
    (tmp_path / NODE_FILES[PLANT_NODE]).write_text("other_node:\n  ros__parameters: {}\n")
    with pytest.raises(ValueError, match="no section applies to node /uarm_plant"):
        node_parameters(PLANT_NODE, tmp_path)


def test_experiment_parameters_give_ct_no_design_file():
    ct = experiment_parameters("ct", "td2", "design.json")
    mu = experiment_parameters("mu", "none", "design.json")
    assert ct.controller["design_file"] == "" and ct.disturbance["profile"] == "td2"
    assert mu.controller["design_file"] == "design.json" and mu.controller["law"] == "mu"
    assert mu.plant == node_parameters(PLANT_NODE)


def test_node_processes_log_to_files_and_stop_cleanly(tmp_path, domain_id):
    with NodeProcesses(domain_id, logs=tmp_path / "logs") as nodes:
        plant = nodes.start(EXECUTABLES[PLANT_NODE], "-p", "mode:=lockstep")
        deadline = time.monotonic() + 30
        while "rig, configuration" not in (tmp_path / "logs" / "plant_sim.log").read_text():
            nodes.check_alive("the plant's first log line")
            assert time.monotonic() < deadline, "plant_sim wrote no start-up line"
            time.sleep(0.1)
    assert nodes.exit_codes == {"plant_sim": 0} and plant.returncode == 0
    assert nodes._files == []  # closed


def test_a_node_that_dies_is_named(tmp_path, domain_id):
    with NodeProcesses(domain_id, logs=tmp_path) as nodes:
        nodes.start(EXECUTABLES[PLANT_NODE], "-p", "mode:=sideways")
        deadline = time.monotonic() + 30
        with pytest.raises(RuntimeError, match=r"plant_sim exited with [^0].*plant_sim\.log"):
            while time.monotonic() < deadline:
                nodes.check_alive("nothing")
                time.sleep(0.1)
    assert "mode must be one of" in (tmp_path / "plant_sim.log").read_text()


def test_a_study_replaces_only_its_own_output(tmp_path):
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "keep.txt").write_text("mine")
    with pytest.raises(FileExistsError, match="not a previous study"):
        prepare_output(foreign, overwrite=False)
    previous = tmp_path / "previous"
    (previous / "bags" / "h2_none").mkdir(parents=True)
    (previous / MARKER).write_text("{}")
    (previous / "report.md").write_text("old")
    (previous / "notes.txt").write_text("mine")
    prepare_output(previous, overwrite=False)
    assert sorted(p.name for p in previous.iterdir()) == [STARTED_MARKER, "bags", "notes.txt"]
    assert not any((previous / "bags").iterdir())
    prepare_output(foreign, overwrite=True)  # --overwrite: the study's files go, the user's stay
    assert sorted(p.name for p in foreign.iterdir()) == [STARTED_MARKER, "bags", "keep.txt"]


def test_a_study_marks_its_folder_first_so_a_failed_one_is_replaced_by_the_next(tmp_path):
    """issue 19: a study that died before writing results.json left a folder the next one refused."""
    out = prepare_output(tmp_path / "study", overwrite=False)
    assert (out / STARTED_MARKER).is_file() and not (out / MARKER).exists()
    (out / "bags" / "ct_td1").mkdir()  # what a killed study leaves: bags, no results
    (out / "design.json").write_text("{}")
    prepare_output(out, overwrite=False)  # accepted and emptied, no --overwrite needed
    assert sorted(p.name for p in out.iterdir()) == [STARTED_MARKER, "bags"] and not any((out / "bags").iterdir())
    with pytest.raises(OSError, match="cannot|not a folder|Permission|No such"):
        prepare_output(Path("/proc/uarm_study"), overwrite=False)


class _FakeNode:
    """What ``_settle`` asks of a node: its name, and for the core nodes the marks they published."""

    def __init__(self, name: str, last_marks: dict | None = None) -> None:
        self.name, self.last_marks = name, dict(last_marks or {})

    def get_name(self) -> str:
        return self.name


class _FakeRecorder(_FakeNode):
    """A recorder whose messages arrive one per spin from a queue (a slow delivery)."""

    def __init__(self, arrivals: list[tuple[str, int]], recorded: set[str],
                 republished: tuple[str, int] | None = None) -> None:
        super().__init__("uarm_recorder")
        self.arrivals, self.recorded, self.latest, self.received = list(arrivals), recorded, {}, 0
        self.republished = republished  # once the arrivals are taken: the plant re-publishing its last state

    def take_one(self) -> None:
        if self.arrivals or self.republished:
            topic, mark = self.arrivals.pop(0) if self.arrivals else self.republished
            self.latest[topic] = mark
            self.received += 1


class _FakeExecutor:
    def __init__(self, recorder: _FakeRecorder) -> None:
        self.recorder, self.spins = recorder, 0

    def spin_once(self, timeout_sec: float) -> None:
        self.spins += 1
        self.recorder.take_one()


def test_a_run_ends_once_the_recorder_has_the_last_message_of_every_topic_it_records_however_late():
    """``run_experiment``'s end: not a wait of some length but a condition on what arrived — the plant's
    last state, the controller's last reference and phase, the last disturbance answer (a topic the
    recorder does not record is not waited for); a recorder that stops taking anything while one is
    missing is a hang, named."""
    from uarm_control.harness.inprocess import _settle
    core = [_FakeNode("uarm_plant", {"/joint_states": 5_000_000_000, "/clock": 5_000_000_000}),
            _FakeNode("uarm_disturbance", {"/uarm/disturbance": 4_999_000_000}),
            _FakeNode("uarm_controller", {"/uarm/controller/phase": 3, "/uarm/controller/reference": 5_000_000_000})]
    late = [("/joint_states", k * 1_000_000) for k in range(4990, 5001)] + [
        ("/uarm/disturbance", 4_999_000_000), ("/uarm/controller/reference", 5_000_000_000),
        ("/uarm/controller/phase", 3)]
    recorder = _FakeRecorder(late, {"/joint_states", "/uarm/disturbance", "/uarm/controller/reference",
                                    "/uarm/controller/phase"})
    executor = _FakeExecutor(recorder)
    _settle(executor, core, [recorder], stall_timeout=60.0)
    assert not recorder.arrivals and executor.spins == len(late)  # every message taken, and no spin more
    lost = _FakeRecorder(late[:-1], recorder.recorded)  # the final phase never arrives
    with pytest.raises(RuntimeError, match="/uarm/controller/phase"):
        _settle(_FakeExecutor(lost), core, [lost], stall_timeout=0.05)
    # ... while the re-published last state keeps arriving: still a hang (messages come, nothing missing does)
    lost = _FakeRecorder(late[:-1], recorder.recorded, republished=("/joint_states", 5_000_000_000))
    with pytest.raises(RuntimeError, match="/uarm/controller/phase"):
        _settle(_FakeExecutor(lost), core, [lost], stall_timeout=0.05)
