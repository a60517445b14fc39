"""``calibrate`` (issue 10): the search space, the objectives against independent facts, and the
recovery of hidden rig parameters from bags recorded through the nodes."""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import yaml

from uarm_control.calibration.objective import noise_statistic, run_indexes
from uarm_control.calibration.space import parse_fit
from uarm_control.calibration.targets import table_cases
from uarm_control.cli.calibrate import main as calibrate_main
from uarm_control.contract import PLANT_NODE, params_for
from uarm_control.experiment import ExperimentParameters, run_without_ros
from uarm_control.harness.config import experiment_parameters, rig_plant_parameters
from uarm_control.harness.inprocess import RunSpec, recorder_factory, run_experiment
from uarm_control.scoring import load_run, score_run

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker.
pytestmark = pytest.mark.xdist_group("calibration")

BASE = ExperimentParameters(plant=rig_plant_parameters("default")).complete()[0]


def calibrate(argv: list[str]) -> int:
    """``calibrate`` from the clean rig (``--rig default``, BASE), the rig every bag and target of this
    file is made on, as before ``--rig`` defaulted to the calibrated rig for every command."""
    return calibrate_main(["--rig", "default", *argv])


#: The rig the bags are recorded on, unknown to the calibration (its noise seed too).
HIDDEN = {"friction_coulomb": [0.03, 0.03, 0.03], "command_delay": 3, "encoder_noise": 1.0e-4, "noise_seed": 12345}


def test_fit_entries_name_parameters_and_joints():
    fit = parse_fit("friction_coulomb[0,2],friction_coulomb[1],encoder_noise,command_delay", BASE)
    assert [p.label for p in fit] == ["friction_coulomb[0,2]", "friction_coulomb[1]", "encoder_noise", "command_delay"]
    plant = dict(BASE)
    fit[0].apply(plant, 0.05)
    assert plant["friction_coulomb"] == [0.05, BASE["friction_coulomb"][1], 0.05]
    assert fit[3].from_unit(2.6) == 3.0 and fit[2].from_unit(fit[2].to_unit(2e-4)) == pytest.approx(2e-4)
    for bad, words in (("gravity", "cannot fit"), ("friction_coulomb[5]", "out of range"),
                       ("encoder_noise[0]", "not per joint"), ("friction_coulomb,friction_coulomb[1]", "twice"),
                       ("", "names no parameter")):
        with pytest.raises(ValueError, match=words):
            parse_fit(bad, BASE)


def test_the_noise_statistic_of_white_noise_is_sigma_root_six():
    rng = np.random.default_rng(1)
    x = 2e-4 * rng.standard_normal((200000, 1))
    # second differences of white noise are normal with variance 6 σ²; dropping the largest 1 % of
    # |d| truncates at z = Φ⁻¹(0.995), leaving the variance factor 1 − 2 z φ(z) / 0.99
    from scipy.stats import norm
    z = norm.ppf(0.995)
    kept = math.sqrt(1.0 - 2.0 * z * norm.pdf(z) / 0.99)
    assert noise_statistic(x)[0] == pytest.approx(2e-4 * math.sqrt(6) * kept, rel=0.01)


def test_a_rerun_scores_as_its_bag_does(tmp_path, domain_id):
    """The calibration's indexes of a ROS-free run equal the scores of the same run recorded by the nodes."""
    params = experiment_parameters("ct", "td1")
    bag = tmp_path / "ct_td1"
    run_experiment(RunSpec(params), domain_id=domain_id, extra_nodes=[recorder_factory(bag, controller="ct",
                                                                                       disturbance="td1")], quiet=True)
    score = score_run(load_run(bag))
    e_tau, l2 = run_indexes(run_without_ros(params))
    assert e_tau == score.E_tau and l2 == score.L2_deg


@pytest.fixture(scope="module")
def hidden_bags(tmp_path_factory):
    from uarm_control.harness.domain import private_domain
    folder = tmp_path_factory.mktemp("hidden")
    bags = []
    with private_domain() as domain:
        for profile in ("none", "td1"):
            params = experiment_parameters("ct", profile)
            params = ExperimentParameters({**params.plant, **HIDDEN}, params.controller, params.disturbance)
            bag = folder / f"ct_{profile}"
            run_experiment(RunSpec(params), domain_id=domain, quiet=True,
                           extra_nodes=[recorder_factory(bag, controller="ct", disturbance=profile)])
            bags.append(str(bag))
    return bags


def test_calibrate_bags_recovers_hidden_friction_delay_and_noise(hidden_bags, tmp_path):
    out, report_path = tmp_path / "rig.yaml", tmp_path / "report.json"
    assert calibrate(["--bags", *hidden_bags, "--fit", "friction_coulomb,command_delay,encoder_noise",
                      "--output", str(out), "--json", str(report_path), "--max-evaluations", "60",
                      "--refine-evaluations", "40", "--no-progress", "--workers", "2",
                      "--slice-points", "3", "--profile-points", "0",
                      "--time-limit", "1e9"]) == 0  # the budget decides, not the machine's speed
    fitted = params_for(yaml.safe_load(out.read_text()), PLANT_NODE)
    report = json.loads(report_path.read_text())
    assert fitted["friction_coulomb"][0] == pytest.approx(HIDDEN["friction_coulomb"][0], rel=0.10), report
    assert fitted["command_delay"] == HIDDEN["command_delay"], report
    assert fitted["encoder_noise"] == pytest.approx(HIDDEN["encoder_noise"], rel=0.25), report
    assert report["loss"] <= report["start_loss"]
    assert set(report["parameters"]) == {"friction_coulomb[0,1,2]", "command_delay", "encoder_noise"}
    assert [b["delay"] for b in report["parameters"]["command_delay"]["per_bag"]] == [3, 3]
    for bag in report["bags"]:  # per target: the recorded value, ours on the fitted rig, their ratio
        cells = {c["metric"]: c for c in bag["targets"]}
        assert set(cells) == {"noise_rad[0]", "noise_rad[1]", "noise_rad[2]", "E_tau", "L2_deg"}
        assert all(cells[f"noise_rad[{j}]"]["ratio"] == pytest.approx(1.0, rel=0.25) for j in range(3))
        assert (cells["E_tau"]["ratio"] == pytest.approx(1.0, rel=0.1)
                and cells["L2_deg"]["ratio"] == pytest.approx(1.0, rel=0.25))
    # the fitted file is a plant params file: the rig it describes runs
    run = run_without_ros(ExperimentParameters(plant=fitted))
    assert np.all(np.isfinite(run.position))


def test_calibrate_reports_and_writes_a_held_parameter(hidden_bags, tmp_path, capsys):
    """The Stribeck velocity does nothing where the break-away level equals the Coulomb level (the
    hidden rig's): held, printed as held and written at its start value (a held parameter once
    made calibrate fail after its fit, before writing anything)."""
    out, report_path = tmp_path / "rig.yaml", tmp_path / "report.json"
    assert calibrate(["--bags", hidden_bags[1], "--fit", "friction_coulomb,friction_stribeck_velocity",
                      "--output", str(out), "--json", str(report_path), "--max-evaluations", "8",
                      "--refine-evaluations", "8", "--no-progress", "--workers", "2", "--slice-points", "2",
                      "--profile-points", "0", "--time-limit", "1e9"]) == 0
    printed = capsys.readouterr().out
    report = json.loads(report_path.read_text())
    assert list(report["identifiability"]["held"]) == ["friction_stribeck_velocity"]
    start = BASE["friction_stribeck_velocity"]
    assert f"friction_stribeck_velocity = {start:.6g} (held)" in printed
    assert report["parameters"]["friction_stribeck_velocity"]["held"] == start
    fitted = params_for(yaml.safe_load(out.read_text()), PLANT_NODE)
    assert fitted["friction_stribeck_velocity"] == start


#: A rig whose joint modules differ (a worn joint 2, a stiffer joint 3; low enough that every joint
#: moves), noise-free: ``--fit friction_coulomb[j]`` recovers each (issue 20).
HIDDEN_PER_JOINT = {"friction_coulomb": [0.012, 0.006, 0.018]}
#: How well one bag can tell a joint's level: the loss is 0 at the hidden rig but rugged around it
#: (stick–slip: along joint 1's level, steps of 0.5 % move it between 2e-4 and 7e-3, what a 20 %
#: offset costs; measured, docs/rig.md *Identifying per-joint friction*), so a local search ends
#: within that bowl, not at its bottom: 30 %, and the joints' order must come out right.
PER_JOINT_RTOL = 0.30


def test_calibrate_bags_recovers_each_joints_own_friction(tmp_path, domain_id):
    params = experiment_parameters("ct", "td1")
    params = ExperimentParameters({**params.plant, **HIDDEN_PER_JOINT}, params.controller, params.disturbance)
    bag = tmp_path / "ct_td1"
    run_experiment(RunSpec(params), domain_id=domain_id, quiet=True,
                   extra_nodes=[recorder_factory(bag, controller="ct", disturbance="td1")])
    out, report_path = tmp_path / "rig.yaml", tmp_path / "report.json"
    labels = [f"friction_coulomb[{j}]" for j in range(3)]
    assert calibrate(["--bags", str(bag), "--fit", ",".join(labels), "--output", str(out),
                      "--json", str(report_path), "--max-evaluations", "45", "--refine-evaluations", "120",
                      "--no-progress", "--workers", "2", "--slice-points", "3", "--profile-points", "0",
                      "--time-limit", "1e9"]) == 0
    fitted = params_for(yaml.safe_load(out.read_text()), PLANT_NODE)["friction_coulomb"]
    report = json.loads(report_path.read_text())
    np.testing.assert_allclose(fitted, HIDDEN_PER_JOINT["friction_coulomb"], rtol=PER_JOINT_RTOL, err_msg=str(report))
    assert fitted[1] < fitted[0] < fitted[2]  # the worn module and the stiff one told apart
    assert set(report["parameters"]) == set(labels)
    identifiability = report["identifiability"]
    assert identifiability["held"] == {} and sorted(identifiability["fitted"]) == labels
    assert len(identifiability["fitted_rig"]["singular_values"]) == 3


def test_bad_calibrate_input_is_one_clear_line(tmp_path, capsys):
    assert calibrate(["--bags", str(tmp_path), "--fit", "friction_coulomb", "--output", str(tmp_path / "r.yaml")]) == 2
    assert "calibrate:" in capsys.readouterr().err and not (tmp_path / "r.yaml").exists()
    assert calibrate(["--tables", "seed000", "--fit", "gravity", "--output", str(tmp_path / "r.yaml"),
                      "--design-file", str(tmp_path / "none.json")]) == 2


@pytest.mark.parametrize("delay", [0, 2, 7])
def test_the_delay_measured_from_commands_and_efforts_is_the_rigs(tmp_path, domain_id, delay):
    from uarm_control.calibration.delay import estimate_command_delay
    params = experiment_parameters("ct", "td1")
    params = ExperimentParameters({**params.plant, "command_delay": delay, "encoder_noise": 1e-4},
                                  params.controller, params.disturbance)
    bag = tmp_path / "bag"
    run_experiment(RunSpec(params), domain_id=domain_id, quiet=True,
                   extra_nodes=[recorder_factory(bag, controller="ct", disturbance="td1")])
    d, corr = estimate_command_delay(load_run(bag))
    assert d == delay and corr > 0.99


#: Seed 000, Tables 6–8, typed again: (E_τ N·m·s, L2 °²) per (law, disturbance).
SEED_TABLES = {("h2", "none"): (1.78, 4.9), ("hinf", "none"): (1.09, 3.6), ("h2hinf", "none"): (1.41, 3.1),
               ("mu", "none"): (1.31, 3.8), ("h2", "td1"): (2.54, 12.6), ("hinf", "td1"): (1.13, 6.8),
               ("h2hinf", "td1"): (1.70, 6.1), ("mu", "td1"): (1.20, 4.6), ("h2", "td2"): (2.76, 14.9),
               ("hinf", "td2"): (1.34, 7.7), ("h2hinf", "td2"): (1.80, 7.2), ("mu", "td2"): (1.36, 6.7)}


def test_a_small_calibrate_tables_run_fits_tables_6_7_and_holds_table_8_out(tmp_path, design_file):
    """``calibrate --tables seed000`` end to end on a tiny budget (one shared Coulomb friction, the
    joints being identical modules): the 16 fitted cells are Tables 6–7 as printed, the 8 held-out
    ones Table 8, the report's ratios and mean |ln| recomputed from its cells, the loss not above
    the start, the fitted value within its bounds, and the fitted file a plant params file that runs.
    (The output folder does not exist yet: calibrate makes it.)"""
    out, report_path = tmp_path / "new" / "rig.yaml", tmp_path / "new" / "report.json"
    assert calibrate(["--tables", "seed000", "--fit", "friction_coulomb", "--output", str(out),
                      "--json", str(report_path), "--design-file", str(design_file), "--max-evaluations", "2",
                      "--refine-evaluations", "0", "--workers", "2", "--no-progress", "--time-limit", "1e9",
                      "--slice-points", "2", "--profile-points", "0"]) == 0
    report = json.loads(report_path.read_text())
    # the seed's text as targets: every run of the study, its final errors against the per-joint tolerance
    assert {(r["law"], r["disturbance"]) for r in report["setpoints"]} == {
        (law, d) for law in ("ct", "h2", "hinf", "h2hinf", "mu") for d in ("none", "td1", "td2")}
    for r in report["setpoints"]:
        assert r["tolerance_deg"] == [0.5, 1.0, 0.5]
        assert r["within"] == all(abs(e) <= t for e, t in zip(r["final_error_deg"], r["tolerance_deg"]))
    identifiability = report["identifiability"]
    assert identifiability["fitted_rig"]["parameters"] == ["friction_coulomb[0,1,2]"]
    assert len(identifiability["fitted_rig"]["singular_values"]) == 1 and len(identifiability["slices"]) == 1
    assert report["converged"] is False and report["stopped_by"] == "evaluation budget"  # no refinement asked
    assert report["bounds"]["friction_coulomb[0,1,2]"]["reason"]
    metric_index = {"E_tau": 0, "L2": 1}
    fitted_keys = {(c["law"], c["disturbance"], c["metric"]) for c in report["cells"]}
    held_keys = {(c["law"], c["disturbance"], c["metric"]) for c in report["held_out"]}
    assert fitted_keys == {(law, d, m) for (law, d) in SEED_TABLES if d != "td2" for m in metric_index}
    assert held_keys == {(law, "td2", m) for (law, d) in SEED_TABLES if d == "td2" for m in metric_index}
    for cell in report["cells"] + report["held_out"]:
        assert cell["target"] == SEED_TABLES[cell["law"], cell["disturbance"]][metric_index[cell["metric"]]]
        assert cell["ours"] > 0 and cell["ratio"] == pytest.approx(cell["ours"] / cell["target"], rel=1e-12)
    assert report["fit_mean_abs_log_ratio"] == pytest.approx(
        np.mean([abs(math.log(c["ratio"])) for c in report["cells"]]), rel=1e-9)
    assert report["held_out_mean_abs_log_ratio"] == pytest.approx(
        np.mean([abs(math.log(c["ratio"])) for c in report["held_out"]]), rel=1e-9)
    assert report["loss"] <= report["start_loss"] and report["fit"] == ["friction_coulomb[0,1,2]"]
    entry = report["parameters"]["friction_coulomb[0,1,2]"]
    assert entry["bounds"][0] <= entry["fitted"] <= entry["bounds"][1]
    fitted = params_for(yaml.safe_load(out.read_text()), PLANT_NODE)
    assert fitted["friction_coulomb"] == [entry["fitted"]] * 3
    run = run_without_ros(ExperimentParameters(plant=fitted))
    assert np.all(np.isfinite(run.position)) and sorted(p.name for p in out.parent.iterdir()) == ["report.json",
                                                                                                 "rig.yaml"]
    # the direct path checked itself: at least one run of each law again through the nodes, to the bit
    assert report["through"] == "direct" and report["self_check"]["agreed"] is True
    assert {label.split("/")[0] for label in report["self_check"]["runs"]} == {"ct", "h2", "hinf", "h2hinf", "mu"}


# -- the direct path and its self-check (issue 24) -------------------------------------------------
def test_a_run_case_through_the_nodes_is_its_direct_run_bit_for_bit(design_file):
    case = table_cases(str(design_file))[0][3]
    assert case.law != "ct"  # a robust law: its controller state is part of what must agree
    direct, nodes = case.run(BASE), dataclasses.replace(case, through="nodes").run(BASE)
    for name in ("time", "position", "velocity", "effort", "disturbance", "phase", "final_error_deg"):
        assert np.array_equal(getattr(nodes, name), getattr(direct, name)), name
    assert np.array_equal(nodes.reference, direct.reference, equal_nan=True)
    assert run_indexes(nodes) == run_indexes(direct)


def test_calibrate_through_the_nodes_reruns_each_bag_through_them(hidden_bags, tmp_path):
    """Only the delay asked for: it is measured, and the loss is one rerun of the bag, here through the nodes."""
    out, report_path = tmp_path / "rig.yaml", tmp_path / "report.json"
    assert calibrate(["--bags", hidden_bags[1], "--fit", "command_delay", "--output", str(out), "--json",
                      str(report_path), "--through", "nodes", "--no-progress"]) == 0
    report = json.loads(report_path.read_text())
    assert report["through"] == "nodes" and "self_check" not in report
    assert report["parameters"]["command_delay"]["fitted"] == HIDDEN["command_delay"]
    direct = tmp_path / "direct.json"
    assert calibrate(["--bags", hidden_bags[1], "--fit", "command_delay", "--output", str(tmp_path / "d.yaml"),
                      "--json", str(direct), "--no-progress"]) == 0
    assert json.loads(direct.read_text())["loss"] == report["loss"]  # the same rerun by either path


def test_a_failed_self_check_stops_calibrate_and_writes_nothing(hidden_bags, tmp_path, monkeypatch, capsys):
    """The direct runs of this process (the self-check's) are off by one ulp of one torque sample."""
    import uarm_control.calibration.objective as objective

    real = objective.run_without_ros

    def off_by_one_ulp(parameters, **kwargs):
        run = real(parameters, **kwargs)
        run.effort[1000, 0] = np.nextafter(run.effort[1000, 0], -np.inf)
        return run
    monkeypatch.setattr(objective, "run_without_ros", off_by_one_ulp)
    out, report_path = tmp_path / "rig.yaml", tmp_path / "report.json"
    assert calibrate(["--bags", hidden_bags[1], "--fit", "command_delay", "--output", str(out), "--json",
                      str(report_path), "--no-progress"]) == 1
    assert "self-check failed, nothing written: ct/td1: the direct run and the same run through the nodes differ " \
           "(effort differs first at t = 1.000 s)" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


# -- physical structure and identifiability (issue 20) ---------------------------------------------

def test_identical_joint_modules_share_one_friction_and_the_breakaway_ratio_writes_the_static_level():
    from uarm_control.calibration.objective import candidate_plant
    from uarm_control.calibration.space import BOUNDS, PHYSICAL_FIT

    fit = parse_fit("friction_breakaway_ratio,friction_coulomb", BASE)  # the ratio first: applied last anyway
    assert [p.label for p in fit] == ["friction_breakaway_ratio[0,1,2]", "friction_coulomb[0,1,2]"]
    x = [fit[0].to_unit(1.5), fit[1].to_unit(0.02)]
    plant = candidate_plant(BASE, fit, x)
    assert plant["friction_coulomb"] == pytest.approx([0.02] * 3)
    assert plant["friction_static"] == pytest.approx([0.03] * 3)  # 1.5 × the Coulomb level, every joint
    assert fit[0].current(plant) == pytest.approx(1.5)
    # the rig's break-away level is F_s = ratio × F_c; at ratio 1 it is the Coulomb level (no Stribeck excess)
    from uarm_control.sim.parameters import rig_from
    from uarm_control.sim.params import rig_params
    assert rig_from(plant).params.friction.static_level == pytest.approx([0.03] * 3)
    one = candidate_plant(BASE, fit, [fit[0].to_unit(1.0), fit[1].to_unit(0.02)])
    assert rig_params(rig_from(one).config).friction.static_level == pytest.approx([0.02] * 3)
    with pytest.raises(ValueError, match="not both"):
        parse_fit("friction_breakaway_ratio,friction_static", BASE)
    physical = parse_fit(PHYSICAL_FIT, BASE)  # one number per physical thing: no per-joint split
    assert all(p.joints in (None, (0, 1, 2)) for p in physical)
    assert BOUNDS["payload_mass"].upper <= 0.1 and all(b.reason for b in BOUNDS.values())


class _Synthetic:
    """A residual function of three coordinates with known structure: ``a`` is seen, ``b`` is not
    (no residual depends on it), ``c`` only through ``a + c`` beside ``a`` alone (weakly)."""

    def __init__(self, fit, truth, collinear: bool) -> None:
        self.fit, self.truth, self.collinear = list(fit), np.asarray(truth, float), collinear

    def residuals(self, x):
        x = np.asarray(x, float)
        full = self.truth.copy()
        for p, value in zip(self.fit, x):
            full[int(p.name[-1])] = value
        a, _, c = full - self.truth
        if self.collinear:
            return np.array([a + c, 2.0 * (a + c), 0.5 * (a + c) + 1e-4 * a])
        return np.array([a, 2.0 * a + c, 0.3 * c])

    def __call__(self, x):
        return float(np.mean(self.residuals(x) ** 2))


def _synthetic_fit():
    from uarm_control.calibration.space import FitParameter
    return [FitParameter(f"p{i}", None, 0.0, 1.0, "linear", "test") for i in range(3)]


def test_a_parameter_the_residuals_do_not_see_is_held_and_collinear_ones_are_not_both_fitted():
    from uarm_control.calibration.identifiability import (
        collinearity_index,
        identifiable_subset,
        profile,
        sensitivity,
    )
    fit, truth = _synthetic_fit(), [0.3, 0.6, 0.5]
    plain = _Synthetic(fit, truth, collinear=False)
    sens = sensitivity(plain.residuals, np.array([0.5, 0.5, 0.5]), fit)
    # the residuals are linear: the central difference per step (5 % of the range) is exact
    assert sens.matrix == pytest.approx(0.05 * np.array([[1, 0, 0], [2, 0, 1], [0, 0, 0.3]]), abs=1e-12)
    keep, held = identifiable_subset(sens)  # p1: no effect at all
    assert keep == ["p0", "p2"] and list(held) == ["p1"] and "do not see it" in held["p1"]
    flat = [s["label"] for s in (profile(plain, np.array(truth), 0.0, fit, i, 5, 0) for i in range(3)) if s["flat"]]
    assert flat == ["p1"] and identifiable_subset(sens, flat)[0] == ["p0", "p2"]
    collinear = _Synthetic(fit, truth, collinear=True)
    sens = sensitivity(collinear.residuals, np.array([0.5, 0.5, 0.5]), fit)
    assert collinearity_index(sens.columns(["p0", "p2"])) > 1e3
    keep, held = identifiable_subset(sens)
    assert len(keep) == 1 and set(held) == {"p1", "p0", "p2"} - set(keep) and "collinearity" in " ".join(held.values())
    # a profile along the unseen parameter is flat, along a seen one it rises
    at = np.array(truth)
    assert profile(plain, at, 0.0, fit, 1, 5, 1)["flat"]
    assert not profile(plain, at, 0.0, fit, 0, 5, 1)["flat"]


def test_calibrating_to_tables_of_a_hidden_rig_recovers_what_they_identify_and_holds_what_they_do_not():
    """Targets made by the test: the scores of two computed-torque runs on a rig with a hidden shared
    Coulomb level. Fitting it and the Stribeck velocity from the default rig (no stiction excess:
    F_s = F_c, so the Stribeck velocity has exactly no effect), the calibration holds the Stribeck
    velocity with its reason and recovers the Coulomb level."""
    from uarm_control.calibration.fit import FitOptions
    from uarm_control.calibration.objective import RunCase, TableObjective
    from uarm_control.calibration.procedure import AnalysisOptions, calibrate_rig

    cases = [RunCase("ct", d, dict(p.controller), dict(p.disturbance))
             for d in ("none", "td1") for p in [experiment_parameters("ct", d)]]
    hidden = {**BASE, "friction_coulomb": [0.02] * 3, "friction_static": [0.0] * 3}
    targets = {}
    for case in cases:
        e_tau, l2 = run_indexes(case.run(hidden))
        targets[case.law, case.disturbance] = (e_tau, l2 * l2)
    base = {**BASE, "friction_static": [0.0] * 3}
    fit = parse_fit("friction_coulomb,friction_stribeck_velocity", base)
    objective = TableObjective(base, fit, cases, targets)
    options = FitOptions(workers=2, max_evaluations=8, refine_evaluations=30,
                         time_limit_s=math.inf)  # the budget decides, not the machine's speed
    calibration = calibrate_rig(objective, base, options, AnalysisOptions(slice_points=3, profile_points=0),
                                progress=False)
    assert [p.label for p in calibration.fitted] == ["friction_coulomb[0,1,2]"]
    assert "do not see" in calibration.held["friction_stribeck_velocity"]
    assert calibration.result.plant["friction_coulomb"] == pytest.approx([0.02] * 3, rel=0.02)
    assert calibration.result.plant["friction_stribeck_velocity"] == base["friction_stribeck_velocity"]
    report = calibration.report
    assert report["fitted_rig"]["sensitivity"][1] == 0.0 < report["fitted_rig"]["sensitivity"][0]
    assert [s["flat"] for s in report["slices"]] == [False, True] and report["slices"][1]["rise"] == 0.0
