"""``closed_loop`` (norms of F_l(P, K)) and ``digital`` (route record, choice, as_dict) against
analytic values and hand-built cases."""
import numpy as np
import pytest

from uarm_control.synthesis.closed_loop import (
    ClosedLoopNorms,
    band_limited_h2,
    closed_loop_norms,
)
from uarm_control.synthesis.digital import (
    DigitalRoute,
    DirectRoute,
    ReductionInfo,
    RouteNorms,
    within_tolerance,
)
from uarm_control.synthesis.discretize import SampledDataNorms
from uarm_control.synthesis.lti import SS
from uarm_control.synthesis.methods.h2 import H2Direct
from uarm_control.synthesis.methods.hinf import HinfDirect


def _plant(a: float) -> SS:
    """P = [[P11, P12], [P21, P22]] with P11 = 1/(s + a), P12 = P21 = 1, P22 = 0.

    With a static K = k: F_l(P, K) = 1/(s + a) + k.
    """
    return SS(np.array([[-a]]), np.array([[1.0, 0.0]]), np.array([[1.0], [0.0]]),
              np.array([[0.0, 1.0], [1.0, 0.0]]))


def _static(k: float) -> SS:
    return SS(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[k]]))


def test_closed_loop_norms_first_order_analytic():
    # F_l = 1/(s + 2): H-inf = 1/2 at omega = 0, H2 = 1/sqrt(2 a) = 1/2
    r = closed_loop_norms(_plant(2.0), _static(0.0), 1, 1)
    assert r.stable and r.hinf_norm == pytest.approx(0.5, rel=1e-6)
    assert r.hinf_frequency == pytest.approx(0.0, abs=1e-3)
    assert r.h2_norm == pytest.approx(0.5, rel=1e-6)
    assert r.h2_norm_below_nyquist is None and "h2_norm_below_nyquist" not in r.as_dict()


def test_band_limited_h2_is_the_arctan_integral():
    # (1/pi) int_0^w 1/(w'^2 + 1) dw' = atan(w)/pi for 1/(s + 1)
    G = SS(np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[0.0]]))
    for w in (0.5, 3.0, 1e3):
        assert band_limited_h2(G, w) == pytest.approx(np.sqrt(np.arctan(w) / np.pi), rel=1e-4)
    r = closed_loop_norms(_plant(1.0), _static(0.3), 1, 1, band=3.0)
    # the feedthrough k is excluded from both H2 norms (strictly proper part)
    assert r.h2_norm == pytest.approx(np.sqrt(0.5), rel=1e-6)
    assert r.as_dict()["h2_norm_below_nyquist"] == pytest.approx(
        np.sqrt(np.arctan(3.0) / np.pi), rel=1e-4)
    assert list(r.as_dict()) == ["stable", "hinf_norm", "hinf_frequency", "h2_norm",
                                 "h2_norm_below_nyquist"]


def test_closed_loop_norms_unstable():
    r = closed_loop_norms(_plant(-1.0), _static(0.0), 1, 1, band=10.0)
    assert r == ClosedLoopNorms(False, float("inf"), None, float("inf"))
    assert r.as_dict() == dict(stable=False, hinf_norm=float("inf"), hinf_frequency=None,
                               h2_norm=float("inf"))


def _sd(stable=True, hinf=1.0, h2=1.0):
    return SampledDataNorms(stable=stable, spectral_radius=0.9, hinf=hinf, hinf_frequency=1.0,
                            h2=h2)


def test_within_tolerance():
    cont = ClosedLoopNorms(True, 2.0, 0.0, 4.0)
    assert within_tolerance(_sd(hinf=2.09, h2=3.81), cont, 0.05)
    assert not within_tolerance(_sd(hinf=2.11, h2=4.0), cont, 0.05)
    assert not within_tolerance(_sd(hinf=2.0, h2=4.3), cont, 0.05)
    assert not within_tolerance(_sd(stable=False, hinf=2.0, h2=4.0), cont, 0.05)


def _route(direct=None, route="reduction+tustin"):
    red = ReductionInfo(3.1e3, 1, 0, 5, 4, 1e-9, 2e-10, [1e-10], True)
    return DigitalRoute(route=route, prewarp=None, reduction=red,
                        reduced_tustin=RouteNorms(True, 1.0, 2.0, spectral_radius=0.99),
                        continuous_inband_weight=dict(hinf_norm=1.0, h2_norm=2.0),
                        within_tolerance=direct is None, within_tolerance_of_inband=True,
                        tolerance=0.05, plain_zoh_full_order=RouteNorms(True, 1.1, 2.1),
                        naive_full_plant_zoh=RouteNorms(False, 9.0, 9.0, note="naive"),
                        direct=direct, seconds=0.5)


def test_digital_route_as_dict_layout():
    d = _route().as_dict()
    assert list(d) == ["route", "prewarp", "reduction", "reduced_tustin",
                       "continuous_inband_weight", "within_tolerance",
                       "within_tolerance_of_inband", "tolerance", "plain_zoh_full_order",
                       "naive_full_plant_zoh", "seconds"]
    assert d["reduced_tustin"] == dict(stable=True, hinf_norm=1.0, h2_norm=2.0,
                                       spectral_radius=0.99)
    assert d["plain_zoh_full_order"] == dict(stable=True, hinf_norm=1.1, h2_norm=2.1)
    assert d["naive_full_plant_zoh"]["note"] == "naive"
    assert d["reduction"]["order_before"] == 5 and d["reduction"]["order_after"] == 4


def test_exported_gamma_follows_the_route():
    direct = DirectRoute(HinfDirect(gamma=1.7, gamma_opt=1.6), stable=True, hinf_norm=1.5,
                         h2_norm=2.5, order=4, objective=1.5)
    assert _route(direct).exported_gamma(1.4) == 1.4                  # not chosen
    assert _route(direct, "direct-discrete").exported_gamma(1.4) == 1.7
    h2 = DirectRoute(H2Direct(), stable=True, hinf_norm=1.5, h2_norm=2.5, order=4)
    assert _route(h2, "direct-discrete").exported_gamma(None) is None
    d = _route(direct, "direct-discrete").as_dict()["direct"]
    assert list(d) == ["method", "gamma", "gamma_opt", "stable", "hinf_norm", "h2_norm",
                       "order", "objective"]
    assert DirectRoute(failed="RiccatiError: x").as_dict() == dict(failed="RiccatiError: x")
