"""The method registry and the four methods behind one interface, on phase 1's real plants;
norms checked with python-control (independent of our norms module)."""
import control
import numpy as np
import pytest

from uarm_control.synthesis.lti import to_control
from uarm_control.synthesis.methods import (
    METHODS,
    REGISTRY,
    MethodSynthesis,
    get_method,
)
from uarm_control.synthesis.options import DesignOptions
from uarm_control.synthesis.pipeline import METHODS as PIPELINE_METHODS
from uarm_control.synthesis.pipeline import phase_context

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker.
pytestmark = pytest.mark.xdist_group("synthesis_methods")


@pytest.fixture(scope="module")
def ctx():
    return phase_context(1, DesignOptions())[0]


def _cl(ctx, K):
    return to_control(ctx.P).lft(to_control(K), nu=ctx.nu, ny=ctx.ny)


def test_registry_order_and_lookup():
    assert METHODS == PIPELINE_METHODS == ("h2", "hinf", "h2hinf", "mu")
    assert all(REGISTRY[m].name == m for m in METHODS)
    with pytest.raises(KeyError, match="known: h2, hinf, h2hinf, mu"):
        get_method("lqr")


def test_context_plants(ctx):
    assert (ctx.ny, ctx.nu, ctx.n) == (1, 1, 1)
    assert ctx.Pd.dt == 1e-3 and ctx.Pt.dt is None
    # Pr: the W_Delta state residualised -> one state fewer, same DC gain
    assert ctx.Pr.nx == ctx.P.nx - ctx.n
    assert np.allclose(ctx.Pr.evaluate(0j), ctx.P.evaluate(0j), rtol=1e-9, atol=1e-9)


def test_h2(ctx):
    s = get_method("h2").synthesize(ctx)
    assert isinstance(s, MethodSynthesis) and s.gamma is None
    assert np.all(s.K.D == 0)                                  # strictly proper
    assert np.max(np.real(_cl(ctx, s.K).poles())) < 0
    assert s.synthesis_plant.as_dict() == {"note": "P with D11 set to 0"}
    Kd, det = s.direct()
    assert Kd.dt == 1e-3 and det.gamma is None and "D11 = 0" in det.as_dict()["method"]


def test_hinf_level_and_norm(ctx):
    s = get_method("hinf").synthesize(ctx)
    d = s.details.as_dict()
    assert s.gamma == pytest.approx((1 + d["margin"]) * d["gamma_opt"], rel=1e-12)
    assert d["gamma_lower"] <= d["gamma_opt"]
    hinf = control.system_norm(_cl(ctx, s.K), "inf")
    assert d["gamma_opt"] * (1 - 1e-3) <= hinf <= s.gamma * (1 + 1e-6)
    assert s.compare_direct and s.objective is not None


def test_mu_details_and_objective(ctx):
    s = get_method("mu").synthesize(ctx)
    det = s.details.as_dict()
    assert det["mu_peaks"] == [it["mu_peak"] for it in det["iterations"] if it["accepted"]]
    assert s.gamma == [it for it in det["iterations"] if it["accepted"]][-1]["gamma"]
    assert "sampled_data_mu_peak" not in det
    Kd, _ = s.direct()
    score, ok = s.objective(Kd)
    s.finish(Kd)
    assert ok and s.details.as_dict()["sampled_data_mu_peak"] == pytest.approx(score)
    # mu of the discrete loop is at least its peak over the full-block Delta_p alone:
    # sigma_max of w2 -> z2 at any grid frequency (mu >= mu_{single block} = sigma_max)
    cl = to_control(ctx.Pd).lft(to_control(Kd), nu=ctx.nu, ny=ctx.ny)
    n = ctx.n
    w = np.linspace(1e-6, np.pi / 1e-3, 400)
    resp = control.frequency_response(cl, w, squeeze=False)
    G = np.asarray(resp.frdata if hasattr(resp, "frdata") else resp.fresp)
    G = np.moveaxis(G.reshape(cl.noutputs, cl.ninputs, -1), -1, 0)
    assert np.max(np.linalg.norm(G[:, n:, n:], 2, axis=(1, 2))) <= score * (1 + 1e-6)


def test_mixed_is_above_channel_optimum(ctx):
    s = get_method("h2hinf").synthesize(ctx)
    d = s.details.as_dict()
    assert s.gamma >= (1 + d["margin"]) * d["gamma_opt_channel"] * (1 - 1e-12)
    assert d["hinf_channel_norm"] <= s.gamma * (1 + 1e-6)
    assert d["h2_cost_lqg"] <= d["h2_cost_J"] <= d["auxiliary_cost_bound"] * (1 + 1e-6)
    sp = s.synthesis_plant.as_dict()
    assert list(sp)[:5] == ["A", "B", "C", "D", "partition"] and sp["beta"] == 0.1
