"""The complete design of seed 000: every phase (1, 2) and method (h2, hinf, h2hinf, mu).

:func:`design_phase` builds the generalized plant of one phase, synthesises the four continuous
controllers, turns each into the digital controller the node runs (reduction with an error bound
+ Tustin at the control period, or direct discrete-time synthesis where that is not within the
tolerance), and evaluates continuous and sampled-data loops.  :func:`design_all` does both phases.
Nothing here imports ROS.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .. import seed000
from .discretize import (SampledDataNorms, c2d_tustin, c2d_zoh, d2c_tustin,
                         discrete_design_plant, residualize_states, sampled_data_norms,
                         weight_band_error)
from .generalized_plant import GeneralizedPlant, build_generalized_plant
from .h2 import dh2syn, h2syn, zero_d11
from .hinf import check_hinf_assumptions, hinfsyn
from .lti import SS, is_stable, lft_lower
from .mixed import (MixedProblem, MixedSynthesisError, bernstein_haddad, lmi_mixed_h2hinf,
                    mixed_plant_h2, mixed_plant_hinf)
from .mu import dk_iteration, mu_frequency_sweep
from .norms import h2_norm, hinf_norm
from .reduction import reduce_for_sampling
from .weights import PhaseParameters, seed_phase_parameters

__all__ = ["DesignOptions", "MethodDesign", "PhaseDesign", "design_phase", "design_all",
           "seed_mixed_weights", "METHODS", "closed_loop_norms", "band_limited_h2"]

METHODS: tuple[str, ...] = ("h2", "hinf", "h2hinf", "mu")


@dataclass(frozen=True)
class DesignOptions:
    """Options of the design run (defaults reproduce the documented choices).

    Attributes
    ----------
    dt : float
        Control period (s) of the digital controllers.
    kv_phase1 : float
        Phase-1 ``Kv`` (missing in seed Table 2).
    eps : float or None
        Performance-weight ``ε`` (absolute); ``None`` = ``0.01 %`` = ``1e-4``.
    hinf_rtol, hinf_margin : float
        Bisection tolerance and the distance of the central controller above ``γ_opt``.
    beta : float
        Mixed H2/H∞ ``β`` (``z∞ = E1 x + β E2 u``).
    phase2_e2 : float
        Entry of the repaired phase-2 ``E2 = [[0, 0], [0, 0], [e, 0], [0, e]]``.
    mixed_margin : float
        The mixed design is run at ``(1 + mixed_margin) γ_opt`` of its H∞ channel.
    mu_max_iter, mu_max_order : int
        D-K iterations and largest D-scale order.
    mu_grid : (float, float, int)
        μ frequency grid (rad/s): low, high, points.
    mu_dscale_rel : float
        Pointwise D-scales are the ones closest to the identity within this fraction of the
        optimum (:func:`~uarm_control.synthesis.mu.regularized_dscale`).
    sd_tolerance : float
        Largest relative difference of the sampled-data norms from the continuous ones before
        direct discrete-time synthesis is used.
    prewarp : float or None
        Tustin pre-warp frequency for the controllers (rad/s), ``None`` for plain Tustin.
    lmi_crosscheck : bool
        Run the LMI multi-objective cross-check of the mixed design.
    timeout : float
        Time limit (s) of each SLICOT call run in a worker.
    """

    dt: float = 1e-3
    kv_phase1: float = 20.0
    eps: float | None = None
    hinf_rtol: float = 1e-4
    hinf_margin: float = 1e-2
    beta: float = 0.1
    phase2_e2: float = 0.01
    mixed_margin: float = 1e-2
    mu_max_iter: int = 4
    mu_max_order: int = 4
    mu_grid: tuple[float, float, int] = (1e-6, 1e8, 280)
    mu_dscale_rel: float = 0.01
    sd_tolerance: float = 0.05
    prewarp: float | None = None
    lmi_crosscheck: bool = True
    timeout: float = 60.0


def seed_mixed_weights(phase: int, phase2_e2: float = seed000.PHASE2_E2_READING) -> tuple[np.ndarray, np.ndarray]:
    """``E1``, ``E2`` of the mixed design (seed 000, after Table 4), phase 2 repaired.

    Phase 1 as printed: ``E1 = [[1, 0, 0, −1], [0, 0, 0, 0]]``, ``E2 = [0, 0.01]ᵀ``.
    Phase 2 (printed 3×8 ``E1`` with a garbled entry and a 3×1 ``E2``): the garbled entry of row 1
    (column 6) is 0 by the pattern of row 2; a fourth zero row is added so that
    ``E2 = [[0, 0], [0, 0], [e, 0], [0, e]]`` gives ``R2 = e² I₂ > 0`` with ``E1ᵀ E2 = 0``.
    """
    if phase == 1:
        return np.array(seed000.E1_PHASE1), np.array(seed000.E2_PHASE1)
    if phase == 2:
        E1 = np.zeros(seed000.E1_PHASE2_SHAPE)
        for row, column, value in seed000.E1_PHASE2_ENTRIES:
            E1[row, column] = value
        E2 = np.zeros((seed000.E1_PHASE2_SHAPE[0], 2))
        E2[2, 0] = E2[3, 1] = phase2_e2
        return E1, E2
    raise ValueError("phase must be 1 or 2")


@dataclass
class MethodDesign:
    """One designed controller: continuous, digital, norms and method details."""

    phase: int
    method: str
    K: SS
    Kd: SS
    gamma: float | None
    continuous: dict
    sampled: SampledDataNorms
    digital: dict
    details: dict
    synthesis_plant: dict
    seconds: dict = field(default_factory=dict)


@dataclass
class PhaseDesign:
    """All designs of one phase."""

    phase: int
    params: PhaseParameters
    plant: GeneralizedPlant
    discrete_plant: GeneralizedPlant
    methods: dict[str, MethodDesign]
    notes: dict
    seconds: float = 0.0


def band_limited_h2(G: SS, omega_max: float, points: int = 6000) -> float:
    """``((1/π) ∫₀^ω_max ‖G(jω) − G(∞)‖_F² dω)^½``: the part of the H2 norm below ``ω_max``.

    Compared with the sampled-data H2 norm it shows how much of a loop's spectrum lies above
    the Nyquist frequency (which no sampled loop can reproduce).
    """
    w = np.concatenate([np.linspace(0.0, 1.0, 200)[:-1] * min(1.0, omega_max),
                        np.logspace(0, np.log10(omega_max), points)]) if omega_max > 1 \
        else np.linspace(0.0, omega_max, points)
    F = G.freqresp(w) - G.D[None]
    f = np.sum(np.abs(F) ** 2, axis=(1, 2))
    return float(np.sqrt(np.trapezoid(f, w) / np.pi))


def closed_loop_norms(P: SS, K: SS, ny: int, nu: int, band: float | None = None) -> dict:
    """Stability, H∞ norm (and its frequency) and strictly-proper H2 norm of ``F_l(P, K)``.

    With ``band`` (rad/s), also the band-limited H2 norm (:func:`band_limited_h2`).
    """
    cl = lft_lower(P, K, ny, nu)
    if not is_stable(cl):
        return dict(stable=False, hinf_norm=float("inf"), hinf_frequency=None,
                    h2_norm=float("inf"))
    g, w = hinf_norm(cl, return_frequency=True)
    out = dict(stable=True, hinf_norm=float(g), hinf_frequency=float(w),
               h2_norm=float(h2_norm(cl)))
    if band is not None:
        out["h2_norm_below_nyquist"] = band_limited_h2(cl, band)
    return out


def _within(sd: SampledDataNorms, cont: dict, tol: float) -> bool:
    return bool(sd.stable and abs(sd.hinf / cont["hinf_norm"] - 1) <= tol
                and abs(sd.h2 / cont["h2_norm"] - 1) <= tol)


def _digitalize(K: SS, P: SS, Pr: SS, Pd: SS, ny: int, nu: int, opts: DesignOptions,
                cont: dict, direct: Callable[[], tuple[SS, dict]] | None,
                objective: Callable[[SS], tuple[float, bool]], force_direct_compare: bool):
    """Reduce + Tustin; if not within tolerance, also direct discrete synthesis.

    The candidate run by the node is the better one by the method's own sampled-data
    objective (``objective(K_d) -> (score, admissible)``, lower is better).
    """
    t0 = time.perf_counter()
    dt = opts.dt
    red = reduce_for_sampling(K, cutoff=np.pi / dt)
    Kd = c2d_tustin(red.K, dt, opts.prewarp)
    sd = sampled_data_norms(Pd, Kd, ny, nu)
    cont_red = closed_loop_norms(P, red.K, ny, nu)
    inband = closed_loop_norms(Pr, K, ny, nu)
    within = _within(sd, cont, opts.sd_tolerance)
    info = dict(
        route="reduction+tustin", prewarp=opts.prewarp,
        reduction=dict(cutoff_rad_s=red.cutoff, fast_states_residualized=red.removed_fast,
                       slow_states_truncated=red.truncated_slow,
                       order_before=K.nx, order_after=red.K.nx,
                       error_bound_hinf=red.bound, error_hinf=red.error,
                       fast_hankel_singular_values=red.fast_hsv.tolist(),
                       continuous_loop_stable_with_reduced=cont_red["stable"]),
        reduced_tustin=dict(stable=sd.stable, hinf_norm=sd.hinf, h2_norm=sd.h2,
                            spectral_radius=sd.spectral_radius),
        continuous_inband_weight=dict(hinf_norm=inband["hinf_norm"],
                                      h2_norm=inband["h2_norm"]),
        within_tolerance=within,
        within_tolerance_of_inband=_within(sd, inband, opts.sd_tolerance),
        tolerance=opts.sd_tolerance)
    Kz = c2d_zoh(K, dt)
    sdz = sampled_data_norms(Pd, Kz, ny, nu)
    info["plain_zoh_full_order"] = dict(stable=sdz.stable, hinf_norm=sdz.hinf, h2_norm=sdz.h2)
    # the naive meaning of "discretised P": ZOH of the full plant, W_Delta pole included
    sdn = sampled_data_norms(c2d_zoh(P, dt), Kz, ny, nu)
    info["naive_full_plant_zoh"] = dict(stable=sdn.stable, hinf_norm=sdn.hinf, h2_norm=sdn.h2,
                                        note="ZOH of the full P (10^6 rad/s W_Delta pole "
                                             "aliased) with a ZOH of the full-order K")
    chosen, chosen_sd = Kd, sd
    if direct is not None and (not within or force_direct_compare):
        try:
            Kdd, dinfo = direct()
            sdd = sampled_data_norms(Pd, Kdd, ny, nu)
            info["direct"] = dict(dinfo, stable=sdd.stable, hinf_norm=sdd.hinf, h2_norm=sdd.h2,
                                  order=Kdd.nx)
            if not within:
                s_red, ok_red = objective(Kd) if sd.stable else (np.inf, False)
                s_dir, ok_dir = objective(Kdd) if sdd.stable else (np.inf, False)
                info["direct"]["objective"] = s_dir
                info["reduced_tustin"]["objective"] = s_red
                if (ok_dir and not ok_red) or (ok_dir == ok_red and s_dir < s_red):
                    chosen, chosen_sd = Kdd, sdd
                    info["route"] = "direct-discrete"
        except Exception as exc:  # noqa: BLE001 - the direct route is a fallback
            info["direct"] = dict(failed=f"{type(exc).__name__}: {exc}")
    info["seconds"] = time.perf_counter() - t0
    return chosen, chosen_sd, info


def _plant_dict(P: SS, partition: dict, **extra) -> dict:
    d = P.as_dict()
    d["partition"] = partition
    d.update(extra)
    return d


def design_phase(phase: int, opts: DesignOptions = DesignOptions(),
                 methods: tuple[str, ...] = METHODS,
                 log: Callable[[str], None] | None = None) -> PhaseDesign:
    """Design every requested method for one phase.

    Parameters
    ----------
    phase : {1, 2}
    opts : DesignOptions
    methods : tuple of str
        Subset of :data:`METHODS`.
    log : callable, optional
        Receives one progress line per method (with timings).
    """
    t_phase = time.perf_counter()
    params = seed_phase_parameters(phase, kv_phase1=opts.kv_phase1, eps=opts.eps)
    plant = build_generalized_plant(params)
    n = plant.nu
    ny, nu = plant.ny, plant.nu
    P = SS(plant.A, plant.B, plant.C, plant.D)
    Pr = residualize_states(P, np.arange(2 * n, 3 * n))   # W_Delta -> W_Delta(0), continuous
    check_hinf_assumptions(P, ny, nu)
    dplant = discrete_design_plant(plant, opts.dt)
    Pd = SS(dplant.A, dplant.B, dplant.C, dplant.D, opts.dt)
    Pt = d2c_tustin(Pd)      # bilinear image of the discrete plant (direct discrete synthesis)
    out: dict[str, MethodDesign] = {}
    notes = dict(weight_band_error=weight_band_error(plant, opts.dt))

    def sd_hinf(Kd):
        r = sampled_data_norms(Pd, Kd, ny, nu)
        return r.hinf, r.stable

    def sd_h2(Kd):
        r = sampled_data_norms(Pd, Kd, ny, nu)
        return r.h2, r.stable

    def record(method, K, gamma, details, synth_plant, t_syn, direct, compare=False,
               objective=None):
        cont = closed_loop_norms(P, K, ny, nu, band=np.pi / opts.dt)
        Kd, sd, dig = _digitalize(K, P, Pr, Pd, ny, nu, opts, cont, direct,
                                  objective or sd_hinf, compare)
        out[method] = MethodDesign(phase, method, K, Kd, gamma, cont, sd, dig, details,
                                   synth_plant, dict(synthesis=t_syn, digital=dig["seconds"]))
        if log:
            log(f"phase {phase} {method:7s} synthesis {t_syn:6.2f} s, digital "
                f"{dig['seconds']:5.2f} s ({dig['route']}): continuous ||.||inf = "
                f"{cont['hinf_norm']:.4f}, sampled-data ||.||inf = {sd.hinf:.4f}"
                + (f", gamma = {gamma:.4f}" if gamma is not None else ""))

    def direct_hinf():
        r = hinfsyn(Pt, ny, nu, rtol=opts.hinf_rtol, margin=opts.hinf_margin)
        return c2d_tustin(r.K, opts.dt), dict(method="bilinear image of the ZOH plant + "
                                                     "continuous H-infinity synthesis",
                                              gamma=r.gamma, gamma_opt=r.gamma_opt)

    if "h2" in methods:
        t = time.perf_counter()
        K = h2syn(P, ny, nu, timeout=opts.timeout, check=False)
        t_syn = time.perf_counter() - t

        def direct_h2():
            Kdd = dh2syn(zero_d11(Pd, ny, nu), ny, nu)
            return Kdd, dict(method="discrete Riccati H2 (predictor form) on the ZOH plant "
                                    "with D11 = 0")

        record("h2", K, None,
               dict(d11_treatment="synthesis on P with D11 := 0 (strictly proper K); "
                                  "h2_norm is that of the strictly proper part"),
               dict(note="P with D11 set to 0"), t_syn, direct_h2, objective=sd_h2)

    hinf_res = None
    if "hinf" in methods or "mu" in methods:
        t = time.perf_counter()
        hinf_res = hinfsyn(P, ny, nu, rtol=opts.hinf_rtol, margin=opts.hinf_margin,
                           check=False)
        t_hinf = time.perf_counter() - t
    if "hinf" in methods:
        r = hinf_res
        record("hinf", r.K, r.gamma,
               dict(gamma_opt=r.gamma_opt, gamma_lower=r.gamma_lower,
                    bisection_rtol=opts.hinf_rtol, margin=opts.hinf_margin,
                    feasibility_tests=r.iterations),
               dict(note="P"), t_hinf, direct_hinf, compare=True)

    if "h2hinf" in methods:
        t = time.perf_counter()
        b = plant.blocks()
        E1, E2 = seed_mixed_weights(phase, opts.phase2_e2)
        pb = MixedProblem(b["A"], b["B1"], b["B2"], b["C2"], b["D21"], E1, E2, opts.beta)
        Pinf = mixed_plant_hinf(pb)
        P2 = mixed_plant_h2(pb)
        g_opt = hinfsyn(Pinf, ny, nu, rtol=opts.hinf_rtol, margin=0.0).gamma_opt
        gamma = (1 + opts.mixed_margin) * g_opt
        res = None
        for _ in range(8):   # bounded: relax gamma if the continuation cannot reach it
            try:
                res = bernstein_haddad(pb, gamma)
                break
            except MixedSynthesisError:
                gamma *= 1.02
        if res is None:
            raise MixedSynthesisError("Bernstein-Haddad equations unsolvable near gamma_opt")
        t_syn = time.perf_counter() - t
        K = res.K
        # verification on the mixed channels
        cl_inf = lft_lower(Pinf, K, ny, nu)
        cl_2 = lft_lower(P2, K, ny, nu)
        J = h2_norm(cl_2) ** 2
        K_lqg = h2syn(P2, ny, nu, timeout=opts.timeout, check=False)
        J_lqg = h2_norm(lft_lower(P2, K_lqg, ny, nu)) ** 2
        from .hinf import hinf_central
        K_c = hinf_central(Pinf, ny, nu, gamma)
        J_c = h2_norm(lft_lower(P2, K_c, ny, nu)) ** 2
        details = dict(
            gamma_channel="w -> z_inf = E1 x + beta E2 u (R1inf = R1, R2inf = beta^2 R2)",
            gamma_opt_channel=g_opt, margin=opts.mixed_margin, beta=opts.beta,
            E1=E1.tolist(), E2=E2.tolist(),
            hinf_channel_norm=hinf_norm(cl_inf), h2_cost_J=J,
            auxiliary_cost_bound=res.aux_cost, h2_cost_lqg=J_lqg,
            h2_cost_central_hinf_same_gamma=J_c,
            riccati_residuals=res.residuals, continuation_steps=res.steps,
            newton_function_evaluations=res.newton_iterations,
            phat_min_eig=float(np.linalg.eigvalsh(res.Phat).min()))
        if opts.lmi_crosscheck:
            t2 = time.perf_counter()
            try:
                lm = lmi_mixed_h2hinf(pb, gamma)
                cli = lft_lower(Pinf, lm.K, ny, nu)
                cl2 = lft_lower(P2, lm.K, ny, nu)
                ok = is_stable(cli)
                details["lmi"] = dict(status=lm.status, solver=lm.solver,
                                      h2_cost_J=h2_norm(cl2) ** 2 if ok else None,
                                      h2_cost_bound=lm.h2_bound ** 2,
                                      hinf_channel_norm=hinf_norm(cli) if ok else None,
                                      stable=ok, seconds=time.perf_counter() - t2)
            except MixedSynthesisError as exc:
                details["lmi"] = dict(status=f"failed: {exc}", seconds=time.perf_counter() - t2)
        synth = _plant_dict(P2, dict(nw=pb.B1.shape[1], nu=nu, nz=E1.shape[0], ny=ny),
                            note="H2 channel z2 = E1 x + E2 u; the H-infinity channel uses "
                                 "beta E2 in place of E2", E1=E1.tolist(), E2=E2.tolist(),
                            beta=opts.beta)

        Pinf_d = c2d_zoh(Pinf, opts.dt)
        P2_d = c2d_zoh(P2, opts.dt)

        def mixed_objective(Kd):
            ri = sampled_data_norms(Pinf_d, Kd, ny, nu)
            r2 = sampled_data_norms(P2_d, Kd, ny, nu)
            return r2.h2 ** 2, bool(ri.stable and ri.hinf <= gamma * (1 + opts.sd_tolerance))

        def direct_mixed():
            # the discrete problem keeps the seed's structure: ZOH leaves C = E1 and
            # D12 = E2 (resp. beta E2) unchanged. Solved by the discrete-time LMIs.
            # The W_Delta states are residualised first, as in the discrete design plant (their
            # ZOH image is a one-sample delay scaled by 1e-6); for phase 2 this turns the
            # -1000 x_WDelta terms of E1 into a -1e-3 u feedthrough, which the LMIs accept.
            nwp, nzp = pb.B1.shape[1], E1.shape[0]
            idx = np.arange(2 * n, 3 * n)
            P2r = c2d_zoh(residualize_states(P2, idx), opts.dt)
            Pir = c2d_zoh(residualize_states(Pinf, idx), opts.dt)
            pbd = MixedProblem(P2r.A, P2r.B[:, :nwp], P2r.B[:, nwp:], P2r.C[nzp:],
                               P2r.D[nzp:, :nwp], P2r.C[:nzp], P2r.D[:nzp, nwp:], opts.beta)
            g_d = hinfsyn(d2c_tustin(Pinf_d), ny, nu, rtol=opts.hinf_rtol,
                          margin=0.0).gamma_opt
            g_use = max(gamma, (1 + opts.mixed_margin) * g_d)
            lm = lmi_mixed_h2hinf(pbd, g_use, dt=opts.dt,
                                  hinf_output=(Pir.C[:nzp], Pir.D[:nzp, nwp:]))
            return lm.K, dict(method="discrete-time multi-objective LMI (Scherer-Gahinet-"
                                     "Chilali, common Lyapunov matrix) on the ZOH mixed plant",
                              gamma=g_use, gamma_opt_discrete_channel=g_d, status=lm.status)

        record("h2hinf", K, gamma, details, synth, t_syn, direct_mixed,
               objective=mixed_objective)
        # sampled-data check of the mixed channels
        md = out["h2hinf"]
        sdi = sampled_data_norms(Pinf_d, md.Kd, ny, nu)
        sd2 = sampled_data_norms(P2_d, md.Kd, ny, nu)
        md.details["sampled_data_channels"] = dict(hinf_channel_norm=sdi.hinf,
                                                   h2_cost_J=sd2.h2 ** 2, stable=sdi.stable)

    if "mu" in methods:
        t = time.perf_counter()
        lo, hi, npts = opts.mu_grid
        omega = np.logspace(np.log10(lo), np.log10(hi), int(npts))
        dk = dk_iteration(P, n, plant.nw2, nu, plant.nz2, ny, max_iter=opts.mu_max_iter,
                          max_order=opts.mu_max_order, omega=omega, margin=opts.hinf_margin,
                          rtol=opts.hinf_rtol, dscale_rel=opts.mu_dscale_rel)
        t_syn = time.perf_counter() - t
        its = [dict(index=it.index, gamma=it.gamma, mu_peak=it.mu_peak,
                    mu_peak_frequency=it.mu_peak_frequency, dscale_order=it.dscale_order,
                    dscale_fit_rms_log=it.dscale_fit_rms, scaled_peak_with_fit=it.scaled_fit_peak,
                    controller_order=it.controller_order, accepted=it.accepted,
                    seconds=it.seconds) for it in dk.iterations]
        best = [it for it in dk.iterations if it.accepted][-1]
        details = dict(iterations=its, mu_peaks=dk.peaks, gammas=dk.gammas,
                       best_iteration=best.index, grid=dict(lo=lo, hi=hi, points=int(npts)),
                       block_structure="diag(Delta_u (n x n, w1 <- z1), Delta_p (n x n, "
                                       "w2 <- z2)), D = diag(d I_n, I_n)")
        if dk.dscale is not None:
            details["dscale"] = dict(gain=dk.dscale.gain, zeros=list(dk.dscale.zeros),
                                     poles=list(dk.dscale.poles), order=dk.dscale.order,
                                     form="d(s) = gain * prod (s + z_i)/(s + p_i), on (z1, w1)")

        def direct_mu():
            dkt = dk_iteration(Pt, n, plant.nw2, nu, plant.nz2, ny, max_iter=opts.mu_max_iter,
                               max_order=opts.mu_max_order, omega=omega,
                               margin=opts.hinf_margin, rtol=opts.hinf_rtol,
                               dscale_rel=opts.mu_dscale_rel)
            best_d = [it for it in dkt.iterations if it.accepted][-1]
            return c2d_tustin(dkt.K, opts.dt), dict(method="D-K iteration on the bilinear "
                                                           "image of the ZOH plant",
                                                    mu_peaks=dkt.peaks, gammas=dkt.gammas,
                                                    gamma=best_d.gamma)

        w_d = np.linspace(1e-6, np.pi / opts.dt, 2000)

        def mu_objective(Kd):
            cl = lft_lower(Pd, Kd, ny, nu)
            if not is_stable(cl):
                return np.inf, False
            return float(mu_frequency_sweep(cl, n, w_d)[0].max()), True

        record("mu", dk.K, best.gamma, details, dict(note="P; iterations >= 2 use the "
                                                         "D-scaled plant"), t_syn, direct_mu,
               objective=mu_objective)
        md = out["mu"]
        mud, _ = mu_frequency_sweep(lft_lower(Pd, md.Kd, ny, nu), n, w_d)
        md.details["sampled_data_mu_peak"] = float(mud.max())

    return PhaseDesign(phase, params, plant, dplant, out, notes,
                       time.perf_counter() - t_phase)


def design_all(opts: DesignOptions = DesignOptions(), phases=(1, 2),
               methods: tuple[str, ...] = METHODS,
               log: Callable[[str], None] | None = None) -> dict[int, PhaseDesign]:
    """:func:`design_phase` for every phase."""
    return {ph: design_phase(ph, opts, methods, log) for ph in phases}
