"""Seed 000's printed numbers as tests (issue 25.2): Table 5's γ per method and phase.

The seed's values are typed again here from the paper (not read from ``uarm_control.seed000``), each
with the tolerance its reading allows and the reason for it (docs/assumptions.md, *Synthesis*).
"""
from __future__ import annotations

import json

import numpy as np
import pytest

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker.
pytestmark = pytest.mark.xdist_group("seed000_numbers")

#: Seed 000, Table 5, as printed: H∞ γ, H2/H∞ γ, μ-synthesis γ of iterations 1 and 2.
TABLE_5 = {1: {"hinf": 1.43, "h2hinf": 1.05, "mu": (1.43, 0.99)},
           2: {"hinf": 0.94, "h2hinf": 0.999, "mu": (0.94, 0.92)}}
#: Phase 1: the plant is printed in full but for the OCR-damaged phase-1 K_v (read 20) and ε (read
#: 1 %), docs/assumptions.md; those readings move γ by about 1 %: 3 % allowed.
PHASE1_RTOL = 0.03
#: Phase 2: the weights E1/E2 are printed with the wrong shape and H∞'s γ is 6.6 % below the seed's
#: with every printed number honoured (docs/results.md, "Why the numbers differ"): 10 % allowed for
#: H∞ and μ's first iteration; μ's second (0.794 against 0.92) and the mixed channel depend on the
#: damaged weights and are checked by their orderings only.
PHASE2_RTOL = 0.10


@pytest.fixture(scope="module")
def design(design_file) -> dict:
    return json.loads(design_file.read_text())


def _method(design: dict, phase: int, method: str) -> dict:
    return design["phases"][str(phase)]["methods"][method]


def _mu_gammas(design: dict, phase: int) -> list[float]:
    return [it["gamma"] for it in _method(design, phase, "mu")["details"]["iterations"]]


def test_table5_phase1_gammas_within_the_damaged_readings(design):
    seed = TABLE_5[1]
    assert _method(design, 1, "hinf")["details"]["gamma_opt"] == pytest.approx(seed["hinf"], rel=PHASE1_RTOL)
    assert _method(design, 1, "h2hinf")["gamma"] == pytest.approx(seed["h2hinf"],
                                                                                     rel=PHASE1_RTOL)
    mu = _mu_gammas(design, 1)
    assert mu[0] == pytest.approx(seed["mu"][0], rel=PHASE1_RTOL)
    assert mu[1] == pytest.approx(seed["mu"][1], rel=PHASE1_RTOL)


def test_table5_phase2_hinf_within_the_damaged_weights(design):
    seed = TABLE_5[2]
    assert _method(design, 2, "hinf")["details"]["gamma_opt"] == pytest.approx(seed["hinf"], rel=PHASE2_RTOL)
    assert _mu_gammas(design, 2)[0] == pytest.approx(seed["mu"][0], rel=PHASE2_RTOL)


@pytest.mark.parametrize("phase", (1, 2))
def test_table5_orderings(design, phase):
    """What Table 5 shows in both phases, whatever the damaged numbers: μ's first iteration is the H∞
    design (equal γ), D-K iteration lowers γ, and the H∞ γ of phase 2 is below phase 1's."""
    hinf = _method(design, phase, "hinf")
    mu = _mu_gammas(design, phase)
    assert mu[0] == pytest.approx(hinf["gamma"], rel=1e-9)  # iteration 1 = the central H∞ controller
    assert all(b < a for a, b in zip(mu, mu[1:]))
    # the exported (reduced, discretized) μ controller keeps the best iteration's γ to 0.1 %
    assert _method(design, phase, "mu")["gamma"] == pytest.approx(min(mu), rel=1e-3)
    # H∞ sits just above its optimum (the central controller at (1 + margin) γ_opt)
    details = hinf["details"]
    assert hinf["gamma"] == pytest.approx((1 + details["margin"]) * details["gamma_opt"], rel=1e-9)
    assert _method(design, 2, "hinf")["details"]["gamma_opt"] < _method(design, 1, "hinf")["details"]["gamma_opt"]


def test_table5_mixed_design_bounds_its_channel_near_its_optimum(design):
    """Bernstein–Haddad: the mixed controller's channel γ is above that channel's optimum, within
    its margin; in phase 1 (weights printed in full) of order 1 like the seed's 1.05."""
    for phase in (1, 2):
        entry = _method(design, phase, "h2hinf")
        details = entry["details"]
        assert details["gamma_opt_channel"] <= entry["gamma"]
        assert entry["gamma"] <= (1 + details["margin"]) * details["gamma_opt_channel"] * (1 + 1e-6)
    assert _method(design, 1, "h2hinf")["gamma"] == pytest.approx(TABLE_5[1]["h2hinf"],
                                                                                     rel=PHASE1_RTOL)


#: Seed 000 after Table 4 as printed: phase-1 ``E2 = [0 0.01]ᵀ``, phase-2 ``E2 = [0 0 10]ᵀ``.
PRINTED_E2 = {1: (0.0, 0.01), 2: (0.0, 0.0, 10.0)}
#: The phase-2 mixed design with the old reading E2 = 0.01 (docs/design.md before issue 20, main e1f435a):
#: γ of the constrained channel and that channel's optimum.
OLD_PHASE2_MIXED = {"gamma": 1.0684, "gamma_opt_channel": 1.0578}
#: The channel optimum with the printed E2 = 10 as the E2 sweep of docs/design.md computed it
#: (``studies.e2_study``, another code path than the design) before issue 20 made it the default.
SWEEP_PHASE2_CHANNEL_OPT_E2_10 = 20.1201


def test_the_mixed_design_follows_the_printed_e2(design):
    """issue 20: the design uses the seed's printed E2 magnitudes (phase 2: 10 on the repaired 4×2
    shape), not the 0.01 that brought Table 5's phase-2 γ near the seed's 0.999."""
    np.testing.assert_array_equal(np.asarray(_method(design, 1, "h2hinf")["details"]["E2"]).ravel(), PRINTED_E2[1])
    E2 = np.asarray(_method(design, 2, "h2hinf")["details"]["E2"])
    assert E2.shape == (4, 2)
    assert sorted(E2.ravel())[-2:] == [max(PRINTED_E2[2])] * 2 and np.count_nonzero(E2) == 2
    assert design["options"]["phase2_e2"] == max(PRINTED_E2[2])
    details = _method(design, 2, "h2hinf")["details"]
    assert details["gamma_opt_channel"] == pytest.approx(SWEEP_PHASE2_CHANNEL_OPT_E2_10, rel=1e-3)
    # twenty times the seed's 0.999: Table 5 and the printed E2 disagree (docs/assumptions.md, O4)
    assert _method(design, 2, "h2hinf")["gamma"] > 10 * TABLE_5[2]["h2hinf"]


def test_the_old_phase2_e2_reading_still_reproduces_its_gamma(tmp_path):
    """``design --phase2-e2 0.01`` gives the phase-2 mixed design of before issue 20."""
    from uarm_control.cli.design import main

    path = tmp_path / "d.json"
    assert main(["--json", str(path), "--quiet", "--phases", "2", "--methods", "h2hinf", "--no-lmi",
                 "--phase2-e2", "0.01"]) == 0
    entry = json.loads(path.read_text())["phases"]["2"]["methods"]["h2hinf"]
    np.testing.assert_array_equal(entry["details"]["E2"], [[0, 0], [0, 0], [0.01, 0], [0, 0.01]])
    assert entry["details"]["gamma_opt_channel"] == pytest.approx(OLD_PHASE2_MIXED["gamma_opt_channel"], rel=1e-3)
    assert entry["gamma"] == pytest.approx(OLD_PHASE2_MIXED["gamma"], rel=1e-3)


# -- Tables 6-8 on the shipped calibrated rig (issue 25.2, after issue 20) ----------------------------------
#: Seed 000, Tables 6-8, as printed: (E_tau N·m·s, L2) per law and disturbance.
TABLES_6_8 = {("h2", "none"): (1.78, 4.9), ("hinf", "none"): (1.09, 3.6), ("h2hinf", "none"): (1.41, 3.1),
              ("mu", "none"): (1.31, 3.8), ("h2", "td1"): (2.54, 12.6), ("hinf", "td1"): (1.13, 6.8),
              ("h2hinf", "td1"): (1.70, 6.1), ("mu", "td1"): (1.20, 4.6), ("h2", "td2"): (2.76, 14.9),
              ("hinf", "td2"): (1.34, 7.7), ("h2hinf", "td2"): (1.80, 7.2), ("mu", "td2"): (1.36, 6.7)}
#: The band issue 20 reached on its identified rig (a local optimum of a rugged loss, docs/results.md,
#: *The calibrated rig*): mean |ln(ours/seed)| over the 24 cells 0.80 with L2 read as °², 0.92 as °.
#: The bound is that band plus 5 %: a change of the rig file, the laws or the scoring that moves the
#: cells away from the seed fails here; the target of ≤ 0.34 is not reached (a finding, not a test).
CELL_BAND = {"deg2": 0.80 * 1.05, "deg": 0.92 * 1.05}


@pytest.fixture(scope="module")
def calibrated_runs(design_file) -> dict:
    """The study's 15 runs on the shipped calibrated rig, ROS-free (bit-identical to the nodes:
    test_experiment.py), with the (E_tau, L2 deg) of each and its final error."""
    from uarm_control.calibration.objective import run_indexes
    from uarm_control.calibration.targets import setpoint_cases
    from uarm_control.harness.config import rig_plant_parameters

    plant = rig_plant_parameters("calibrated")
    out = {}
    for case in setpoint_cases(str(design_file)):
        run = case.run(plant)
        out[case.law, case.disturbance] = (*run_indexes(run), list(run.final_error_deg))
    return out


def test_the_shipped_calibrated_rig_is_physical():
    """issue 20's physical constraints on ``config/plant_calibrated.yaml``: one friction for the
    three identical joint modules (within ×3 allowed; it is shared), a break-away at or above the
    Coulomb level, a payload of at most 0.1 kg (the seed names none)."""
    from uarm_control.harness.config import rig_plant_parameters

    plant = rig_plant_parameters("calibrated")
    coulomb, static = np.asarray(plant["friction_coulomb"]), np.asarray(plant["friction_static"])
    assert coulomb.max() <= 3 * coulomb.min() and coulomb.min() > 0
    assert np.all(static >= coulomb)
    assert 0.0 <= plant["payload_mass"] <= 0.1
    assert plant["disturbance_input"] == "motor"


@pytest.mark.parametrize("reading", ("deg2", "deg"))
def test_tables_6_8_on_the_calibrated_rig_within_the_band_reached(calibrated_runs, reading):
    logs = []
    for key, (seed_e, seed_l2) in TABLES_6_8.items():
        e_tau, l2, _ = calibrated_runs[key]
        ours_l2 = l2 * l2 if reading == "deg2" else l2
        logs += [abs(np.log(e_tau / seed_e)), abs(np.log(ours_l2 / seed_l2))]
    assert len(logs) == 24 and np.mean(logs) <= CELL_BAND[reading]


@pytest.mark.parametrize("disturbance", ("td1", "td2"))
def test_the_seed_orderings_that_hold_on_the_calibrated_rig(calibrated_runs, disturbance):
    """Seed 000 under disturbance: H2 has the largest position error of the four (Tables 7-8: 12.6,
    14.9 against at most 7.7) and μ < H∞ < H2. Both hold on the calibrated rig by 9-60 %; a law whose
    robust term did nothing would tie them. (μ below H2/H∞, and H∞ spending the least torque, do not
    hold: docs/results.md.)"""
    l2 = {law: calibrated_runs[law, disturbance][1] for law in ("h2", "hinf", "h2hinf", "mu")}
    assert max(l2, key=l2.get) == "h2"
    assert l2["mu"] < l2["hinf"] < l2["h2"]
    # every robust law tracks better than computed torque alone under the disturbance
    assert all(v < calibrated_runs["ct", disturbance][1] for v in l2.values())


def test_the_mixed_law_reaches_its_set_points_on_the_calibrated_rig(calibrated_runs):
    """The seed's text (every run ends at its set-points) holds on the calibrated rig for H2/H∞ in
    all three disturbances; the other laws miss on joint 3 (0.55-0.84°) or, under τd2, on the braked
    joint 2 (1.6-2.3°) — docs/results.md."""
    from uarm_control.seed000 import at_setpoints

    assert all(at_setpoints(calibrated_runs["h2hinf", d][2]) for d in ("none", "td1", "td2"))


def test_at_setpoints_reads_the_seed_tolerances():
    from uarm_control.seed000 import at_setpoints

    assert at_setpoints([0.5, -1.0, -0.5]) and at_setpoints([0.0, 0.0, 0.0])
    assert not at_setpoints([0.51, 0.0, 0.0]) and not at_setpoints([0.0, 1.01, 0.0])
    assert not at_setpoints([0.0, 0.0, -0.51]) and not at_setpoints([float("nan"), 0, 0]) and not at_setpoints([0, 0])
