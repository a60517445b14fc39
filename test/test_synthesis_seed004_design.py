"""Seed 004's designs K, K̂ (problem (14), W_P slow pole 0.01: assumptions F9) against
independent facts: an independent plant (eqs. 15–17), the Riccati γ_opt, the seed's claims."""
from __future__ import annotations

import numpy as np
import pytest

from uarm_control import seed004
from uarm_control.contract import LMI_HINF, LMI_HINF_NOMINAL
from uarm_control.synthesis.hinf import hinfsyn
from uarm_control.synthesis.lti import SS, is_stable, lft_lower
from uarm_control.synthesis.seed004.analysis import (
    default_omega,
    design_seed004,
    mu_curves,
)
from uarm_control.synthesis.seed004.conditioning import shifted_plant
from uarm_control.synthesis.seed004.design_file import (
    load_seed004_controller,
    residualize_above_nyquist,
    seed004_design_to_dict,
    write_seed004_design,
)

P = seed004.TABLE_1


def _independent_A(k):
    Ja, Jm, d, fm = P["J_a"], P["J_m"], P["d"], P["f_m"]
    Mi = np.linalg.inv(np.diag([Ja, Jm]))
    K = np.array([[k, -k], [-k, k]])
    Dm = np.array([[d, -d], [-d, d + fm]])
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K, -Mi @ Dm]])


def _stable_on(K, k):
    G = SS(_independent_A(k), np.array([[0], [0], [0], [1 / P["J_m"]]]),
           -np.array([[0.0, 1.0, 0.0, 0.0]]), np.zeros((1, 1)))     # y = −q_m
    return is_stable(lft_lower(G, K, 1, 1))


@pytest.fixture(scope="module")
def designs():
    return design_seed004(omega=default_omega(1500))


def test_khat_gamma_close_to_riccati_optimum(designs):
    d = designs[LMI_HINF_NOMINAL]
    g_opt = hinfsyn(shifted_plant(d.gp.P, 4), 1, 1, check=False).gamma_opt
    # W_T·|T(0)| = W_T is a lower bound of ‖W_T T‖ (integrator in the loop)
    assert d.gamma >= d.gp.weights.W_T
    assert g_opt <= d.gamma * (1 + 1e-3) and d.gamma < 1.1 * g_opt


def test_robust_k_pays_in_performance_and_satisfies_14d(designs):
    K, Kh = designs[LMI_HINF], designs[LMI_HINF_NOMINAL]
    assert K.gamma > Kh.gamma
    # (14d) with κ L at level 1: |N11| < 1/κ at every frequency
    assert K.peaks["RS"]["peak"] < 1.0 / seed004.KAPPA


def test_k_stabilizes_50_stiffnesses_and_khat_does_not(designs):
    ks = np.linspace(P["k_low"], P["k_high"], 50)
    assert all(_stable_on(designs[LMI_HINF].K, k) for k in ks)
    assert not all(_stable_on(designs[LMI_HINF_NOMINAL].K, k) for k in ks)


def test_rs_mu_of_khat_exceeds_one(designs):
    assert designs[LMI_HINF_NOMINAL].peaks["RS"]["peak_db"] > 10.0       # seed: ≈ 15 dB


def test_order6_sampled_k_meets_seed_rs_claim_and_runs_at_1khz(designs, tmp_path):
    d = designs[LMI_HINF]
    Kr = residualize_above_nyquist(d.K, 1e-3)
    assert Kr.nx == seed004.PRINTED_CONTROLLER_ORDER
    w = default_omega(1500)
    assert np.all(mu_curves(d.gp, Kr, w)["RS"] < 1.0)                  # seed Fig. 4
    assert all(_stable_on(Kr, k) for k in np.linspace(P["k_low"], P["k_high"], 50))
    path = write_seed004_design(tmp_path / "d.json", seed004_design_to_dict(designs, 1e-3, 0.01))
    c = load_seed004_controller(path, LMI_HINF, dt=1e-3)
    assert c.A.shape == (6, 6) and c.dt == 1e-3
    # independent sampled-data check: ZOH joint at k_low and k_high, u = K_d(−q_m)
    import scipy.linalg as sla
    for k in (P["k_low"], P["k_high"]):
        A = _independent_A(k)
        B = np.array([[0], [0], [0], [1 / P["J_m"]]])
        E = sla.expm(np.block([[A, B], [np.zeros((1, 5))]]) * 1e-3)
        Ad, Bd, C = E[:4, :4], E[:4, 4:], -np.array([[0.0, 1.0, 0.0, 0.0]])
        Acl = np.block([[Ad + Bd @ c.D @ C, Bd @ c.C], [c.B @ C, c.A]])
        assert np.max(np.abs(np.linalg.eigvals(Acl))) < 1.0
    with pytest.raises(Exception, match="dt"):
        load_seed004_controller(path, LMI_HINF, dt=2e-3)
