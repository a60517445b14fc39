"""The design file written by ``design --json``: contract, round trip, and every exported
controller re-verified from the file alone with python-control/SLICOT."""
import copy
import json
import os
import subprocess
import sys

import control
import numpy as np
import pytest
from _synthesis_common import design_run, grid_peak, ss_from

from uarm_control.laws.robust import DiscreteControllerRunner, robust_correction
from uarm_control.synthesis.design_file import (
    CONTRACT_METHOD_KEYS,
    DesignFileError,
    load_discrete_controller,
    read_design_file,
    write_design_file,
)

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker.
pytestmark = pytest.mark.xdist_group("synthesis_design_file")

METHODS = ("h2", "hinf", "h2hinf", "mu")
CASES = [(p, m) for p in (1, 2) for m in METHODS]
#: Exported controllers whose sampled-data H2 norm is more than 5 % below the continuous one
#: (docs/design.md): the high-gain phase-1 mixed controller and phase 2's μ (the direct-discrete route).
#: Phase 2's mixed controller left the set with the printed E2 = 10 (issue 20): |K(j1)| 313 -> 9.6.
OUTSIDE_CONTINUOUS_TOLERANCE = {(1, "h2hinf"), (2, "mu")}
#: Controllers exported by the direct-discrete route (designed on the discretized plant).
DIRECT_DISCRETE = {(2, "mu")}


@pytest.fixture(scope="module")
def design():
    return design_run()


def _entry(data, phase, method):
    return data["phases"][str(phase)]["methods"][method]


def _loops(data, phase, method):
    ph = data["phases"][str(phase)]
    e = ph["methods"][method]
    part = e["plant"]["partition"]
    dt = e["discrete_controller"]["dt"]
    P = ss_from(e["plant"])
    K = ss_from(e["controller"])
    Pd = ss_from(ph["discrete_plant"], dt)
    Kd = ss_from(e["discrete_controller"], dt)
    return P.lft(K, nu=part["nu"], ny=part["ny"]), Pd.lft(Kd, nu=part["nu"], ny=part["ny"]), dt


def test_contract_keys_and_all_eight_controllers(design):
    data, _ = design
    assert data["format"] == "uarm_control-design" and data["dt"] == 1e-3
    for p, m in CASES:
        e = _entry(data, p, m)
        for k in CONTRACT_METHOD_KEYS:
            assert k in e, (p, m, k)
        for k in ("nw1", "nw2", "nu", "nz1", "nz2", "ny"):
            assert k in e["plant"]["partition"]
        assert set(e["controller"]) >= set("ABCD")
        assert set(e["discrete_controller"]) >= set("ABCD") | {"dt"}
        assert (e["gamma"] is None) == (m == "h2")
    assert "mu_peaks" in _entry(data, 1, "mu") and "mu_peaks" in _entry(data, 2, "mu")
    assert "u = K y" in data["sign_convention"]["loop"]
    assert "v = -u" in data["sign_convention"]["computed_torque"]


@pytest.mark.parametrize("phase,method", CASES)
def test_exported_controllers_stabilize_and_norms_recomputed(design, phase, method):
    data, _ = design
    e = _entry(data, phase, method)
    CL, CLd, dt = _loops(data, phase, method)
    assert np.max(np.real(CL.poles())) < 0                    # continuous loop stable
    assert np.max(np.abs(CLd.poles())) < 1                    # sampled-data loop stable
    # the sampled-data H-infinity norm in the file, recomputed (SLICOT AB13DD and a grid).
    # control.system_norm refuses discrete poles within 1e-5 of the unit circle (W_e's pole
    # is at 1 - 1e-7), so its SLICOT back end control.linfnorm is called directly.
    hinf_d = control.linfnorm(CLd, 1e-8)[0]
    assert e["hinf_norm"] == pytest.approx(hinf_d, rel=1e-4)
    wd = np.concatenate([np.logspace(-6, np.log10(np.pi / dt), 4000)])
    g = grid_peak(CLd, wd)
    assert g <= hinf_d * (1 + 1e-6) and g >= hinf_d * (1 - 2e-3)
    # continuous norm of the exported continuous controller
    hinf_c = control.system_norm(CL, "inf")
    assert e["continuous"]["hinf_norm"] == pytest.approx(hinf_c, rel=1e-4)
    gc = grid_peak(CL, np.logspace(-6, 8, 6000))
    assert gc <= hinf_c * (1 + 1e-6) and gc >= hinf_c * (1 - 2e-3)
    # sampled-data H2 (strictly proper part, continuous-equivalent): sum_{k>=1} |g_k|^2 / dt
    Wc = control.dlyap(CLd.A, CLd.B @ CLd.B.T)                   # SLICOT SB03MD
    h2_sd = np.sqrt(np.trace(CLd.C @ Wc @ CLd.C.T) / dt)
    assert e["h2_norm"] == pytest.approx(h2_sd, rel=1e-4)
    CL0 = control.ss(CL.A, CL.B, CL.C, 0 * CL.D)
    assert e["continuous"]["h2_norm"] == pytest.approx(control.system_norm(CL0, 2), rel=1e-4)
    # the sampled-data H∞ norm always within 5 % of the continuous one; the H2 norm within 5 % of
    # the continuous one, or, for the controllers listed below (whose continuous H2 has 12–15 % of
    # its weight above Nyquist), within 5 % of its part below Nyquist. The list may shrink, not grow.
    assert abs(hinf_d / hinf_c - 1) <= 0.05
    tolerance = e["digital"]["tolerance"]
    assert tolerance == 0.05
    if (phase, method) in OUTSIDE_CONTINUOUS_TOLERANCE:
        assert not e["digital"]["within_tolerance"]
        assert abs(e["h2_norm"] / e["continuous"]["h2_norm_below_nyquist"] - 1) <= tolerance
        assert e["digital"]["within_tolerance_of_inband"]
    else:
        assert e["digital"]["within_tolerance"]
        assert abs(e["h2_norm"] / e["continuous"]["h2_norm"] - 1) <= tolerance


@pytest.mark.parametrize("phase", [1, 2])
def test_hinf_gamma_equals_recomputed_norm(design, phase):
    data, _ = design
    e = _entry(data, phase, "hinf")
    CL, CLd, _ = _loops(data, phase, "hinf")
    n_c = control.system_norm(CL, "inf")
    assert n_c <= e["gamma"] * (1 + 1e-6)
    assert n_c == pytest.approx(e["gamma"], rel=1e-3)
    assert control.linfnorm(CLd, 1e-8)[0] == pytest.approx(e["gamma"], rel=1e-3)
    assert e["details"]["gamma_opt"] <= e["gamma"]


@pytest.mark.parametrize("phase", [1, 2])
def test_mixed_design_meets_its_constraint_and_cost_ordering(design, phase):
    data, _ = design
    e = _entry(data, phase, "h2hinf")
    d = e["details"]
    P = ss_from(e["plant"])
    part = e["plant"]["partition"]
    nw, nu = part["nw1"] + part["nw2"], part["nu"]
    A, B = np.asarray(P.A), np.asarray(P.B)
    C2 = np.asarray(P.C)[-part["ny"]:]
    D21 = np.asarray(P.D)[-part["ny"]:, :nw]
    E1, E2, beta = np.asarray(d["E1"]), np.asarray(d["E2"]), d["beta"]

    def plant(Eu):
        return control.ss(A, B, np.vstack([E1, C2]),
                          np.block([[np.zeros((E1.shape[0], nw)), Eu],
                                    [D21, np.zeros((part["ny"], nu))]]))

    K = ss_from(e["controller"])
    Tinf = plant(beta * E2).lft(K, nu=nu, ny=part["ny"])
    T2 = plant(E2).lft(K, nu=nu, ny=part["ny"])
    gamma_c = e["continuous"]["gamma"]
    assert np.max(np.real(Tinf.poles())) < 0
    assert control.system_norm(Tinf, "inf") <= gamma_c * (1 + 1e-6)
    assert grid_peak(Tinf, np.logspace(-7, 8, 5000)) <= gamma_c * (1 + 1e-6)
    J = control.system_norm(T2, 2) ** 2
    assert J == pytest.approx(d["h2_cost_J"], rel=1e-4)
    K2 = control.h2syn(plant(E2), part["ny"], nu)
    J_h2 = control.system_norm(plant(E2).lft(K2, nu=nu, ny=part["ny"]), 2) ** 2
    assert J_h2 <= J <= d["h2_cost_central_hinf_same_gamma"]
    assert d["gamma_opt_channel"] < gamma_c
    assert d["lmi"]["status"] in ("optimal", "optimal_inaccurate")
    assert d["lmi"]["hinf_channel_norm"] <= gamma_c * (1 + 1e-3)


@pytest.mark.parametrize("phase", [1, 2])
def test_mu_peaks_never_increase_and_final_bound_recomputed(design, phase):
    from uarm_control.synthesis.lti import SS
    from uarm_control.synthesis.mu import mu_frequency_sweep, mu_lower_bound
    data, _ = design
    e = _entry(data, phase, "mu")
    for peaks in (e["mu_peaks"], e["continuous"]["mu_peaks"]):
        assert len(peaks) >= 2
        assert all(b <= a for a, b in zip(peaks, peaks[1:]))
    its = e["details"]["iterations"]
    assert its[0]["gamma"] == pytest.approx(_entry(data, phase, "hinf")["continuous"]["gamma"])
    CL, CLd, dt = _loops(data, phase, "mu")
    n = e["plant"]["partition"]["nu"]
    N = SS(CL.A, CL.B, CL.C, CL.D)
    w = np.logspace(-7, 9, 4000)
    mu, d = mu_frequency_sweep(N, n, w)
    assert mu.max() == pytest.approx(e["continuous"]["mu_peaks"][-1], rel=2e-3)
    k = int(np.argmax(mu))
    assert mu_lower_bound(N.freqresp(w[k:k + 1])[0], n, d[k]) == pytest.approx(mu[k],
                                                                               rel=1e-6)
    Nd = SS(CLd.A, CLd.B, CLd.C, CLd.D, dt)
    mud, _ = mu_frequency_sweep(Nd, n, np.linspace(1e-6, np.pi / dt, 3000))
    assert mud.max() == pytest.approx(e["mu_peaks"][-1], rel=5e-3)


@pytest.mark.parametrize("phase,method", CASES)
def test_reduction_within_stated_bound(design, phase, method):
    from uarm_control.synthesis.discretize import d2c_tustin
    from uarm_control.synthesis.lti import SS
    data, _ = design
    e = _entry(data, phase, method)
    dg = e["digital"]
    red = dg["reduction"]
    K = ss_from(e["controller"])
    # floating-point floor: the mixed controllers have DC gains ~1e6 (near-integrator)
    floor = 1e-9 * control.system_norm(K, "inf")
    assert red["error_hinf"] <= red["error_bound_hinf"] * (1 + 1e-6) + floor
    assert (dg["route"] == "direct-discrete") == ((phase, method) in DIRECT_DISCRETE)
    if dg["route"] == "direct-discrete":
        # no Tustin round trip to check: the exported controller is the direct design itself
        direct = dg["direct"]
        assert direct["stable"] and len(e["discrete_controller"]["A"]) == direct["order"]
        assert e["gamma"] == direct["gamma"] and e["hinf_norm"] == pytest.approx(direct["hinf_norm"], rel=1e-3)
        return
    assert dg["route"] == "reduction+tustin"
    Kd = ss_from(e["discrete_controller"], e["discrete_controller"]["dt"])
    Kr = d2c_tustin(SS(Kd.A, Kd.B, Kd.C, Kd.D, Kd.dt), dg["prewarp"])
    diff = K - control.ss(Kr.A, Kr.B, Kr.C, Kr.D)
    err = control.system_norm(diff, "inf")
    # the discrete pole of W_e's 1e-4 rad/s mode is 1 - 1e-7: the Tustin round trip of the DC
    # gain is accurate to ~1e-9 relative, hence a coarser floor here
    floor_rt = 1e-8 * control.system_norm(K, "inf")
    assert err <= red["error_bound_hinf"] * (1 + 1e-6) + floor_rt
    assert err == pytest.approx(red["error_hinf"], rel=1e-3, abs=floor_rt)
    assert len(Kr.A) == red["order_after"]
    assert np.all(np.abs(np.linalg.eigvals(Kr.A)) <= red["cutoff_rad_s"] * (1 + 1e-9))


def test_round_trip_and_typed_loader(design, tmp_path):
    data, path = design
    again = read_design_file(path)
    assert again == data
    out = tmp_path / "copy.json"
    write_design_file(out, data)
    assert json.loads(out.read_text()) == data
    for p, m in CASES:
        c = load_discrete_controller(path, p, m, dt=1e-3)
        K = _entry(data, p, m)["discrete_controller"]
        np.testing.assert_array_equal(c.A, np.asarray(K["A"], float).reshape(c.A.shape))
        np.testing.assert_array_equal(c.D, np.asarray(K["D"], float))
        assert c.dt == K["dt"] and c.n == (1 if p == 1 else 2)
        assert c.controlled_joints == (("joint2",) if p == 1 else ("joint1", "joint3"))
        run = DiscreteControllerRunner(c)
        x = np.zeros(c.order)
        for k in range(5):
            y = np.full(c.n, 0.01 * (k + 1))
            u_ref = c.C @ x + c.D @ y
            x = c.A @ x + c.B @ y
            np.testing.assert_allclose(robust_correction(run, y), -u_ref)
    with pytest.raises(DesignFileError, match="designed for dt"):
        load_discrete_controller(path, 1, "hinf", dt=2e-3)
    with pytest.raises(DesignFileError, match="not designed"):
        load_discrete_controller(path, 1, "chen_hinf")


def test_bad_files_are_rejected_and_writes_are_atomic(design, tmp_path):
    data, _ = design
    bad = copy.deepcopy(data)
    del bad["phases"]["1"]["methods"]["hinf"]["gamma"]
    target = tmp_path / "d.json"
    write_design_file(target, data)
    before = target.read_bytes()
    with pytest.raises(DesignFileError, match="missing keys"):
        write_design_file(target, bad)
    assert target.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["d.json"]          # no temporary left behind
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(DesignFileError, match="not valid JSON"):
        read_design_file(tmp_path / "broken.json")
    with pytest.raises(DesignFileError, match="does not exist"):
        read_design_file(tmp_path / "missing.json")


def test_cli_errors_and_module_entry(tmp_path):
    from uarm_control.cli.design import main
    assert main(["--json", str(tmp_path / "x.json"), "--dt", "-1", "--quiet"]) == 2
    assert not (tmp_path / "x.json").exists()
    r = subprocess.run([sys.executable, "-m", "uarm_control.cli.design", "--help"],
                       capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, PYTHONPATH=os.getcwd()))
    assert r.returncode == 0 and "--json" in r.stdout and "--figures" in r.stdout
