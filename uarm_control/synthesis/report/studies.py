"""Sensitivity studies of the design to the seed's damaged or ambiguous data (γ vs phase-1 ``Kv``,
``ε``, phase-2 ``E2``; exact D-scales; H∞ and mixed margins).  JSON-ready, stored in the design
file under ``studies`` and rendered by :mod:`.markdown`."""
from __future__ import annotations

import time

import numpy as np

from ..discretize import c2d_tustin, c2d_zoh, discrete_design_plant, sampled_data_norms
from ..generalized_plant import build_generalized_plant
from ..hinf import hinfsyn
from ..lti import SS, lft_lower
from ..mixed import MixedProblem, bernstein_haddad, mixed_plant_h2, mixed_plant_hinf
from ..mu import dk_iteration
from ..norms import h2_norm, hinf_norm
from ..options import DesignOptions
from ..reduction import reduce_for_sampling
from ..weights import seed_mixed_weights, seed_phase_parameters

__all__ = ["sensitivity_studies", "KV_SWEEP", "EPS_VALUES", "E2_VALUES", "HINF_MARGINS",
           "MIXED_MARGINS"]

#: phase-1 ``Kv`` values (Table 2 lost it; 2√20 is the critically damped value for Kp = 20)
KV_SWEEP = (2.0, 5.0, 2.0 * np.sqrt(20.0), 10.0, 15.0, 20.0, 25.0, 30.0, 40.0)
#: the two readings of Table 3's ``ε (%) = 0.01``
EPS_VALUES = (1e-4, 1e-2)
#: phase-2 ``E2`` entries (10 is the printed one)
E2_VALUES = (10.0, 1.0, 0.1, 0.01)
#: distances of the central H∞ controller above ``γ_opt`` (phase 2)
HINF_MARGINS = (1e-2, 1e-3, 1e-4)
#: distances of the mixed design above its channel optimum (the design margin is the run's row)
MIXED_MARGINS = (0.1, 0.5)


def _plant(phase: int, opts: DesignOptions, **kw):
    kw = dict(dict(kv_phase1=opts.kv_phase1, eps=opts.eps), **kw)
    return build_generalized_plant(seed_phase_parameters(phase, **kw))


def _gamma_opt(plant) -> float:
    P = SS(plant.A, plant.B, plant.C, plant.D)
    return hinfsyn(P, plant.ny, plant.nu, margin=0.0).gamma_opt


def _mixed_problem(plant, phase: int, e2: float, beta: float) -> MixedProblem:
    b = plant.blocks()
    E1, E2 = seed_mixed_weights(phase, e2)
    return MixedProblem(b["A"], b["B1"], b["B2"], b["C2"], b["D21"], E1, E2, beta)


def kv_study(opts: DesignOptions) -> list[dict]:
    """Phase-1 ``γ_opt`` over :data:`KV_SWEEP`."""
    return [dict(Kv=float(k), gamma_opt=_gamma_opt(_plant(1, opts, kv_phase1=k)))
            for k in KV_SWEEP]


def eps_study(opts: DesignOptions) -> list[dict]:
    """``γ_opt`` of both phases for both readings of ``ε``."""
    return [dict(eps=e, **{f"phase{ph}_gamma_opt": _gamma_opt(_plant(ph, opts, eps=e))
                           for ph in (1, 2)}) for e in EPS_VALUES]


def e2_study(opts: DesignOptions) -> list[dict]:
    """Optimal γ of the phase-2 mixed design's constrained channel over :data:`E2_VALUES`."""
    plant = _plant(2, opts)
    out = []
    for val in E2_VALUES:
        pb = _mixed_problem(plant, 2, val, opts.beta)
        g = hinfsyn(mixed_plant_hinf(pb), plant.ny, plant.nu, margin=0.0).gamma_opt
        out.append(dict(E2_entry=val, gamma_opt_channel=g))
    return out


def mu_exact_study(opts: DesignOptions) -> list[dict]:
    """D-K iteration with the exact pointwise D-scales (``dscale_rel = 0``)."""
    lo, hi, npts = opts.mu_grid
    omega = np.logspace(np.log10(lo), np.log10(hi), int(npts))
    out = []
    for ph in (1, 2):
        pl = _plant(ph, opts)
        P = SS(pl.A, pl.B, pl.C, pl.D)
        n = pl.nu
        dk = dk_iteration(P, n, n, n, n, n, max_iter=opts.mu_max_iter,
                          max_order=opts.mu_max_order, omega=omega, margin=opts.hinf_margin,
                          rtol=opts.hinf_rtol, dscale_rel=0.0)
        out.append(dict(phase=ph, mu_peaks=dk.peaks, gammas=dk.gammas,
                        hinf_norm_on_P=hinf_norm(lft_lower(P, dk.K, n, n))))
    return out


def hinf_margin_study(opts: DesignOptions) -> list[dict]:
    """H∞ margin (phase 2): naive discretisation (ZOH of full P and K) vs the route used here."""
    pl = _plant(2, opts)
    P = SS(pl.A, pl.B, pl.C, pl.D)
    dpl = discrete_design_plant(pl, opts.dt)
    Pd = SS(dpl.A, dpl.B, dpl.C, dpl.D, opts.dt)
    out = []
    for mg in HINF_MARGINS:
        r = hinfsyn(P, 2, 2, rtol=opts.hinf_rtol, margin=mg)
        naive = sampled_data_norms(c2d_zoh(P, opts.dt), c2d_zoh(r.K, opts.dt), 2, 2)
        red = reduce_for_sampling(r.K, np.pi / opts.dt)
        ours = sampled_data_norms(Pd, c2d_tustin(red.K, opts.dt, opts.prewarp), 2, 2)
        out.append(dict(margin=mg, gamma=r.gamma,
                        continuous=hinf_norm(lft_lower(P, r.K, 2, 2)),
                        naive_sampled=naive.hinf, ours_sampled=ours.hinf,
                        controller_gain_nyquist=float(np.linalg.norm(
                            r.K.evaluate(1j * np.pi / opts.dt), 2))))
    return out


def mixed_margin_study(opts: DesignOptions) -> list[dict]:
    """Mixed design: the price of pushing γ towards the channel optimum."""
    out = []
    for ph in (1, 2):
        pl = _plant(ph, opts)
        pb = _mixed_problem(pl, ph, opts.phase2_e2, opts.beta)
        P = SS(pl.A, pl.B, pl.C, pl.D)
        g0 = hinfsyn(mixed_plant_hinf(pb), pl.ny, pl.nu, margin=0.0).gamma_opt
        for mg in MIXED_MARGINS:
            r = bernstein_haddad(pb, (1 + mg) * g0)
            J = h2_norm(lft_lower(mixed_plant_h2(pb), r.K, pl.ny, pl.nu)) ** 2
            out.append(dict(phase=ph, margin=mg, gamma=(1 + mg) * g0, h2_cost_J=J,
                            hinf_norm_on_P=hinf_norm(lft_lower(P, r.K, pl.ny, pl.nu))))
    return out


def sensitivity_studies(opts: DesignOptions) -> dict:
    """γ sensitivity to the damaged/ambiguous data (phase-1 ``Kv``, ``ε``, phase-2 ``E2``).

    Returns a JSON-ready dict (stored in the design file and rendered in the report):
    ``kv_phase1``, ``eps``, ``phase2_e2``, ``mu_exact_dscales``, ``hinf_margin_phase2``,
    ``mixed_margin`` (lists of rows) and ``seconds``.
    """
    t0 = time.perf_counter()
    return dict(kv_phase1=kv_study(opts), eps=eps_study(opts), phase2_e2=e2_study(opts),
                mu_exact_dscales=mu_exact_study(opts), hinf_margin_phase2=hinf_margin_study(opts),
                mixed_margin=mixed_margin_study(opts), seconds=time.perf_counter() - t0)
