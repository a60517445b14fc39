"""Generalized plant of seed 000: block structure checked against the weight formulas."""
import numpy as np
import pytest

from uarm_control.synthesis.generalized_plant import build_generalized_plant
from uarm_control.synthesis.weights import (
    performance_weight_value,
    seed_phase_parameters,
    uncertainty_weight_value,
)

POINTS = [0.0, 1e-4j, 0.3j, 1.0 + 2.0j, 7.0j, 1e3j, 4e4j, 1e6j, 3e7j]


def _tf(P, s):
    return P.C @ np.linalg.solve(s * np.eye(P.nx) - P.A, P.B) + P.D


@pytest.mark.parametrize("phase", [1, 2])
def test_transfer_functions_match_weight_formulas(phase):
    par = seed_phase_parameters(phase)
    P = build_generalized_plant(par)
    n = par.n
    assert (P.nx, P.nw1, P.nw2, P.nu, P.nz1, P.nz2, P.ny) == (4 * n, n, n, n, n, n, n)
    I = np.eye(n)
    for s in POINTS:
        if s == 0.0:
            s = 1e-9 + 0j  # W_e has a pole at -wb*eps, not at 0
        T = _tf(P, s)
        w1, w2, u = slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n)
        z1, z2, y = slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n)
        Fe = performance_weight_value(s, par.Ms, par.wb, par.eps)
        Fd = uncertainty_weight_value(s, par.Mu, par.wbc, par.eps1)
        G = np.diag([1.0 / (s ** 2 + kv * s + kp) for kp, kv in zip(par.Kp, par.Kv)])
        tol = dict(rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(T[z2, w2], Fe * I, **tol)          # z2/w2 = W_e
        np.testing.assert_allclose(T[z1, u], Fd * I, **tol)           # z1/u = W_Delta
        np.testing.assert_allclose(T[y, u], G, **tol)                 # y/u = G (eq. 8)
        np.testing.assert_allclose(T[y, w1], G, **tol)                # input disturbance
        np.testing.assert_allclose(T[y, w2], I, **tol)                # y = e + w2
        np.testing.assert_allclose(T[z2, u], Fe * G, **tol)           # z2 = W_e y
        np.testing.assert_allclose(T[z1, w1], 0 * I, atol=1e-12)      # W_Delta sees only u
        np.testing.assert_allclose(T[z1, w2], 0 * I, atol=1e-12)


@pytest.mark.parametrize("phase", [1, 2])
def test_feedthrough_blocks_are_those_printed(phase):
    par = seed_phase_parameters(phase)
    P = build_generalized_plant(par)
    b = P.blocks()
    n = par.n
    Z, I = np.zeros((n, n)), np.eye(n)
    np.testing.assert_allclose(b["D11"], np.block([[Z, Z], [Z, I / par.Ms]]))
    np.testing.assert_allclose(b["D12"], np.vstack([I / par.eps1, Z]))
    np.testing.assert_allclose(b["D21"], np.hstack([Z, I]))
    np.testing.assert_allclose(b["D22"], Z)
    # state order [e, e_dot, x_WDelta, x_We]: e_dot block of A is [-Kp, -Kv, 0, 0]
    np.testing.assert_allclose(b["A"][n:2 * n], np.hstack([-np.diag(par.Kp), -np.diag(par.Kv),
                                                           Z, Z]))


def test_weight_asymptotes_and_table_values():
    p1, p2 = seed_phase_parameters(1), seed_phase_parameters(2)
    assert (p1.Ms, p1.wb, p1.Mu, p1.wbc, p1.eps1) == (1.1, 1.0, 20.0, 1e6, 1.0)
    assert (p2.Ms, p2.wb, p2.Mu, p2.wbc, p2.eps1) == (1.5, 1.0, 50.0, 1e6, 1.0)
    assert p2.Kp == (10.0, 20.0) and p2.Kv == (5.0, 20.0) and p1.Kp == (20.0,)
    for p in (p1, p2):
        assert abs(performance_weight_value(0.0, p.Ms, p.wb, p.eps)) == pytest.approx(1 / p.eps)
        assert abs(performance_weight_value(1e12j, p.Ms, p.wb, p.eps)) == pytest.approx(
            1 / p.Ms, rel=1e-6)
        assert abs(uncertainty_weight_value(0.0, p.Mu, p.wbc, p.eps1)) == pytest.approx(1 / p.Mu)
        assert abs(uncertainty_weight_value(1e14j, p.Mu, p.wbc, p.eps1)) == pytest.approx(
            1 / p.eps1, rel=1e-6)
