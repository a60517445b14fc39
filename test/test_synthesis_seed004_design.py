"""Seed 004's designs K, K̂ of problems (14) and (22) with the seed's W_P (slow pole 0.001) against
independent facts: an independent joint (eqs. 15–17), slycot's H∞ norm, the Riccati γ_opt,
eigenvalue sweeps over the stiffness k, loop formulas on the printed weights, and round-off."""
from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg as sla
from _seed004_common import seed004_design

from uarm_control import seed004
from uarm_control.contract import LMI_HINF, LMI_HINF_NOMINAL
from uarm_control.synthesis.hinf import hinfsyn
from uarm_control.synthesis.lti import SS, lft_lower
from uarm_control.synthesis.seed004 import JointParameters, Weights, generalized_plant, lmi_hinf_synthesis
from uarm_control.synthesis.seed004.analysis import BISECT, DECAY, RECENTER, closed_loop_response, default_omega
from uarm_control.synthesis.seed004.conditioning import shifted_plant
from uarm_control.synthesis.seed004.design_file import exported_controller, load_seed004_controller
from uarm_control.synthesis.seed004.plant import performance_weight

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker
#: (with the other seed-004 files: one design).
pytestmark = pytest.mark.xdist_group("seed004")

P = seed004.TABLE_1
K_NOMINAL = seed004.ALPHA * P["k_high"] + seed004.BETA * P["k_low"]           # eq. 1b
K_BAR = seed004.ALPHA * P["k_high"] - seed004.BETA * P["k_low"]               # eq. 1c


def _independent_A(k):
    Ja, Jm, d, fm = P["J_a"], P["J_m"], P["d"], P["f_m"]
    Mi = np.linalg.inv(np.diag([Ja, Jm]))
    K = np.array([[k, -k], [-k, k]])
    Dm = np.array([[d, -d], [-d, d + fm]])
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K, -Mi @ Dm]])


def _loop_A(K: SS, k: float) -> np.ndarray:
    """The joint at stiffness k with u = K(−q_m): the closed loop's A (independent plant)."""
    A, B, C = _independent_A(k), np.array([[0], [0], [0], [1 / P["J_m"]]]), np.array([[0.0, 1.0, 0.0, 0.0]])
    return np.block([[A - B @ K.D @ C, B @ K.C], [-K.B @ C, K.A]])


def _max_re(K: SS, k: float) -> float:
    return float(np.max(np.linalg.eigvals(_loop_A(K, k)).real))


def _stable_k_interval(K: SS) -> tuple[float, float]:
    """(k₋, k₊) around the nominal k with a stable loop, by bisection on eigenvalues (k₋ ≥ 0)."""
    assert _max_re(K, K_NOMINAL) < 0
    ends = []
    for far in (0.0, 1e4):
        if _max_re(K, far + (1e-9 if far == 0 else 0)) < 0:
            ends.append(far)
            continue
        lo, hi = K_NOMINAL, far
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _max_re(K, mid) < 0 else (lo, mid)
        ends.append(0.5 * (lo + hi))
    return ends[0], ends[1]


@pytest.fixture(scope="module")
def designs():
    """Problem (14)'s K, K̂ and problem (22)'s (attempts, designs): one design per session."""
    d14, p22, _ = seed004_design()
    return d14, p22


def _all(designs):
    d14, (_, d22) = designs
    return [("14", m, d) for m, d in d14.items()] + [("22", m, d) for m, d in d22.items()]


def test_problem_22_is_solved_with_and_without_14d(designs):
    attempts, solved = designs[1]
    assert [a["robust_lmi_14d"] for a in attempts] == [True, False]
    assert all(a["solved"] and a["error"] is None and a["gamma"] > 0 for a in attempts), attempts
    assert set(solved) == {LMI_HINF, LMI_HINF_NOMINAL}


def test_khat_gamma_close_to_riccati_optimum(designs):
    d = designs[0][LMI_HINF_NOMINAL]
    g_opt = hinfsyn(shifted_plant(d.gp.P, 4), 1, 1, check=False).gamma_opt
    assert d.gamma >= d.gp.weights.W_T            # W_T·|T(0)| = W_T bounds ‖W_T T‖ (integrator in the loop)
    assert g_opt <= d.gamma * (1 + 1e-3) and d.gamma < 1.05 * g_opt


def test_gamma_is_slycots_hinf_norm_and_the_rows_are_not_below_it(designs):
    """γ against SLICOT's AB13DD (an independent algorithm); each row's norm is at least what
    AB13DD and the level-set iteration find for that row (both lose the W_P S plateau: lower
    bounds) and at most γ."""
    from uarm_control.synthesis.norms import hinf_norm
    for problem, method, d in _all(designs):
        cl = lft_lower(d.gp.P, d.K, 1, 1)
        assert d.gamma == pytest.approx(control.norm(control.ss(cl.A, cl.B, cl.C, cl.D), p="inf"), rel=1e-5)
        for i, name in enumerate(d.gp.z_names):
            row = SS(cl.A, cl.B, cl.C[i:i + 1], cl.D[i:i + 1])
            lower = max(control.norm(control.ss(row.A, row.B, row.C, row.D), p="inf"), hinf_norm(row))
            assert lower * (1 - 1e-6) <= d.channels[name] <= d.gamma * (1 + 1e-9), (problem, method, name)


def test_problem_22_meets_its_constraints_and_beats_14_on_its_objective(designs):
    d14, (_, d22) = designs
    for method, d in d22.items():
        assert d.channels["M_S S"] < 1 and d.channels["W_u K S"] < 1 and d.channels["W_T T"] < 1, d.channels
        assert d.channels["W_P S"] <= d.lmi.gamma_solver * (1 + 1e-6)
        # (14)'s certificate at γ < 1 is one of (22): the relaxation can only do better on W_P S
        assert d.lmi.gamma_min <= d14[method].lmi.gamma_min * (1 + 1e-3)
        assert d.channels["W_P S"] < d14[method].channels["W_P S"]


def test_robust_k_pays_in_performance_and_satisfies_14d(designs):
    for d in (designs[0], designs[1][1]):
        K, Kh = d[LMI_HINF], d[LMI_HINF_NOMINAL]
        assert K.gamma > Kh.gamma
        assert K.peaks["rs_peak"] < 1.0 / seed004.KAPPA      # (14d) with κ L at level 1: |N11| < 1/κ


def test_k_stabilizes_the_stiffness_range_and_khat_does_not(designs):
    ks = np.linspace(P["k_low"], P["k_high"], 50)
    for d in (designs[0], designs[1][1]):
        assert all(_max_re(d[LMI_HINF].K, k) < 0 for k in ks)
        assert not all(_max_re(d[LMI_HINF_NOMINAL].K, k) < 0 for k in ks)


def test_real_mu_is_the_eigenvalue_boundary_over_k(designs):
    """The real-δ peak is 1/|δ*| of the nearest k at which the loop's eigenvalues cross (no frequency
    response involved); every controller loses stability at k = 0 at the latest (the arm decouples),
    so the peak is at least k̄/k."""
    for problem, method, d in _all(designs):
        lo, hi = _stable_k_interval(d.K)
        delta = min(abs(lo - K_NOMINAL), abs(hi - K_NOMINAL)) / K_BAR
        real = d.peaks["rs_real_peak"]
        assert real == pytest.approx(1.0 / delta, rel=1e-6), (problem, method, lo, hi)
        assert real >= K_BAR / K_NOMINAL * (1 - 1e-9)
        assert real <= d.peaks["rs_peak"] * (1 + 1e-9)                # real δ ⊂ complex δ
        assert d.peaks["stiffness_interval"]["k"][0] == pytest.approx(lo, rel=1e-6, abs=1e-6)


def test_robust_stability_as_the_seed_claims_for_real_delta(designs):
    for d in (designs[0], designs[1][1]):
        assert d[LMI_HINF].peaks["rs_real_peak"] < 1.0                  # seed Fig. 4: K below 0 dB
        assert d[LMI_HINF_NOMINAL].peaks["rs_real_peak"] > 1.0          # K̂ above


def test_the_robust_performance_bound_for_real_delta_is_reached_by_a_stiffness(designs):
    """μ_RP with real δ (D–G upper bound) against max over real δ ∈ [−1, 1] of ‖F_u(N, δ)‖ (a
    lower bound from actual stiffnesses k(δ), loop formulas): within 1 %."""
    for problem, method, d in _all(designs):
        if d.peaks["rs_real_peak"] >= 1.0:
            continue                      # not robustly stable: RP is not meaningful
        w = default_omega(1500)
        F = closed_loop_response(d.gp, d.K, w)
        worst = 0.0
        for delta in np.linspace(-1.0, 1.0, 81):
            Fu = F[:, 1:, 1] + F[:, 1:, 0] * (delta * F[:, 0, 1] / (1 - delta * F[:, 0, 0]))[:, None]
            worst = max(worst, float(np.linalg.norm(Fu, axis=1).max()))
        rp = d.peaks["RP_real"]["peak"]
        assert worst <= rp * (1 + 1e-6) and rp <= 1.01 * worst, (problem, method, worst, rp)
        assert rp <= d.peaks["RP"]["peak"] * (1 + 1e-9)


def test_the_exported_controller(designs):
    """Order 6 (the seed's n_K): the fast mode residualized and the two cancellations of W_I's zeros
    removed; W_I's double pole (the integrator) kept; DC gain exact; sampled loops stable."""
    d14, p22 = designs
    w = np.logspace(-5, 4, 400)
    for _problem, method, d in _all(designs):
        ex = exported_controller(d.lmi.K_tilde, d.gp.weights.W_I, 1e-3)
        Kr = ex.K
        assert Kr.nx == seed004.PRINTED_CONTROLLER_ORDER and d.K.nx == 9
        poles = np.linalg.eigvals(Kr.A)
        np.testing.assert_allclose(np.real(np.poly(poles[np.argsort(np.abs(poles))[:2]])), [1.0, 0.002, 1e-6],
                                   rtol=1e-6)                # W_I's double pole, kept
        dc = lambda K: float((K.D - K.C @ np.linalg.solve(K.A, K.B))[0, 0])     # noqa: E731
        W_I = d.gp.weights.W_I
        # K(0) = K̃(0) W_I(0): W_I(0) = 7.5·10⁷ and K̃ has a zero near s = −2·10⁻⁴, so K(0) moves with the
        # last digits of any realization (measured ≤ 0.2 %); the residualizations keep it otherwise
        assert dc(Kr) == pytest.approx(dc(d.lmi.K_tilde) * dc(W_I), rel=1e-2)
        full = d.lmi.K_tilde.freqresp(w)[:, 0, 0] * W_I.freqresp(w)[:, 0, 0]
        # the two removed states are negligible (a-priori bound 2Σσ against K's gain) ...
        assert ex.removed_cancelled == 2 and ex.removed_fast == 1 and ex.bound < 1e-3 * np.abs(full).max()
        # ... and the exported loop keeps the full one's figures (γ by slycot's AB13DD)
        cl = lft_lower(d.gp.P, Kr, 1, 1)
        assert control.norm(control.ss(cl.A, cl.B, cl.C, cl.D), p="inf") < 1.1 * d.gamma
        assert all(_max_re(Kr, k) < 0 for k in np.linspace(P["k_low"], P["k_high"], 20)) == (method == LMI_HINF)
    path = seed004_design()[2]
    for problem in ("14", "22"):
        c = load_seed004_controller(path, LMI_HINF, dt=1e-3, problem=problem)
        assert c.A.shape == (6, 6) and c.dt == 1e-3
        # independent sampled-data check: ZOH joint at k_low and k_high, u = K_d(−q_m)
        for k in (P["k_low"], P["k_high"]):
            A = _independent_A(k)
            B = np.array([[0], [0], [0], [1 / P["J_m"]]])
            E = sla.expm(np.block([[A, B], [np.zeros((1, 5))]]) * 1e-3)
            Ad, Bd, C = E[:4, :4], E[:4, 4:], -np.array([[0.0, 1.0, 0.0, 0.0]])
            Acl = np.block([[Ad + Bd @ c.D @ C, Bd @ c.C], [c.B @ C, c.A]])
            assert np.max(np.abs(np.linalg.eigvals(Acl))) < 1.0
    with pytest.raises(Exception, match="dt"):
        load_seed004_controller(path, LMI_HINF, dt=2e-3)
    with pytest.raises(Exception, match="problem"):
        load_seed004_controller(path, LMI_HINF, dt=1e-3, problem="13")


def _perturbed(rel: float, seed: int) -> JointParameters:
    base = JointParameters()
    signs = np.random.default_rng(seed).choice([-1.0, 1.0], 6)
    names = ("J_a", "J_m", "k_high", "k_low", "d", "f_m")
    return JointParameters(**{n: getattr(base, n) * (1 + rel * s) for n, s in zip(names, signs)})


#: round-off variants: the solver's tolerances (default 1e-8) and the data at 1e-9 … 1e-12
VARIANTS = {"tolerances 1e-9": (None, {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9}),
            "data 1e-10": (1e-10, None), "data 1e-12": (1e-12, None),
            "data 1e-9, tolerances 3e-8": (1e-9, {"tol_gap_abs": 3e-8, "tol_gap_rel": 3e-8, "tol_feas": 3e-8})}


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_round_off_does_not_flip_the_recovered_controller(designs, variant):
    """K (with 14d, the controller that flipped) and in the first variant K̂: stable with the certified
    margin (eigenvalues of an independent loop), with the same γ (slycot's AB13DD) and μ_RS to the
    solver's reproducibility (measured spread over 1e-10 data perturbations: ≤ 2.6 %), under tolerance
    and data perturbations at round-off level."""
    rel, settings = VARIANTS[variant]
    gp = generalized_plant(_perturbed(rel, seed=len(variant))) if rel else designs[0][LMI_HINF].gp
    for method, robust in ((LMI_HINF, True), (LMI_HINF_NOMINAL, False))[:2 if variant == list(VARIANTS)[0] else 1]:
        ref = designs[0][method]
        res = lmi_hinf_synthesis(gp, robust=robust, kappa=seed004.KAPPA, decay=DECAY, recenter=RECENTER,
                                 solver_settings=settings, bisect=BISECT)
        assert _max_re(res.K, K_NOMINAL) < -0.5 * DECAY
        cl = lft_lower(ref.gp.P, res.K, 1, 1)
        gamma = control.norm(control.ss(cl.A, cl.B, cl.C, cl.D), p="inf")        # slycot's AB13DD
        mu = np.abs(closed_loop_response(ref.gp, res.K, default_omega(1500))[:, 0, 0]).max()
        assert gamma == pytest.approx(ref.gamma, rel=0.03), (method, gamma, ref.gamma)
        assert mu == pytest.approx(ref.peaks["rs_peak"], rel=0.03), (method, mu)


def test_the_synthesis_plant_restricts_augws_relaxation():
    """With W_P's pole at 0.01 the LMI solves on augw's plant directly too: (14) with 14d on the
    synthesis plant (W_I in the controller) certifies no lower γ than on augw's plant (it is a
    restriction of it)."""
    direct = generalized_plant(weights=Weights(performance_weight(slow_pole=0.01)))   # no split
    split = generalized_plant(weights=Weights.seed(slow_pole=0.01))
    g = {name: lmi_hinf_synthesis(gp, robust=True, kappa=seed004.KAPPA, decay=DECAY, recenter=None).gamma_min
         for name, gp in (("direct", direct), ("split", split))}
    assert g["split"] >= g["direct"] * (1 - 1e-3), g
