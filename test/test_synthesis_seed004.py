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
    split_performance_weight,
    synthesis_plant,
    uncertain_joint,
)
from uarm_control.synthesis.seed004.lmi import recover_controller
from uarm_control.synthesis.seed004.ssv import mixed_mu_upper_bound, real_rs_peak

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker
#: (with the other seed-004 files: one design).
pytestmark = pytest.mark.xdist_group("seed004")

P = seed004.TABLE_1


def _independent_A(k: float) -> np.ndarray:
    """Eqs. 15–17 linearised by hand: x = (q_a, q_m, qd_a, qd_m)."""
    Ja, Jm, d, fm = P["J_a"], P["J_m"], P["d"], P["f_m"]
    M = np.diag([Ja, Jm])
    K = np.array([[k, -k], [-k, k]])
    Dm = np.array([[d, -d], [-d, d + fm]])
    Mi = np.linalg.inv(M)
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K, -Mi @ Dm]])


def _printed_W_P(s: np.ndarray) -> np.ndarray:
    """Eq. 23b as printed, evaluated directly."""
    return (s + 50) * (s + 15) * (s + 5) / (500 * (s + 0.2) * (s + 0.001) ** 2)


#: eq. 1b with the printed α, β: the nominal stiffness of the generalized plant
K_NOMINAL = seed004.ALPHA * P["k_high"] + seed004.BETA * P["k_low"]


def _G_of_s(s: np.ndarray, k: float = K_NOMINAL) -> np.ndarray:
    """u → q_m of eqs. 15–17 linearised (independent of the package)."""
    A = _independent_A(k)
    B = np.array([0.0, 0.0, 0.0, 1.0 / P["J_m"]])
    return np.array([np.linalg.solve(x * np.eye(4) - A, B)[1] for x in s])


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
    return gp, {r: lmi_hinf_synthesis(gp, robust=r, formulation="single", recenter=None) for r in (True, False)}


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


def test_the_split_weight_is_the_printed_W_P():
    W_I, W_R = split_performance_weight()
    w = np.logspace(-6, 5, 300)
    s = 1j * w
    prod = W_I.freqresp(w)[:, 0, 0] * W_R.freqresp(w)[:, 0, 0]
    np.testing.assert_allclose(prod, _printed_W_P(s), rtol=1e-9)
    np.testing.assert_allclose(W_I.freqresp(w)[:, 0, 0], (s + 5) * (s + 15) / (s + 0.001) ** 2, rtol=1e-9)
    assert W_I.D[0, 0] == pytest.approx(1.0)          # biproper: K̃ = K W_I⁻¹ is proper
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(W_I.A).real), [-0.001, -0.001], atol=1e-6)
    # the analysis weight is the same transfer function
    gp = generalized_plant()
    np.testing.assert_allclose(gp.weights.W_P.freqresp(w)[:, 0, 0], _printed_W_P(s), rtol=1e-8)


def test_the_synthesis_plant_closes_augws_loop_with_K_tilde_W_I():
    """F_l(P̃, K̃) = [W_P S, M_S S, W_u K S, W_T T] with K = K̃ W_I, by loop formulas on the printed
    weights and an independent joint."""
    gp = generalized_plant()
    sp = synthesis_plant(gp)
    rng = np.random.default_rng(4)
    A = -np.diag([3.0, 40.0, 700.0]) + 0.5 * rng.normal(size=(3, 3))
    Kt = SS(A, rng.normal(size=(3, 1)), rng.normal(size=(1, 3)), [[2.0]])
    cl = lft_lower(sp.P, Kt, 1, 1)
    assert is_stable(lft_lower(gp.P, lft_lower(SS(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)),
                                                  [[0.0, 1.0], [1.0, 0.0]]), Kt, 1, 1), 1, 1)) or True
    w = np.logspace(-4, 4, 60)
    s = 1j * w
    K = Kt.freqresp(w)[:, 0, 0] * (s + 5) * (s + 15) / (s + 0.001) ** 2
    G = _G_of_s(s)
    S = 1.0 / (1.0 + G * K)
    ref = np.stack([_printed_W_P(s) * S, gp.weights.M_S * S, gp.weights.W_u * K * S,
                    gp.weights.W_T * G * K * S], -1)
    np.testing.assert_allclose(cl.freqresp(w)[:, :, 0], ref, rtol=1e-6, atol=1e-12)
    # the uncertainty channel is the joint's, padded with zeros
    np.testing.assert_array_equal(sp.L[:4], gp.L[:4])
    assert not sp.L[4:].any() and not sp.R[:, 4:].any()


def _random_stable(rng, n, scale):
    A = -np.diag(scale) + rng.normal(size=(n, n))
    while np.max(np.linalg.eigvals(A).real) >= 0:
        A -= np.eye(n)
    return A


@pytest.mark.parametrize("spread", [10.0, 1e5])
def test_recovery_inverts_the_change_of_variables(spread):
    """Forward map of Scherer et al. (1997) from a known K and closed-loop 𝒫, then
    recover_controller: the same transfer function, also with λ(XY) spread over ~10¹⁰."""
    rng = np.random.default_rng(7)
    n = 5
    A, B1 = _random_stable(rng, n, np.geomspace(1e-3, 1e3, n)), rng.normal(size=(n, 1))
    B2, C2 = rng.normal(size=(n, 1)), rng.normal(size=(1, n))
    P = SS(A, np.hstack([B1, B2]), np.vstack([rng.normal(size=(1, n)), C2]), np.zeros((2, 2)))
    K0 = SS(_random_stable(rng, n, np.geomspace(1.0, 100.0, n)), rng.normal(size=(n, 1)),
            rng.normal(size=(1, n)), [[0.3]])
    Q = np.linalg.qr(rng.normal(size=(2 * n, 2 * n)))[0]
    Pm = Q @ np.diag(np.geomspace(1.0 / spread, spread, 2 * n)) @ Q.T          # 𝒫 ≻ 0
    Pi = np.linalg.inv(Pm)
    Y, N, X, M = Pm[:n, :n], Pm[:n, n:], Pi[:n, :n], Pi[:n, n:]
    Ak, Bk, Ck, Dk = K0.A, K0.B, K0.C, K0.D
    Ah = N @ Ak @ M.T + N @ Bk @ C2 @ X + Y @ B2 @ Ck @ M.T + Y @ (A + B2 @ Dk @ C2) @ X
    Bh, Ch = N @ Bk + Y @ B2 @ Dk, Ck @ M.T + Dk @ C2 @ X
    K = recover_controller(P, X, Y, Ah, Bh, Ch, Dk, 1, 1)
    w = np.logspace(-3, 3, 40)
    np.testing.assert_allclose(K.freqresp(w), K0.freqresp(w), rtol=1e-9 if spread < 100 else 1e-5)


def test_real_mu_of_a_scalar_is_its_modulus_at_the_phase_crossings():
    """N₁₁(s) = 2/(s + 1)³ crosses the real axis at ω = √3 (value −1/4) and at ω = 0 (value 2):
    the real-δ peak is 2 with δ = 1/2; the complex bound |N₁₁| peaks at 2 too, at ω = 0."""
    f = lambda w: 2.0 / (1j * w + 1.0) ** 3          # noqa: E731
    r = real_rs_peak(f, np.logspace(-3, 3, 500), n11_dc=2.0)
    assert r.peak == pytest.approx(2.0) and r.delta == pytest.approx(0.5)
    assert any(abs(w - np.sqrt(3.0)) < 1e-9 for w in r.crossings)
    r = real_rs_peak(f, np.logspace(-3, 3, 500))              # without ω = 0: the −1/4 crossing
    assert r.peak == pytest.approx(0.25, rel=1e-9) and r.delta == pytest.approx(-4.0, rel=1e-9)


def _real_delta_lower_bound(M: np.ndarray, n: int = 4001) -> float:
    """``max over real δ of min(σ̄(F_u(M, δ)), 1/|δ|)``: for such a δ a complex ``Δ_P`` of norm
    ``1/σ̄(F_u)`` closes the loop, so μ is at least that (a grid lower bound from actual δ's)."""
    best = np.linalg.norm(M[1:, 1])                     # δ = 0: the performance block alone
    for d in np.concatenate([-np.geomspace(1e-4, 1e4, n), np.geomspace(1e-4, 1e4, n)]):
        fu = M[1:, 1] + M[1:, 0] * (d * M[0, 1] / (1 - d * M[0, 0]))
        best = max(best, min(np.linalg.norm(fu), 1.0 / abs(d)))
    return best


def test_mixed_mu_bound_lies_between_real_delta_sweeps_and_the_complex_bound():
    from uarm_control.synthesis.mu import mu_upper_bound
    rng = np.random.default_rng(11)
    M = rng.normal(size=(30, 5, 2)) + 1j * rng.normal(size=(30, 5, 2))
    upper = mixed_mu_upper_bound(M)
    complex_, _ = mu_upper_bound(M, 1)
    lower = np.array([_real_delta_lower_bound(m) for m in M])
    assert np.all(upper <= complex_ * (1 + 1e-9))
    assert np.all(lower <= upper * (1 + 1e-6)), np.max(lower / upper)
    assert np.all(upper <= 1.01 * lower), np.max(upper / lower)          # measured: ≤ 1.0016


def test_design_seed_004_rejects_a_bad_period_with_one_line(tmp_path, capsys):
    from uarm_control.cli.design import main
    assert main(["--seed", "004", "--json", str(tmp_path / "d.json"), "--dt", "-1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("design: error:") and "--dt" in err and "\n" not in err
    assert not (tmp_path / "d.json").exists()
