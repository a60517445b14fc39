"""μ bounds against exact values and an LMI; D-K iteration monotonicity."""
import warnings

import cvxpy as cp
import numpy as np
import pytest

from uarm_control.synthesis.generalized_plant import build_generalized_plant
from uarm_control.synthesis.lti import SS, is_stable, lft_lower
from uarm_control.synthesis.mu import (
    dk_iteration,
    fit_dscale,
    mu_frequency_sweep,
    mu_lower_bound,
    mu_upper_bound,
)
from uarm_control.synthesis.weights import seed_phase_parameters


def exact_mu_2x2(M, n_t=360):
    """μ of a 2x2 matrix with two complex scalar blocks, from the definition.

    det(I − M diag(d1, d2)) = 0  ⇔  d2 = (1 − m11 d1)/(m22 − det(M) d1).  The smallest
    singular structured Δ minimises max(|d1|, |d2|); for each phase θ of d1 = ρ e^{jθ} the
    minimum over ρ is found by bisection on the crossing ρ = |d2(ρ)| (or an end point), then the
    best θ is refined by golden-section search.  μ = 1 / min.
    """
    m11, m22 = M[0, 0], M[1, 1]
    dM = np.linalg.det(M)

    def best_rho(th):
        th = np.atleast_1d(th)
        r = np.logspace(-6, 6, 481)[:, None]
        d1 = r * np.exp(1j * th)[None]
        with np.errstate(divide="ignore", invalid="ignore"):
            d2 = np.abs((1 - m11 * d1) / (m22 - dM * d1))
        f = np.maximum(r, d2)
        k = np.argmin(f, axis=0)
        lo = np.log(r[np.maximum(k - 1, 0), 0])
        hi = np.log(r[np.minimum(k + 1, 480), 0])
        g = (np.sqrt(5) - 1) / 2
        for _ in range(60):
            a, b = hi - g * (hi - lo), lo + g * (hi - lo)
            fa = np.maximum(np.exp(a), np.abs((1 - m11 * np.exp(a) * np.exp(1j * th))
                                              / (m22 - dM * np.exp(a) * np.exp(1j * th))))
            fb = np.maximum(np.exp(b), np.abs((1 - m11 * np.exp(b) * np.exp(1j * th))
                                              / (m22 - dM * np.exp(b) * np.exp(1j * th))))
            hi = np.where(fa < fb, b, hi)
            lo = np.where(fa < fb, lo, a)
        x = 0.5 * (lo + hi)
        return np.maximum(np.exp(x), np.abs((1 - m11 * np.exp(x) * np.exp(1j * th))
                                            / (m22 - dM * np.exp(x) * np.exp(1j * th))))

    th = np.linspace(0, 2 * np.pi, n_t, endpoint=False)
    vals = best_rho(th)
    k = int(np.argmin(vals))
    a, b = th[k] - 2 * np.pi / n_t, th[k] + 2 * np.pi / n_t
    g = (np.sqrt(5) - 1) / 2
    for _ in range(45):
        c, d = b - g * (b - a), a + g * (b - a)
        if best_rho(c)[0] < best_rho(d)[0]:
            b = d
        else:
            a = c
    return 1.0 / min(float(vals.min()), float(best_rho(0.5 * (a + b))[0]))


def test_upper_bound_is_exact_for_two_scalar_blocks():
    rng = np.random.default_rng(0)
    for _ in range(4):
        M = rng.standard_normal((2, 2)) + 1j * rng.standard_normal((2, 2))
        ub, d = mu_upper_bound(M, 1)
        ex = exact_mu_2x2(M)
        assert ub >= ex * (1 - 1e-9)
        assert ub == pytest.approx(ex, rel=1e-6)
        assert mu_lower_bound(M, 1, d) == pytest.approx(ub, rel=1e-6)


def test_upper_bound_matches_lmi_for_two_full_blocks():
    rng = np.random.default_rng(1)
    for _ in range(3):
        M = rng.standard_normal((4, 4)) + 1j * rng.standard_normal((4, 4))
        ub, d = mu_upper_bound(M, 2)
        # independent: smallest beta with M^H X M - beta^2 X < 0 for X = diag(x I, I), x > 0
        # (bisection; each step an SDP in the real embedding: t* < 0 iff feasible)
        Mr = np.block([[M.real, -M.imag], [M.imag, M.real]])
        lo, hi = 0.0, np.linalg.norm(M, 2) * 1.01
        for _ in range(30):
            beta = 0.5 * (lo + hi)
            x, t = cp.Variable(), cp.Variable()
            X = cp.diag(cp.hstack([x, x, 1.0, 1.0]))
            Xr = cp.bmat([[X, np.zeros((4, 4))], [np.zeros((4, 4)), X]])
            lmi = Mr.T @ Xr @ Mr - beta ** 2 * Xr
            prob = cp.Problem(cp.Minimize(t), [(lmi + lmi.T) / 2 << t * np.eye(8),
                                               x >= 1e-6, x <= 1e6])
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")      # "inaccurate" near the boundary is fine
                prob.solve(solver="CLARABEL")
            if t.value < 0:
                hi = beta
            else:
                lo = beta
        assert ub == pytest.approx(hi, rel=2e-3)
        lb = mu_lower_bound(M, 2, d)
        assert lb <= ub * (1 + 1e-9)


def test_dscale_fit_is_stable_minimum_phase_and_fits_a_rational_target():
    w = np.logspace(-3, 4, 200)
    s = 1j * w
    target = np.abs(0.5 * (s + 2.0) * (s + 300.0) / ((s + 0.1) * (s + 40.0)))
    fit = fit_dscale(w, target, 2)
    assert all(z > 0 for z in fit.zeros) and all(p > 0 for p in fit.poles)
    assert np.max(np.abs(np.log(fit.magnitude(w) / target))) < 1e-3
    sys = fit.ss()
    inv = fit.ss(inverse=True)
    assert is_stable(sys) and is_stable(inv)             # minimum phase: inverse stable
    np.testing.assert_allclose(np.abs(sys.freqresp(w)[:, 0, 0]), fit.magnitude(w), rtol=1e-9)


def test_dk_iteration_peaks_never_increase_and_final_bound_recomputed():
    par = seed_phase_parameters(1)
    plant = build_generalized_plant(par)
    P = SS(plant.A, plant.B, plant.C, plant.D)
    res = dk_iteration(P, 1, 1, 1, 1, 1, omega=np.logspace(-6, 8, 200), max_iter=3)
    peaks = res.peaks
    assert len(peaks) >= 2
    assert all(b <= a for a, b in zip(peaks, peaks[1:]))
    assert res.iterations[0].dscale_order == 0          # iteration 1 = the H∞ design
    # independent recomputation on a denser grid with the exact 2x2 formula at the peak
    N = lft_lower(P, res.K, 1, 1)
    assert is_stable(N)
    w = np.logspace(-7, 9, 3000)
    mu, d = mu_frequency_sweep(N, 1, w)
    k = int(np.argmax(mu))
    assert mu.max() == pytest.approx(peaks[-1], rel=2e-3)
    assert exact_mu_2x2(N.freqresp(w[k:k + 1])[0]) == pytest.approx(mu[k], rel=1e-5)
