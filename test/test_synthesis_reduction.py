"""Reduction error bounds and discretisation identities (closed forms, python-control)."""
import control
import numpy as np
import pytest

from uarm_control.synthesis.discretize import (
    c2d_tustin,
    c2d_zoh,
    d2c_tustin,
    residualize_states,
    tustin_constant,
)
from uarm_control.synthesis.lti import SS, parallel
from uarm_control.synthesis.reduction import (
    balanced_residualization,
    balanced_truncation,
    hankel_singular_values,
    modal_split,
    reduce_for_sampling,
)

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker.
pytestmark = pytest.mark.xdist_group("synthesis_reduction")


def _diff_norm(G, H):
    d = parallel(G, SS(H.A, H.B, -H.C, -H.D))
    return control.system_norm(control.ss(d.A, d.B, d.C, d.D), "inf")


@pytest.fixture(scope="module")
def stable_system():
    np.random.seed(4)
    G = control.rss(8, 2, 2)
    return SS(G.A, G.B, G.C, G.D)


def test_hankel_singular_values_match_slicot(stable_system):
    G = stable_system
    hsv = hankel_singular_values(G)
    ref = control.hsvd(control.ss(G.A, G.B, G.C, G.D))
    np.testing.assert_allclose(hsv, np.sort(ref)[::-1], rtol=1e-6)


@pytest.mark.parametrize("method", [balanced_truncation, balanced_residualization])
@pytest.mark.parametrize("order", [2, 4, 6])
def test_balanced_reduction_error_bounds(stable_system, method, order):
    G = stable_system
    Gr, s, bound = method(G, order)
    err = _diff_norm(G, Gr)
    assert s[order] * (1 - 1e-6) <= err <= bound * (1 + 1e-6)   # Glover's bounds
    if method is balanced_residualization:                        # DC gain preserved
        np.testing.assert_allclose(Gr.evaluate(0.0), G.evaluate(0.0), rtol=1e-8, atol=1e-10)


def test_modal_split_is_exact_and_separates_modes(stable_system):
    G = stable_system
    cutoff = np.median(np.abs(np.linalg.eigvals(G.A)))
    slow, fast = modal_split(G, cutoff)
    assert np.all(np.abs(np.linalg.eigvals(slow.A)) <= cutoff * (1 + 1e-12))
    assert np.all(np.abs(np.linalg.eigvals(fast.A)) > cutoff)
    for w in (0.0, 0.3, 3.0, 30.0):
        np.testing.assert_allclose(slow.evaluate(1j * w) + fast.evaluate(1j * w),
                                   G.evaluate(1j * w), rtol=1e-8, atol=1e-10)


def test_reduce_for_sampling_meets_its_bound():
    # slow (1 rad/s) and fast (1e4, 5e4 rad/s) modes
    A = np.diag([-1.0, -3.0, -1e4, -5e4])
    B = np.array([[1.0], [2.0], [100.0], [3000.0]])
    C = np.array([[1.0, -1.0, 50.0, -2.0]])
    K = SS(A, B, C, [[0.5]])
    red = reduce_for_sampling(K, cutoff=np.pi / 1e-3)
    assert red.removed_fast == 2 and red.K.nx == 2
    err = _diff_norm(K, red.K)
    assert err == pytest.approx(red.error, rel=1e-5)
    assert err <= red.bound * (1 + 1e-9)
    np.testing.assert_allclose(red.K.evaluate(0.0), K.evaluate(0.0), rtol=1e-10)


def test_tustin_frequency_warping_identity():
    np.random.seed(2)
    G = control.rss(4, 2, 2)
    K = SS(G.A, G.B, G.C, G.D)
    dt = 1e-3
    for prewarp in (None, 50.0):
        Kd = c2d_tustin(K, dt, prewarp)
        c = tustin_constant(dt, prewarp)
        for w in (0.1, 10.0, 1000.0, 3000.0):
            Omega = c * np.tan(w * dt / 2)     # K_d(e^{jwT}) = K(j Omega), exactly
            np.testing.assert_allclose(Kd.evaluate(np.exp(1j * w * dt)),
                                       K.evaluate(1j * Omega), rtol=1e-8, atol=1e-12)
        if prewarp:
            np.testing.assert_allclose(Kd.evaluate(np.exp(1j * prewarp * dt)),
                                       K.evaluate(1j * prewarp), rtol=1e-8)
        back = d2c_tustin(Kd, prewarp)
        np.testing.assert_allclose(back.evaluate(2j), K.evaluate(2j), rtol=1e-8)


def test_zoh_matches_sampled_step_response_closed_form():
    a, b, dt = -3.0, 2.0, 0.01
    Gd = c2d_zoh(SS([[a]], [[b]], [[1.0]], [[0.0]]), dt)
    x = 0.0
    for k in range(1, 50):
        x = Gd.A[0, 0] * x + Gd.B[0, 0] * 1.0
        assert x == pytest.approx(b / -a * (1 - np.exp(a * k * dt)), rel=1e-12)


def test_residualization_preserves_dc_gain():
    A = np.array([[-1.0, 0.5], [0.2, -1e6]])
    B = np.array([[1.0], [1.0]])
    C = np.array([[1.0, -9.5e5]])
    G = SS(A, B, C, [[1.0]])
    Gr = residualize_states(G, [1])
    assert Gr.nx == 1
    np.testing.assert_allclose(Gr.evaluate(0.0), G.evaluate(0.0), rtol=1e-12)
