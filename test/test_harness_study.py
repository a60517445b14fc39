"""The comparative study, reduced to one law and one disturbance (the full one is the README's main job)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from uarm_control.cli.study import main as study
from uarm_control.experiment import run_loop
from uarm_control.laws import ApaProgram, load_law, tau_d1
from uarm_control.models import build_model
from uarm_control.scoring import load_run, score_run
from uarm_control.sim.config import RigConfig
from uarm_control.sim.rig import RigSimulator


def test_reduced_study_records_scores_and_reports(tmp_path, design_file, capsys):
    out = tmp_path / "study"
    assert study(["--output", str(out), "--design-file", str(design_file), "--laws", "hinf",
                  "--disturbances", "td1", "--no-progress", "--rig", "default"]) == 0
    printed = capsys.readouterr().out
    assert "Table 5" in printed and "Table 7" in printed and "1.43" in printed and "6.8" in printed
    results = json.loads((out / "results.json").read_text())
    assert len(results["scores"]) == 1 and len(results["runs"]) == 1 and results["study"]["rig"] == "default"
    record = results["scores"][0]
    assert record["controller"] == "hinf" and record["disturbance"] == "td1" and record["T_f"] == pytest.approx(5.0)
    assert (out / "bags" / "hinf_td1" / "metadata.yaml").exists()
    assert (out / "figures" / "hinf_td1.png").stat().st_size > 10_000
    assert (out / "figures" / "comparison.png").exists() and (out / "report.md").exists()
    # the recorded, scored numbers equal E_tau and L2 computed independently from the ROS-free loop
    law = load_law("hinf", str(design_file), 1e-3)
    sim = RigSimulator(RigConfig(), configuration="APA", brakes_engaged=["joint3"])
    bare = run_loop(sim, ApaProgram(build_model("uarm2"), law.gains, law.robust),
                   lambda t: np.array([tau_d1(t) if t < 2.0 else 0.0, 0.0, 0.0]))
    e_tau = float(np.abs(bare.effort[1:]).sum() * 1e-3)
    error = np.where(np.isnan(bare.reference), 0.0, bare.reference - bare.position)
    l2 = float(np.degrees(np.sqrt((error[1:] ** 2).sum() * 1e-3 / 5.0)))
    assert record["E_tau"] == pytest.approx(e_tau, rel=1e-9)
    assert record["L2_deg"] == pytest.approx(l2, rel=1e-9)
    # the seed's text as a check: the final error is target − last measured position of the same run
    final_error = [30.0, 20.0, 10.0] - np.degrees(bare.position[-1])
    np.testing.assert_allclose(results["runs"][0]["final_error_deg"], final_error, atol=1e-4)  # rounded
    at = bool(np.all(np.abs(final_error) <= [0.5, 1.0, 0.5]))
    row = f"| hinf/td1 | {' / '.join(f'{e:+.2f}' for e in final_error)} | {'yes' if at else 'no'} |"
    assert row in printed and row in (out / "report.md").read_text()
    assert f"{int(at)} of 1 runs at their set-points." in printed
    # the bag scores the same through the public scoring API
    assert score_run(load_run(out / "bags" / "hinf_td1")).record()["E_tau"] == pytest.approx(e_tau, rel=1e-9)


def test_study_refuses_to_overwrite_foreign_folders(tmp_path, design_file):
    (tmp_path / "keep.txt").write_text("not a study")
    with pytest.raises(SystemExit, match="not a previous study"):
        study(["--output", str(tmp_path), "--design-file", str(design_file), "--laws", "ct",
               "--disturbances", "none", "--no-progress"])
    assert (tmp_path / "keep.txt").exists()


def test_the_study_runs_on_the_rig_it_is_given(tmp_path, design_file):
    """--rig FILE: the plant is that params file's (here the clean rig with a 3-period delay)."""
    from uarm_control.harness.config import config_dir
    rig = tmp_path / "rig.yaml"
    rig.write_text((config_dir() / "plant.yaml").read_text().replace("command_delay: 0", "command_delay: 3"))
    out = tmp_path / "study"
    assert study(["--output", str(out), "--laws", "ct", "--disturbances", "none", "--no-progress",
                  "--no-figures", "--rig", str(rig), "--design-file", str(design_file)]) == 0
    effort = load_run(out / "bags" / "ct_none").effort
    clean = run_loop(RigSimulator(RigConfig(), configuration="APA", brakes_engaged=["joint3"]),
                     ApaProgram(build_model("uarm2"), load_law("ct", "", 1e-3).gains, None))
    delayed = run_loop(RigSimulator(RigConfig(command_delay=3), configuration="APA", brakes_engaged=["joint3"]),
                       ApaProgram(build_model("uarm2"), load_law("ct", "", 1e-3).gains, None))
    assert np.array_equal(effort, delayed.effort) and not np.array_equal(effort, clean.effort)
    with pytest.raises(SystemExit, match="nor a params file"):
        study(["--output", str(tmp_path / "other"), "--rig", "no_such_rig", "--no-progress"])
    assert not (tmp_path / "other").exists()


def test_the_final_errors_are_against_the_targets_of_the_studys_own_config(tmp_path, design_file):
    """--config DIR with other targets_deg: the controller drives to them, and the final error of the
    seed's set-point check is taken against them (not against the seed's 30/20/10°)."""
    import shutil

    from uarm_control.harness.config import config_dir
    config = tmp_path / "config"
    shutil.copytree(config_dir(), config)
    text = (config / "controller.yaml").read_text()
    assert "targets_deg: [30.0, 20.0, 10.0]" in text
    (config / "controller.yaml").write_text(text.replace("targets_deg: [30.0, 20.0, 10.0]",
                                                         "targets_deg: [25.0, 20.0, 5.0]"))
    out = tmp_path / "study"
    assert study(["--output", str(out), "--laws", "ct", "--disturbances", "none", "--no-progress", "--no-figures",
                  "--rig", "default", "--config", str(config), "--design-file", str(design_file)]) == 0
    final = np.degrees(load_run(out / "bags" / "ct_none").position[-1])
    error = json.loads((out / "results.json").read_text())["runs"][0]["final_error_deg"]
    np.testing.assert_allclose(error, [25.0, 20.0, 5.0] - final, atol=1e-4)  # (rounded to 1e-4 °)
    assert abs(final[0] - 25.0) < 0.5 and abs(final[2] - 5.0) < 0.5  # it went there, not to 30 and 10


def test_a_faulted_run_is_reported_at_once_in_one_line_and_the_study_says_what_failed(tmp_path, design_file,
                                                                                      capsys):
    """issue 19: a faulted run raised only after every other run had finished, its bag said
    complete, and the failed study's folder blocked the next one. Here both runs are on a rig whose
    speed limit (0.05 rad/s) stops it in phase 1 (an emergency stop engages every brake, which the
    controller sees as a brake changed by someone else); the next study, on the clean rig, completes."""
    from uarm_control.harness.config import config_dir
    rig = tmp_path / "stops.yaml"
    rig.write_text((config_dir() / "plant.yaml").read_text() + "    max_velocity: 0.05\n")
    out = tmp_path / "study"
    code = study(["--output", str(out), "--laws", "ct", "--disturbances", "none", "td1", "--no-figures",
                  "--rig", str(rig), "--design-file", str(design_file), "--jobs", "1"])
    captured = capsys.readouterr()
    assert code == 1
    lines = [line for line in captured.err.splitlines() if "DID NOT COMPLETE" in line]
    assert len(lines) == 2 and all("actuator changed" in line for line in lines), captured.err
    assert "2 of 2 runs did not complete (ct/none, ct/td1)" in captured.err
    results = json.loads((out / "results.json").read_text())
    assert [r["complete"] for r in results["runs"]] == [False, False]
    assert all(r["fault_reason"].startswith("actuator changed") for r in results["runs"])
    assert [s["complete"] for s in results["scores"]] == [False, False]
    from uarm_control.recording.metadata import read_custom_data
    assert read_custom_data(out / "bags" / "ct_td1")["run_state"] == "faulted"
    # the next study replaces the folder without --overwrite
    assert study(["--output", str(out), "--laws", "ct", "--disturbances", "none", "--no-figures", "--no-progress",
                  "--rig", "default", "--design-file", str(design_file)]) == 0
    assert json.loads((out / "results.json").read_text())["runs"][0]["complete"] is True


def test_study_jobs_and_storage_do_not_change_a_result(tmp_path, design_file):
    """README: ``--jobs`` runs the study's runs side by side, each on its own ROS domain, and
    ``--storage mcap`` records MCAP instead of SQLite; neither changes a score. The same two runs
    one at a time into SQLite and two at a time into MCAP give the same E_τ and L2 to the last bit,
    and the MCAP bags are MCAP files that ``score`` reads back to the same numbers."""
    common = ["--laws", "ct", "hinf", "--disturbances", "td1", "--no-figures", "--no-progress",
              "--design-file", str(design_file)]
    assert study(["--output", str(tmp_path / "one"), "--jobs", "1", *common]) == 0
    assert study(["--output", str(tmp_path / "two"), "--jobs", "2", "--storage", "mcap", *common]) == 0
    one, two = (json.loads((tmp_path / name / "results.json").read_text()) for name in ("one", "two"))
    keys = ("controller", "disturbance", "E_tau", "L2_deg", "complete")
    assert [{k: s[k] for k in keys} for s in one["scores"]] == [{k: s[k] for k in keys} for s in two["scores"]]
    assert all(s["complete"] for s in two["scores"]) and len(two["scores"]) == 2
    for score in two["scores"]:
        bag = tmp_path / "two" / "bags" / f"{score['controller']}_td1"
        assert list(bag.glob("*.mcap")) and not list(bag.glob("*.db3"))
        again = score_run(load_run(bag))
        assert (again.E_tau, again.L2_deg) == (score["E_tau"], score["L2_deg"])
    assert list((tmp_path / "one" / "bags" / "ct_td1").glob("*.db3"))
