"""Mixed H2/H∞ (Bernstein–Haddad) checked with independent quantities."""
import numpy as np
import pytest

from uarm_control.synthesis.discretize import c2d_zoh, sampled_data_norms
from uarm_control.synthesis.generalized_plant import build_generalized_plant
from uarm_control.synthesis.h2 import h2syn
from uarm_control.synthesis.hinf import hinf_central, hinfsyn
from uarm_control.synthesis.lti import is_stable, lft_lower
from uarm_control.synthesis.mixed import (
    MixedProblem,
    auxiliary_cost,
    bernstein_haddad,
    lmi_mixed_h2hinf,
    mixed_plant_h2,
    mixed_plant_hinf,
)
from uarm_control.synthesis.norms import h2_norm, hinf_norm, sigma_max
from uarm_control.synthesis.pipeline import seed_mixed_weights
from uarm_control.synthesis.weights import seed_phase_parameters

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker.
pytestmark = pytest.mark.xdist_group("synthesis_mixed")


def _problem(phase):
    plant = build_generalized_plant(seed_phase_parameters(phase))
    b = plant.blocks()
    E1, E2 = seed_mixed_weights(phase)
    return MixedProblem(b["A"], b["B1"], b["B2"], b["C2"], b["D21"], E1, E2, 0.1), plant.nu


@pytest.fixture(scope="module")
def phase1():
    pb, n = _problem(1)
    g_opt = hinfsyn(mixed_plant_hinf(pb), n, n, margin=0.0).gamma_opt
    gamma = 1.5 * g_opt
    return pb, n, gamma, bernstein_haddad(pb, gamma)


#: Seed 000 after Table 4, phase 2, as printed: ``E2 = [0 0 10]ᵀ`` (typed from the paper).
PRINTED_PHASE2_E2 = (0.0, 0.0, 10.0)


def test_repaired_phase2_weights_are_consistent():
    E1, E2 = seed_mixed_weights(2)
    assert E1.shape == (4, 8) and E2.shape == (4, 2)
    assert np.allclose(E1.T @ E2, 0)
    assert np.linalg.eigvalsh(E2.T @ E2).min() > 0
    # issue 20: the default magnitude is the printed one; only the shape is repaired (two inputs need
    # two columns, R2 = E2ᵀE2 > 0 and E1ᵀE2 = 0 need the added row): E2ᵀE2 = 10² I₂
    printed = max(PRINTED_PHASE2_E2)
    np.testing.assert_array_equal(E2, [[0, 0], [0, 0], [printed, 0], [0, printed]])
    np.testing.assert_array_equal(E2.T @ E2, printed ** 2 * np.eye(2))
    # the reading used before (0.01, phase 1's magnitude) only when asked for
    np.testing.assert_array_equal(seed_mixed_weights(2, 0.01)[1], [[0, 0], [0, 0], [0.01, 0], [0, 0.01]])
    E1p, E2p = seed_mixed_weights(1)
    np.testing.assert_array_equal(E1p, [[1, 0, 0, -1], [0, 0, 0, 0]])
    np.testing.assert_array_equal(E2p, [[0], [0.01]])


def test_constraint_stability_and_cost_ordering(phase1):
    pb, n, gamma, r = phase1
    cl_inf = lft_lower(mixed_plant_hinf(pb), r.K, n, n)
    cl_2 = lft_lower(mixed_plant_h2(pb), r.K, n, n)
    assert is_stable(cl_inf)
    w = np.logspace(-7, 8, 6000)
    assert sigma_max(cl_inf, w).max() <= gamma * (1 + 1e-9)   # dense grid
    assert hinf_norm(cl_inf) <= gamma * (1 + 1e-9)
    J = h2_norm(cl_2) ** 2
    J_h2 = h2_norm(lft_lower(mixed_plant_h2(pb), h2syn(mixed_plant_h2(pb), n, n), n, n)) ** 2
    K_c = hinf_central(mixed_plant_hinf(pb), n, n, gamma)
    J_c = h2_norm(lft_lower(mixed_plant_h2(pb), K_c, n, n)) ** 2
    assert J_h2 <= J <= J_c
    # the B&H bound from the coupled equations equals the one recomputed from the closed loop
    # (stabilising solution of the closed-loop Riccati equation), and bounds the true cost
    assert r.aux_cost == pytest.approx(auxiliary_cost(pb, r.K, gamma), rel=1e-6)
    assert J <= r.aux_cost
    assert max(r.residuals.values()) < 1e-10
    assert np.linalg.eigvalsh(r.Phat).min() >= -1e-9 * np.abs(r.Phat).max()


def test_seed_form_of_equation_16_holds(phase1):
    """Our residuals are in the general form; the seed's printed form must hold too."""
    pb, n, gamma, r = phase1
    lam = 1 / gamma ** 2
    R1, R2 = pb.E1.T @ pb.E1, pb.E2.T @ pb.E2
    Sig = pb.B2 @ np.linalg.solve(R2, pb.B2.T)
    S = np.linalg.inv(np.eye(pb.n) + pb.beta ** 2 * lam * r.Qhat @ r.P)
    Abar = pb.A + lam * (r.Q + r.Qhat) @ R1
    F16 = Abar.T @ r.P + r.P @ Abar + R1 - S.T @ r.P @ Sig @ r.P @ S
    assert np.linalg.norm(F16) <= 1e-8 * (1 + np.linalg.norm(r.P) * np.linalg.norm(pb.A))
    # and eq. 17 with the missing Sigma restored
    AQ = pb.A - Sig @ r.P @ S + lam * r.Q @ R1
    Bk = r.K.B
    F17 = AQ @ r.Qhat + r.Qhat @ AQ.T + lam * r.Qhat @ (R1 + pb.beta ** 2 * S.T @ r.P @ Sig
                                                         @ r.P @ S) @ r.Qhat + Bk @ Bk.T
    assert np.linalg.norm(F17) <= 1e-8 * (1 + np.linalg.norm(r.Qhat) * np.linalg.norm(pb.A))


def _aux_gradient(pb, K, gamma):
    """Gradient of the auxiliary cost tr(Q̃R̃) w.r.t. (A_k, B_k, C_k), from the closed loop only.

    Lagrangian L = tr(Q̃R̃) + tr(P̃ (ÃQ̃ + Q̃Ãᵀ + γ⁻² Q̃R̃∞Q̃ + D̃D̃ᵀ)); Q̃ is the stabilising
    solution of the closed-loop Riccati equation, P̃ the adjoint Lyapunov solution
    (Ã + γ⁻²Q̃R̃∞)ᵀP̃ + P̃(Ã + γ⁻²Q̃R̃∞) + R̃ = 0.  Derivatives by matrix calculus on the
    closed-loop blocks (no use of the coupled equations).
    """
    import scipy.linalg as sla

    from uarm_control.synthesis.riccati import ric
    n = pb.n
    A, B1, B2, C2, D21 = pb.A, pb.B1, pb.B2, pb.C2, pb.D21
    E1, E2, b = pb.E1, pb.E2, pb.beta
    At = np.block([[A, B2 @ K.C], [K.B @ C2, K.A]])
    Dt = np.vstack([B1, K.B @ D21])
    Et = np.hstack([E1, E2 @ K.C])
    Ei = np.hstack([E1, b * E2 @ K.C])
    Rt, Ri = Et.T @ Et, Ei.T @ Ei
    Qt = ric(At.T, Ri / gamma ** 2, Dt @ Dt.T).X
    F = At + Qt @ Ri / gamma ** 2
    Pt = sla.solve_continuous_lyapunov(F.T, -Rt)
    PQ = Pt @ Qt
    M = Qt @ Pt @ Qt
    gA = 2 * PQ[n:, n:]
    gB = 2 * (PQ[n:, :n] @ C2.T + Pt[n:, :n] @ B1 @ D21.T + Pt[n:, n:] @ K.B @ D21 @ D21.T)
    R2, R2i, N = E2.T @ E2, b ** 2 * E2.T @ E2, E1.T @ E2
    gC = 2 * (B2.T @ PQ[:n, n:] + N.T @ Qt[:n, n:] + R2 @ K.C @ Qt[n:, n:]
              + (b * N.T @ M[:n, n:] + R2i @ K.C @ M[n:, n:]) / gamma ** 2)
    return gA, gB, gC


def test_controller_is_a_stationary_point_of_the_auxiliary_cost(phase1):
    """Gradient of the B&H bound vanishes at our controller, not at another feasible one."""
    pb, n, gamma, r = phase1
    g_opt = gamma / 1.5
    other = bernstein_haddad(pb, 1.25 * g_opt).K       # feasible at gamma, not optimal for it

    def rel_grad(K):
        gA, gB, gC = _aux_gradient(pb, K, gamma)
        # invariant scaling: <grad, K> has the units of the cost
        s = (np.abs(np.sum(gA * K.A)) + np.abs(np.sum(gB * K.B)) + np.abs(np.sum(gC * K.C)))
        return s / auxiliary_cost(pb, K, gamma)

    assert rel_grad(r.K) < 1e-5
    assert rel_grad(other) > 1e-2


def test_large_gamma_recovers_lqg():
    pb, n = _problem(1)
    r = bernstein_haddad(pb, 1e5)
    P2 = mixed_plant_h2(pb)
    J = h2_norm(lft_lower(P2, r.K, n, n))
    J_lqg = h2_norm(lft_lower(P2, h2syn(P2, n, n), n, n))
    assert J == pytest.approx(J_lqg, rel=1e-6)


def test_lmi_cross_check_continuous_and_delta_discrete(phase1):
    pb, n, gamma, r = phase1
    P2, Pi = mixed_plant_h2(pb), mixed_plant_hinf(pb)
    lm = lmi_mixed_h2hinf(pb, gamma)
    cli = lft_lower(Pi, lm.K, n, n)
    assert is_stable(cli) and hinf_norm(cli) <= gamma * (1 + 1e-4)
    J_lmi = h2_norm(lft_lower(P2, lm.K, n, n)) ** 2
    J_lqg = h2_norm(lft_lower(P2, h2syn(P2, n, n), n, n)) ** 2
    assert J_lqg <= J_lmi <= lm.h2_bound ** 2 * (1 + 1e-6)
    dt = 1e-3
    P2d, Pid = c2d_zoh(P2, dt), c2d_zoh(Pi, dt)
    nw, nz = pb.B1.shape[1], pb.E1.shape[0]
    pbd = MixedProblem(P2d.A, P2d.B[:, :nw], P2d.B[:, nw:], P2d.C[nz:], P2d.D[nz:, :nw],
                       pb.E1, pb.E2, pb.beta)
    lmd = lmi_mixed_h2hinf(pbd, gamma, dt=dt)
    sd = sampled_data_norms(Pid, lmd.K, n, n)
    assert sd.stable and sd.hinf <= gamma * (1 + 1e-4)
    sd2 = sampled_data_norms(P2d, lmd.K, n, n)
    assert sd2.h2 ** 2 <= lmd.h2_bound ** 2 * (1 + 1e-4)
