"""A lockstep result never depends on the machine (issue 19): the same runs quiet and beside six
busy-loop processes that the test starts and stops itself (2 cores here: a load of 6–8).

Nothing here is timed: under load the runs only take longer (a lockstep step through four
processes costs ≈ 40 ms beside six busy loops here, against ≈ 1 ms quiet), so the suite runs the
seed's experiment on a schedule compressed to 1 s of plant time — the same phases 1 → 2 → 3,
brake switches, disturbance and laws. The full 5-s runs under load are measured by hand (the
note of issue 19: bit for bit, 190–200 s each). Wall times are printed (``-s``).
"""
from __future__ import annotations

import math
import shutil
import time
from pathlib import Path

import numpy as np
from conftest import busy_processes

from uarm_control.contract import LOCKSTEP, Phase
from uarm_control.experiment import run_without_ros
from uarm_control.harness.config import config_dir, experiment_parameters
from uarm_control.harness.processes import run_in_processes
from uarm_control.harness.study import StudyOptions, prepare_output, run_study
from uarm_control.scoring import load_run

#: The seed's schedule (T1 0.5 s, switch 2.0 s, phase 2 to 4.0 s, T_f 5 s) compressed to 1 s.
SHORT_SCHEDULE = {"phase1_duration": 0.2, "switch_time": 0.4, "phase2_end": 0.8, "final_time": 1.0}


def short_config(folder: Path) -> Path:
    """The shipped params files with the controller's schedule compressed (SHORT_SCHEDULE)."""
    folder.mkdir()
    for path in config_dir().glob("*.yaml"):
        shutil.copy(path, folder / path.name)
    text = (folder / "controller.yaml").read_text()
    for name, value in SHORT_SCHEDULE.items():
        lines = [line for line in text.splitlines() if line.strip().startswith(f"{name}:")]
        assert len(lines) == 1, name
        text = text.replace(lines[0], f"    {name}: {value}")
    (folder / "controller.yaml").write_text(text)
    disturbance = (folder / "disturbance.yaml").read_text()  # acting in phase 1, as in the seed
    line = next(line for line in disturbance.splitlines() if line.strip().startswith("active_until:"))
    (folder / "disturbance.yaml").write_text(
        disturbance.replace(line, f"    active_until: {SHORT_SCHEDULE['switch_time']}"))
    return folder


def test_a_lockstep_run_of_separate_processes_under_load_is_the_ros_free_run_bit_for_bit(
        tmp_path, domain_id, design_file):
    """Plant, disturbance, controller and recorder as four processes in lockstep on the clean rig
    (config/plant.yaml), H∞ under τd1, beside six busy processes: phases 1 → 2 → 3 and every
    recorded state equal to the ROS-free experiment's (which equals the quiet run of the nodes)."""
    law, profile = "hinf", "td1"
    config = short_config(tmp_path / "config")
    bag = tmp_path / "bag"
    with busy_processes(6) as busy:
        t0 = time.monotonic()
        outcome = run_in_processes(law, profile, design_file, bag, domain_id=domain_id, mode=LOCKSTEP,
                                   config=config)
        wall = time.monotonic() - t0
    print(f"\n{law}/{profile}: separate processes, lockstep, {len(busy)} busy processes: {wall:.1f} s wall "
          f"for {outcome['plant_time_s']:.3f} s of plant time")
    run = load_run(bag, need_phase=True)
    assert [p for _, p in run.phases if p in (1, 2, 3)][:1] == [Phase.PHASE1]
    assert {p for _, p in run.phases} >= {Phase.PHASE1, Phase.PHASE2, Phase.DONE} and run.complete
    reference = run_without_ros(experiment_parameters(law, profile, str(design_file), config, rig="default"))
    assert run.stamps_ns.tolist() == [round(t * 1e9) for t in reference.time]
    assert np.array_equal(run.position, reference.position)  # bit for bit
    assert np.array_equal(run.effort, reference.effort)


def test_the_in_process_study_under_load_gives_the_quiet_studys_scores(tmp_path, design_file):
    """The four-run study (ct, hinf × none, td1) on its default rig, two runs at a time: quiet, then
    beside six busy processes; every E_τ and L2 identical."""
    config = short_config(tmp_path / "config")
    scores = {}
    walls = {}
    for label, count in (("quiet", 0), ("loaded", 6)):
        options = StudyOptions(output=tmp_path / label, design_file=str(design_file), laws=("ct", "hinf"),
                               disturbances=("none", "td1"), figures=False, jobs=2, config=config)
        prepare_output(options.output, False)
        with busy_processes(count):
            t0 = time.monotonic()
            result = run_study(options, log=lambda message: None)
            walls[label] = time.monotonic() - t0
        assert not result.incomplete, result.incomplete
        scores[label] = {(s.controller, s.disturbance): (s.E_tau, s.L2_deg, s.T_f) for s in result.scores}
    print(f"\nstudy of 4 runs: quiet {walls['quiet']:.1f} s, beside 6 busy processes {walls['loaded']:.1f} s")
    assert len(scores["quiet"]) == 4 and scores["loaded"] == scores["quiet"]
    assert all(math.isclose(t_f, SHORT_SCHEDULE["final_time"]) for _, _, t_f in scores["quiet"].values())
