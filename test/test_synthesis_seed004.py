"""Seed 004's uncertain model, generalized plant and LMI synthesis, against independent facts."""
from __future__ import annotations

import control
import numpy as np
import pytest

from uarm_control import seed004
from uarm_control.models.flexible_joint import FlexibleJointModel
from uarm_control.synthesis.lti import SS, is_stable, lft_lower
from uarm_control.synthesis.norms import hinf_norm
from uarm_control.synthesis.seed004 import (
    LmiInfeasibleError,
    StiffnessUncertainty,
    Weights,
    generalized_plant,
    linearized_joint,
    lmi_hinf_synthesis,
    uncertain_joint,
)

P = seed004.TABLE_1


def _independent_A(k: float) -> np.ndarray:
    """Eqs. 15–17 linearised by hand: x = (q_a, q_m, qd_a, qd_m)."""
    Ja, Jm, d, fm = P["J_a"], P["J_m"], P["d"], P["f_m"]
    M = np.diag([Ja, Jm])
    K = np.array([[k, -k], [-k, k]])
    Dm = np.array([[d, -d], [-d, d + fm]])
    Mi = np.linalg.inv(M)
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K, -Mi @ Dm]])


def _benign_plant():
    """The seed's loop with a first-order W_P = (s + 1)/(2 (s + 0.1)) (solvable in seconds; the
    seed's third-order W_P defeats CLARABEL and SCS, see docs/seed004.md)."""
    W = SS([[-0.1]], [[1.0]], [[0.45]], [[0.5]])
    return generalized_plant(weights=Weights(W))


def test_uncertainty_numbers_match_the_seed():
    unc = StiffnessUncertainty()
    from uarm_control.synthesis.seed004.plant import JointParameters
    p = JointParameters()
    assert unc.nominal(p) == pytest.approx(P["k_high"], rel=1e-4)
    assert unc.spread(p) == pytest.approx(seed004.PRINTED_K_BAR, abs=0.01)
    lo, hi = unc.k_range(p)
    assert (lo, hi) == pytest.approx(seed004.PRINTED_K_RANGE, abs=0.01)


def test_linearization_matches_finite_difference_of_the_nonlinear_model():
    model = FlexibleJointModel()
    p = model.parameters
    x0 = np.array([0.0, 1.5 * p.Psi, 0.1, -0.2])      # |Δq| > Ψ: the k_high segment
    u0 = 0.3

    def f(x, u):
        M, bias = model.mass_matrix_and_bias(x[:2], x[2:])
        qdd = np.linalg.solve(M, np.array([0.0, u]) - bias)
        return np.concatenate([x[2:], qdd])

    h = 1e-7
    J = np.column_stack([(f(x0 + h * e, u0) - f(x0 - h * e, u0)) / (2 * h) for e in np.eye(4)])
    Bfd = (f(x0, u0 + h) - f(x0, u0 - h)) / (2 * h)
    G = linearized_joint(p.k_high)
    np.testing.assert_allclose(G.A, J, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(G.B[:, 0], Bfd, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(G.A, _independent_A(p.k_high), rtol=1e-12)


def test_rank_one_uncertainty_reproduces_A_of_k():
    G, L, R = uncertain_joint()
    unc = StiffnessUncertainty()
    from uarm_control.synthesis.seed004.plant import JointParameters
    p = JointParameters()
    for k in (P["k_low"], 50.0, P["k_high"], 183.0):
        delta = unc.delta(k, p)
        np.testing.assert_allclose(G.A + delta * L @ R, _independent_A(k), rtol=1e-12,
                                   atol=1e-9)
    assert L.shape == (4, 1) and R.shape == (1, 4)


def test_generalized_plant_is_matlab_augw():
    """``augw(G, W1, W2, W3) = [[W1, −W1 G], [0, W2], [0, W3 G], [I, −G]]`` with ``W1 = [W_P; M_S]``.

    (python-control 0.10's ``augw`` raises IndexError for a 2×1 ``W1``: hence our own plant.)
    """
    gp = generalized_plant()
    w = np.logspace(-2, 4, 60)
    G = gp.G.freqresp(w)[:, 0, 0]
    Wp = gp.weights.W_P.freqresp(w)[:, 0, 0]
    Ms, Wu, Wt = gp.weights.M_S, gp.weights.W_u, gp.weights.W_T
    o, z = np.ones_like(G), np.zeros_like(G)
    ref = np.stack([np.stack([Wp, -Wp * G], -1), np.stack([Ms * o, -Ms * G], -1),
                    np.stack([z, Wu * o], -1), np.stack([z, Wt * G], -1),
                    np.stack([o, -G], -1)], 1)
    np.testing.assert_allclose(gp.P.freqresp(w), ref, rtol=1e-6, atol=1e-9)
    with pytest.raises(IndexError):
        W1 = control.ss(gp.weights.W_P.A, gp.weights.W_P.B,
                        np.vstack([gp.weights.W_P.C, np.zeros((1, 3))]),
                        np.vstack([gp.weights.W_P.D, [[Ms]]]))
        const = lambda v: control.ss([], [], [], [[v]])       # noqa: E731
        control.augw(control.ss(gp.G.A, gp.G.B, gp.G.C, gp.G.D), W1, const(Wu), const(Wt))


def test_bad_inputs_raise_clear_errors():
    with pytest.raises(ValueError, match="beta <= alpha"):
        StiffnessUncertainty(alpha=0.4, beta=0.5)
    with pytest.raises(ValueError, match="kappa"):
        StiffnessUncertainty(kappa=1.5)
    gp = _benign_plant()
    with pytest.raises(ValueError, match="formulation"):
        lmi_hinf_synthesis(gp, formulation="nonsense")
    with pytest.raises(ValueError, match="gamma"):
        lmi_hinf_synthesis(gp, gamma=-1.0)
    with pytest.raises(LmiInfeasibleError, match="fixed gamma"):
        lmi_hinf_synthesis(gp, robust=False, formulation="single", gamma=1e-3)


@pytest.fixture(scope="module")
def benign_designs():
    gp = _benign_plant()
    return gp, {r: lmi_hinf_synthesis(gp, robust=r, formulation="single", coordinates="tb01id",
                                      recenter=None) for r in (True, False)}


def test_lmi_gamma_equals_recomputed_closed_loop_norm(benign_designs):
    gp, res = benign_designs
    r = res[False]
    cl = lft_lower(gp.P, r.K, 1, 1)
    assert is_stable(cl)
    # independent: python-control's frequency response on a dense grid
    clc = control.ss(cl.A, cl.B, cl.C, cl.D)
    w = np.logspace(-5, 5, 4000)
    grid = np.max(np.linalg.norm(np.moveaxis(clc.frequency_response(w).fresp, -1, 0),
                                 ord=2, axis=(1, 2)))
    assert hinf_norm(cl) == pytest.approx(grid, rel=1e-3)
    assert r.gamma_solver == pytest.approx(hinf_norm(cl), rel=2e-2)
    assert r.K.nx == gp.P.nx          # full order: plant order of the generalized plant


def test_robust_lmi_gives_robust_stability_over_the_stiffness_range(benign_designs):
    gp, res = benign_designs
    K = res[True].K
    N = lft_lower(gp.with_uncertainty(1.0), K, 1, 1)
    Mrs = SS(N.A, N.B[:, :1], N.C[:1], N.D[:1, :1])
    # (14d) with κ L bounds the w_Δ → z_Δ gain by 1/κ (bounded-real lemma at level 1)
    assert hinf_norm(Mrs) < 1.0 / res[True].kappa * (1 + 1e-6)
    for k in np.linspace(P["k_low"], P["k_high"], 50):
        G = linearized_joint(k)
        loop = lft_lower(SS(G.A, G.B, -G.C, np.zeros((1, 1))), K, 1, 1)   # y = -q_m, u = K y
        assert is_stable(loop), k
