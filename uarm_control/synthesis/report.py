"""Sensitivity studies, figures and the ``docs/design.md`` report, all from one ``design`` run."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .. import seed000
from .generalized_plant import build_generalized_plant
from .hinf import hinfsyn
from .lti import SS, lft_lower
from .mixed import MixedProblem, mixed_plant_hinf
from .mu import mu_frequency_sweep
from .weights import (performance_weight_value, seed_phase_parameters,
                      uncertainty_weight_value)

__all__ = ["sensitivity_studies", "make_figures", "render_report", "SEED_TABLE5"]

#: Seed 000, Table 5 (γ values as printed)
SEED_TABLE5 = seed000.TABLE_5

KV_SWEEP = (2.0, 5.0, 2.0 * np.sqrt(20.0), 10.0, 15.0, 20.0, 25.0, 30.0, 40.0)


def _gamma_opt(params) -> float:
    plant = build_generalized_plant(params)
    P = SS(plant.A, plant.B, plant.C, plant.D)
    return hinfsyn(P, plant.ny, plant.nu, margin=0.0).gamma_opt


def sensitivity_studies(opts) -> dict:
    """γ sensitivity to the damaged/ambiguous data (phase-1 ``Kv``, ``ε``, phase-2 ``E2``).

    Returns a JSON-ready dict (stored in the design file and rendered in the report).
    """
    from .pipeline import seed_mixed_weights
    t0 = time.perf_counter()
    kv = [dict(Kv=float(k), gamma_opt=_gamma_opt(seed_phase_parameters(
        1, kv_phase1=k, eps=opts.eps))) for k in KV_SWEEP]
    eps = []
    for e in (1e-4, 1e-2):
        eps.append(dict(eps=e, **{f"phase{ph}_gamma_opt": _gamma_opt(seed_phase_parameters(
            ph, kv_phase1=opts.kv_phase1, eps=e)) for ph in (1, 2)}))
    e2 = []
    params = seed_phase_parameters(2, kv_phase1=opts.kv_phase1, eps=opts.eps)
    plant = build_generalized_plant(params)
    b = plant.blocks()
    for val in (10.0, 1.0, 0.1, 0.01):
        E1, E2 = seed_mixed_weights(2, val)
        pb = MixedProblem(b["A"], b["B1"], b["B2"], b["C2"], b["D21"], E1, E2, opts.beta)
        g = hinfsyn(mixed_plant_hinf(pb), plant.ny, plant.nu, margin=0.0).gamma_opt
        e2.append(dict(E2_entry=val, gamma_opt_channel=g))
    mu_exact = []
    from .mu import dk_iteration
    from .norms import h2_norm, hinf_norm
    lo, hi, npts = opts.mu_grid
    omega = np.logspace(np.log10(lo), np.log10(hi), int(npts))
    for ph in (1, 2):
        pl = build_generalized_plant(seed_phase_parameters(ph, kv_phase1=opts.kv_phase1,
                                                           eps=opts.eps))
        P = SS(pl.A, pl.B, pl.C, pl.D)
        n = pl.nu
        dk = dk_iteration(P, n, n, n, n, n, max_iter=opts.mu_max_iter,
                          max_order=opts.mu_max_order, omega=omega, margin=opts.hinf_margin,
                          rtol=opts.hinf_rtol, dscale_rel=0.0)
        mu_exact.append(dict(phase=ph, mu_peaks=dk.peaks, gammas=dk.gammas,
                             hinf_norm_on_P=hinf_norm(lft_lower(P, dk.K, n, n))))
    # H-infinity margin: naive discretisation (ZOH of full P and K) vs the route used here
    from .discretize import c2d_tustin, c2d_zoh, discrete_design_plant, sampled_data_norms
    from .reduction import reduce_for_sampling
    margins = []
    pl = build_generalized_plant(seed_phase_parameters(2, kv_phase1=opts.kv_phase1,
                                                       eps=opts.eps))
    P = SS(pl.A, pl.B, pl.C, pl.D)
    dpl = discrete_design_plant(pl, opts.dt)
    Pd = SS(dpl.A, dpl.B, dpl.C, dpl.D, opts.dt)
    for mg in (1e-2, 1e-3, 1e-4):
        r = hinfsyn(P, 2, 2, rtol=opts.hinf_rtol, margin=mg)
        naive = sampled_data_norms(c2d_zoh(P, opts.dt), c2d_zoh(r.K, opts.dt), 2, 2)
        red = reduce_for_sampling(r.K, np.pi / opts.dt)
        ours = sampled_data_norms(Pd, c2d_tustin(red.K, opts.dt, opts.prewarp), 2, 2)
        margins.append(dict(margin=mg, gamma=r.gamma,
                            continuous=hinf_norm(lft_lower(P, r.K, 2, 2)),
                            naive_sampled=naive.hinf, ours_sampled=ours.hinf,
                            controller_gain_nyquist=float(np.linalg.norm(
                                r.K.evaluate(1j * np.pi / opts.dt), 2))))
    # mixed design: the price of pushing gamma towards the channel optimum
    from .mixed import bernstein_haddad, mixed_plant_h2
    mixed = []
    for ph in (1, 2):
        pl = build_generalized_plant(seed_phase_parameters(ph, kv_phase1=opts.kv_phase1,
                                                           eps=opts.eps))
        b = pl.blocks()
        E1, E2 = seed_mixed_weights(ph, opts.phase2_e2)
        pb = MixedProblem(b["A"], b["B1"], b["B2"], b["C2"], b["D21"], E1, E2, opts.beta)
        P = SS(pl.A, pl.B, pl.C, pl.D)
        g0 = hinfsyn(mixed_plant_hinf(pb), pl.ny, pl.nu, margin=0.0).gamma_opt
        for mg in (0.1, 0.5):       # the design margin itself is the design run's row
            r = bernstein_haddad(pb, (1 + mg) * g0)
            J = h2_norm(lft_lower(mixed_plant_h2(pb), r.K, pl.ny, pl.nu)) ** 2
            mixed.append(dict(phase=ph, margin=mg, gamma=(1 + mg) * g0, h2_cost_J=J,
                              hinf_norm_on_P=hinf_norm(lft_lower(P, r.K, pl.ny, pl.nu))))
    return dict(kv_phase1=kv, eps=eps, phase2_e2=e2, mu_exact_dscales=mu_exact,
                hinf_margin_phase2=margins, mixed_margin=mixed,
                seconds=time.perf_counter() - t0)


# ----------------------------------------------------------------------------- figures
_COLORS = dict(h2="tab:blue", hinf="tab:red", h2hinf="tab:green", mu="tab:purple")
_LABELS = dict(h2="$H_2$", hinf=r"$H_\infty$", h2hinf=r"$H_2/H_\infty$", mu=r"$\mu$")


def _sigma(G: np.ndarray) -> np.ndarray:
    return np.linalg.norm(G, ord=2, axis=(1, 2))


def _loop_tf(plant, K: SS, omega: np.ndarray):
    """``S = (I − G K)⁻¹`` and ``K S`` (positive feedback ``u = K y``, ``y = G u + ...``)."""
    ny = plant.ny
    # G: u -> y of the generalized plant (P22)
    P = SS(plant.A, plant.B[:, plant.nw:], plant.C[plant.nz:], plant.D[plant.nz:, plant.nw:],
           plant.dt)
    Gf = P.freqresp(omega)
    Kf = K.freqresp(omega)
    eye = np.eye(ny)[None]
    S = np.linalg.inv(eye - Gf @ Kf)
    return S, Kf @ S


def make_figures(designs: dict, outdir: str | Path, dt: float) -> list[Path]:
    """Singular-value plots of S, KS with the weights (eqs. 24--25), μ per iteration, and the
    sampled-data vs continuous closed loops.  Returns the written PNG paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    files = []
    nyq = np.pi / dt
    w = np.logspace(-5, 7, 1200)
    wd = np.logspace(-5, np.log10(nyq), 800)
    for ph, pd in designs.items():
        plant, par = pd.plant, pd.params
        We = np.abs(performance_weight_value(1j * w, par.Ms, par.wb, par.eps))
        Wd = np.abs(uncertainty_weight_value(1j * w, par.Mu, par.wbc, par.eps1))
        ghinf = pd.methods["hinf"].gamma if "hinf" in pd.methods else None
        for kind in ("S", "KS"):
            fig, ax = plt.subplots(figsize=(7.5, 4.6))
            for m, md in pd.methods.items():
                S, KS = _loop_tf(plant, md.K, w)
                ax.loglog(w, _sigma(S if kind == "S" else KS), color=_COLORS[m],
                          label=f"{_LABELS[m]} (continuous)", zorder=3)
                Sd, KSd = _loop_tf(pd.discrete_plant, md.Kd, wd)
                ax.loglog(wd, _sigma(Sd if kind == "S" else KSd), color=_COLORS[m], ls=":",
                          lw=2.0, label=f"{_LABELS[m]} (discrete, dt={dt:g} s)", zorder=4)
            bound = 1.0 / (We if kind == "S" else Wd)
            name = r"$1/|W_e|$" if kind == "S" else r"$1/|W_\Delta|$"
            ax.loglog(w, bound, "k-", lw=1.6, label=name, zorder=2)
            if ghinf:
                ax.loglog(w, ghinf * bound, "k--", lw=1.0, zorder=2,
                          label=fr"$\gamma_{{H_\infty}}$ {name} ($\gamma$={ghinf:.3f})")
            ax.axvline(nyq, color="gray", lw=0.8)
            lo = max(ax.get_ylim()[0], 1e-7)
            ax.set_ylim(lo, ax.get_ylim()[1])
            ax.set_xlabel("frequency (rad/s)")
            ax.set_ylabel(r"$\bar\sigma$")
            title = ("sensitivity $S=(I-GK)^{-1}$ vs eq. (24)" if kind == "S"
                     else "control sensitivity $KS$ vs eq. (25)")
            ax.set_title(f"Phase {ph}: {title} (gray: Nyquist $\\pi/dt$)", fontsize=10)
            ax.grid(True, which="major", alpha=0.4)
            ax.legend(fontsize=7, ncol=2, loc="best")
            fig.tight_layout()
            f = outdir / f"phase{ph}_{kind}.png"
            fig.savefig(f, dpi=110)
            plt.close(fig)
            files.append(f)
        # weights alone (Bode magnitude of 1/W_e, 1/W_Delta)
        fig, ax = plt.subplots(figsize=(7.0, 4.0))
        ax.loglog(w, 1.0 / We, label=r"$1/|W_e|$ (bound on $|S|$)")
        ax.loglog(w, 1.0 / Wd, label=r"$1/|W_\Delta|$ (bound on $|KS|$)")
        ax.axvline(nyq, color="gray", lw=0.8, label=r"Nyquist $\pi/dt$")
        ax.set_xlabel("frequency (rad/s)")
        ax.set_ylabel("magnitude")
        ax.set_title(fr"Phase {ph} weights: $M_s$={par.Ms:g}, $\omega_b$={par.wb:g}, "
                     fr"$\varepsilon$={par.eps:g}; $M_u$={par.Mu:g}, "
                     fr"$\omega_{{bc}}$={par.wbc:g}, $\varepsilon_1$={par.eps1:g}", fontsize=10)
        ax.grid(True, which="major", alpha=0.4)
        ax.legend(fontsize=8)
        fig.tight_layout()
        f = outdir / f"phase{ph}_weights.png"
        fig.savefig(f, dpi=110)
        plt.close(fig)
        files.append(f)
        # mu of the closed loops
        if "mu" in pd.methods:
            md = pd.methods["mu"]
            fig, ax = plt.subplots(figsize=(7.0, 4.0))
            P = SS(plant.A, plant.B, plant.C, plant.D)
            for m, mdd in pd.methods.items():
                N = lft_lower(P, mdd.K, plant.ny, plant.nu)
                mu, _ = mu_frequency_sweep(N, plant.nu, w)
                ax.semilogx(w, mu, color=_COLORS[m], label=f"{_LABELS[m]} controller")
            Pd = SS(pd.discrete_plant.A, pd.discrete_plant.B, pd.discrete_plant.C,
                    pd.discrete_plant.D, dt)
            Nd = lft_lower(Pd, md.Kd, plant.ny, plant.nu)
            mud, _ = mu_frequency_sweep(Nd, plant.nu, wd)
            ax.semilogx(wd, mud, color=_COLORS["mu"], ls=":", lw=2.0,
                        label=r"$\mu$ controller, discrete loop")
            ax.axvline(nyq, color="gray", lw=0.8)
            ax.set_xlabel("frequency (rad/s)")
            ax.set_ylabel(r"$\mu$ upper bound (exact here)")
            peaks = ", ".join(f"{p:.3f}" for p in md.details.mu_peaks)
            ax.set_title(f"Phase {ph}: robust performance $\\mu$ (D-K peaks: {peaks})",
                         fontsize=10)
            ax.grid(True, which="major", alpha=0.4)
            ax.legend(fontsize=8)
            fig.tight_layout()
            f = outdir / f"phase{ph}_mu.png"
            fig.savefig(f, dpi=110)
            plt.close(fig)
            files.append(f)
    return files


# ----------------------------------------------------------------------------- report
def _g(x, fmt="{:.4f}"):
    if x is None:
        return "–"
    if isinstance(x, str):
        return x
    return fmt.format(x)


def render_report(data: dict, figures: list[Path] | None, path: str | Path,
                  command: str) -> Path:
    """Write ``docs/design.md`` from the design-file dictionary of one run."""
    path = Path(path)
    ph = data["phases"]
    L = []
    add = L.append
    add("# Robust controller synthesis: results")
    add("")
    add("<!-- generated by `design`; do not edit by hand -->")
    add(f"Every number on this page comes from one run of `{command}` "
        f"(dt = {data['dt']:g} s, {data['timings_s']['total']:.2f} s for all syntheses on "
        f"the machine that generated it, figures not included; versions: "
        + ", ".join(f"{k} {v}" for k, v in data["versions"].items()) + ").")
    add("Modelling and reading choices are in `docs/assumptions.md` (*Synthesis*).")
    add("")
    add("## γ per method and phase (seed 000, Table 5)")
    add("")
    add("| controller | phase 1 (here) | phase 1 (seed) | phase 2 (here) | phase 2 (seed) |")
    add("|---|---|---|---|---|")

    def m(p, meth):
        return ph[str(p)]["methods"].get(meth)

    row = ["H∞: γ_opt (bisection, rtol "
           f"{data['options']['hinf_rtol']:g})"]
    for p in (1, 2):
        e = m(p, "hinf")
        row += [_g(e["details"]["gamma_opt"]) if e else "–",
                _g(SEED_TABLE5[p]["hinf"], "{}")]
    add("| " + " | ".join(row) + " |")
    row = [f"H∞: central controller level γ = (1 + {data['options']['hinf_margin']:g}) γ_opt"]
    for p in (1, 2):
        e = m(p, "hinf")
        row += [_g(e["continuous"]["gamma"]) if e else "–", ""]
    add("| " + " | ".join(row) + " |")
    row = ["H2/H∞: γ of the constrained channel w → E1x + βE2u"]
    for p in (1, 2):
        e = m(p, "h2hinf")
        row += [_g(e["continuous"]["gamma"]) if e else "–", _g(SEED_TABLE5[p]["h2hinf"], "{}")]
    add("| " + " | ".join(row) + " |")
    row = ["H2/H∞: γ_opt of that channel"]
    for p in (1, 2):
        e = m(p, "h2hinf")
        row += [_g(e["details"]["gamma_opt_channel"]) if e else "–", ""]
    add("| " + " | ".join(row) + " |")
    for meth, label in (("hinf", "H∞"), ("h2hinf", "H2/H∞"), ("mu", "μ")):
        row = [f"{label}: γ of the exported discrete controller (route)"]
        for p in (1, 2):
            e = m(p, meth)
            row += [f"{_g(e['gamma'])} ({e['digital']['route']})" if e else "–", ""]
        add("| " + " | ".join(row) + " |")
    nit = max(len(m(p, "mu")["details"]["iterations"]) if m(p, "mu") else 0 for p in (1, 2))
    for i in range(nit):
        row = [f"μ iteration {i + 1}: γ of the (scaled) H∞ step / μ peak"]
        for p in (1, 2):
            e = m(p, "mu")
            its = e["details"]["iterations"] if e else []
            if i < len(its):
                it = its[i]
                acc = "" if it["accepted"] else " (rejected)"
                row.append(f"{it['gamma']:.4f} / {it['mu_peak']:.4f}{acc}")
            else:
                row.append("–")
            seedmu = SEED_TABLE5[p]["mu"]
            row.append(_g(seedmu[i], "{}") if i < len(seedmu) else "")
        add("| " + " | ".join(row) + " |")
    add("")
    add("The seed's μ column is read as the γ of the H∞ step of each D-K iteration (its "
        "iteration 1 equals the H∞ γ); the μ peak (upper bound = exact value for two full "
        "blocks, checked against a lower bound) of the unscaled closed loop is shown next to it. "
        "Differences from the seed: see *Why the numbers differ* below.")
    add("")
    add("## Continuous and sampled-data closed loops")
    add("")
    add("Norms of w = [w1, w2] → z = [z1, z2]. *continuous*: F_l(P, K) with the full-order "
        "continuous controller; *sampled-data*: F_l(P_d, K_d), P_d the discrete design plant "
        "(W_Δ → W_Δ(0), ZOH), K_d the discrete controller in the design file (the one the "
        "node runs). H2 = norm of the strictly proper part (the full one is infinite); the "
        "sampled-data H2 is the continuous-equivalent sqrt(Σ‖g_k‖²/dt). *below Nyquist*: the "
        "part of the continuous H2 norm from frequencies below π/dt.")
    add("")
    add("| phase | method | γ | cont. ‖·‖∞ | s-d ‖·‖∞ | cont. H2 | cont. H2 below Nyquist | "
        "s-d H2 | digital route | order cont → disc | reduction ‖K−K_r‖∞ (bound) |")
    add("|---|---|---|---|---|---|---|---|---|---|---|")
    for p in (1, 2):
        for meth, e in ph[str(p)]["methods"].items():
            c, sd, dg = e["continuous"], e["sampled_data"], e["digital"]
            red = dg["reduction"]
            add(f"| {p} | {meth} | {_g(e['gamma'])} | {_g(c['hinf_norm'])} | "
                f"{_g(sd['hinf_norm'])} | {_g(c['h2_norm'])} | "
                f"{_g(c.get('h2_norm_below_nyquist'))} | {_g(sd['h2_norm'])} | {dg['route']} | "
                f"{len(e['controller']['A'])} → {len(e['discrete_controller']['A'])} | "
                f"{_g(red['error_hinf'], '{:.3g}')} ({_g(red['error_bound_hinf'], '{:.3g}')}) |")
    add("")
    add("The reduction error is the computed ‖K − K_r‖∞ of the continuous controllers, the bound "
        "2Σσ of the removed Hankel singular values; where the removed mode is uncontrollable "
        "or unobservable (the W_Δ copy in the mixed controllers) the bound is ≈ 0 and the "
        "computed error is floating-point noise relative to ‖K‖∞ (those controllers have DC "
        "gains of order 10⁶ from W_e's near-integrator).")
    add("")
    add("W_Δ in P_d: largest relative magnitude error of W_Δ ≈ W_Δ(0) over [0, π/dt]: "
        + ", ".join(f"phase {p} {100 * ph[str(p)]['notes']['weight_band_error']:.2f} %"
                    for p in (1, 2) if str(p) in ph) + ".")
    add("")
    add("Digital route details (‖·‖∞ / H2 of the sampled-data loop):")
    add("")
    add("| phase | method | reduced + Tustin | direct discrete synthesis | plain ZOH of the "
        "full-order controller | within 5 % of continuous? |")
    add("|---|---|---|---|---|---|")
    for p in (1, 2):
        for meth, e in ph[str(p)]["methods"].items():
            dg = e["digital"]
            rt = dg["reduced_tustin"]
            d = dg.get("direct")
            if d is None:
                ds = "not needed"
            elif "failed" in d:
                ds = f"failed: {d['failed'][:80]}"
            else:
                ds = f"{_g(d['hinf_norm'])} / {_g(d['h2_norm'])}"
                if "gamma" in d:
                    ds += f" (γ = {_g(d['gamma'])})"
            z = dg["plain_zoh_full_order"]
            add(f"| {p} | {meth} | {_g(rt['hinf_norm'])} / {_g(rt['h2_norm'])} | {ds} | "
                f"{_g(z['hinf_norm'])} / {_g(z['h2_norm'])} | "
                f"{'yes' if dg['within_tolerance'] else 'no'} |")
    add("")
    add("The route run by the node is *reduction+tustin* when both sampled-data norms are "
        "within 5 % of the continuous ones; otherwise the direct discrete design is also "
        "computed and the better one by the method's own sampled-data objective is exported "
        "(H∞ norm, H2 norm, μ peak, or the mixed H2 cost subject to the H∞ bound).")
    add("")
    add("The naive route of the issue (ZOH of the full generalized plant including the "
        "10⁶ rad/s W_Δ pole, with a ZOH of the full-order controller):")
    add("")
    add("| phase | method | sampled-data ‖·‖∞, naive | continuous ‖·‖∞ |")
    add("|---|---|---|---|")
    for p in (1, 2):
        for meth, e in ph[str(p)]["methods"].items():
            nv = e["digital"].get("naive_full_plant_zoh")
            if nv:
                add(f"| {p} | {meth} | {_g(nv['hinf_norm'])} | {_g(e['continuous']['hinf_norm'])} |")
    add("")
    add("## Mixed H2/H∞ (Bernstein–Haddad) checks")
    add("")
    add("H2 cost J = ‖w → E1x + E2u‖₂² and the constraint ‖w → E1x + βE2u‖∞ ≤ γ (β = "
        f"{data['options']['beta']}).")
    add("")
    add("| phase | γ | ‖T_z∞w‖∞ (cont.) | ‖T_z∞w‖∞ (s-d) | J H2-optimal (LQG) | J mixed (B&H) | "
        "B&H bound tr(Q̃R̃) | J central H∞ at γ | LMI: J / ‖T_z∞w‖∞ / status | "
        "Riccati residuals (15, 16, 17) |")
    add("|---|---|---|---|---|---|---|---|---|---|")
    for p in (1, 2):
        e = m(p, "h2hinf")
        if not e:
            continue
        d = e["details"]
        lm = d.get("lmi", {})
        lms = (f"{_g(lm.get('h2_cost_J'), '{:.4g}')} / {_g(lm.get('hinf_channel_norm'))} / "
               f"{lm.get('status')}") if lm else "not run"
        r = d["riccati_residuals"]
        sdc = d.get("sampled_data_channels", {})
        add(f"| {p} | {_g(e['continuous']['gamma'])} | {_g(d['hinf_channel_norm'])} | "
            f"{_g(sdc.get('hinf_channel_norm'))} | {_g(d['h2_cost_lqg'], '{:.4g}')} | "
            f"{_g(d['h2_cost_J'], '{:.4g}')} | {_g(d['auxiliary_cost_bound'], '{:.4g}')} | "
            f"{_g(d['h2_cost_central_hinf_same_gamma'], '{:.4g}')} | {lms} | "
            f"{r['eq15']:.1e}, {r['eq16']:.1e}, {r['eq17']:.1e} |")
    add("")
    st = data.get("studies")
    if st:
        add("## Damaged or ambiguous data: how the choices move γ")
        add("")
        add(f"Phase-1 Kv (Table 2 lost it; chosen Kv = {data['options']['kv_phase1']:g}): "
            "optimal H∞ γ of phase 1.")
        add("")
        add("| Kv | " + " | ".join(f"{r['Kv']:.3g}" for r in st["kv_phase1"]) + " |")
        add("|---|" + "---|" * len(st["kv_phase1"]))
        add("| γ_opt | " + " | ".join(f"{r['gamma_opt']:.4f}" for r in st["kv_phase1"]) + " |")
        add("")
        add("Performance-weight ε (Table 3 prints 0.01 under “ε (%)”; used: 0.01 % = 1e-4):")
        add("")
        add("| ε | phase 1 γ_opt | phase 2 γ_opt |")
        add("|---|---|---|")
        for r in st["eps"]:
            add(f"| {r['eps']:g} | {r['phase1_gamma_opt']:.4f} | {r['phase2_gamma_opt']:.4f} |")
        add("")
        add("Phase-2 E2 magnitude (printed 10 in a 3×1 vector; used: "
            f"{data['options']['phase2_e2']:g} on two added rows): optimal γ of the mixed "
            "design's constrained channel (seed Table 5: 0.999).")
        add("")
        add("| E2 entry | " + " | ".join(f"{r['E2_entry']:g}" for r in st["phase2_e2"]) + " |")
        add("|---|" + "---|" * len(st["phase2_e2"]))
        add("| γ_opt(z∞) | " + " | ".join(f"{r['gamma_opt_channel']:.4f}"
                                          for r in st["phase2_e2"]) + " |")
        add("")
        add("H∞ central controller: distance above γ_opt (phase 2). The naive sampled-data "
            "norm (ZOH of the full P with its 10⁶ rad/s W_Δ pole, ZOH of the full-order K) "
            "grows with the controller's gain at the Nyquist frequency as γ → γ_opt; the route "
            "used here (W_Δ → W_Δ(0) in P_d, fast modes residualised, Tustin) does not.")
        add("")
        add("| margin | γ | continuous ‖·‖∞ | σ̄(K(jπ/dt)) | naive sampled-data ‖·‖∞ | "
            "sampled-data ‖·‖∞ "
            "(this route) |")
        add("|---|---|---|---|---|---|")
        for r in st["hinf_margin_phase2"]:
            add(f"| {r['margin']:g} | {r['gamma']:.4f} | {r['continuous']:.4f} | "
                f"{r['controller_gain_nyquist']:.1f} | {r['naive_sampled']:.3f} | "
                f"{r['ours_sampled']:.4f} |")
        add("")
        add("Mixed H2/H∞: distance of γ above the channel optimum (used: "
            f"{data['options']['mixed_margin']:g}). J = H2 cost of the mixed problem; "
            "‖F_l(P, K)‖∞ on the seed's weighted plant.")
        add("")
        add("| phase | margin | γ | J | ‖F_l(P, K)‖∞ |")
        add("|---|---|---|---|---|")
        for p in (1, 2):
            e = m(p, "h2hinf")
            if e:
                add(f"| {p} | {e['details']['margin']:g} (design) | "
                    f"{e['continuous']['gamma']:.4f} | {e['details']['h2_cost_J']:.4g} | "
                    f"{e['continuous']['hinf_norm']:.3f} |")
        for r in st["mixed_margin"]:
            add(f"| {r['phase']} | {r['margin']:g} | {r['gamma']:.4f} | {r['h2_cost_J']:.4g} | "
                f"{r['hinf_norm_on_P']:.3f} |")
        add("")
    add("## Timings (this run)")
    add("")
    add("| phase | method | synthesis (s) | digital controller (s) |")
    add("|---|---|---|---|")
    for p, tm in data["timings_s"]["per_method"].items():
        for meth, t in tm.items():
            add(f"| {p} | {meth} | {t['synthesis']:.3f} | {t['digital']:.3f} |")
    for p in (1, 2):
        e = m(p, "h2hinf")
        if e and e["details"].get("lmi", {}).get("seconds") is not None:
            add(f"| {p} | h2hinf LMI cross-check (continuous) | "
                f"{e['details']['lmi']['seconds']:.3f} | |")
    if st:
        add(f"| – | sensitivity studies above (incl. exact-D-scale D-K runs) | "
            f"{st['seconds']:.3f} | |")
    add(f"| – | **total (all syntheses, digital controllers, cross-checks and studies)** | "
        f"**{data['timings_s']['total']:.2f}** | |")
    add("")
    add("## Why the numbers differ from Table 5")
    add("")
    for line in _why_differ(data):
        add(line)
    add("")
    if figures:
        add("## Figures")
        add("")
        for f in figures:
            rel = Path(f).relative_to(path.parent) if Path(f).is_absolute() or \
                str(f).startswith(str(path.parent)) else Path(f)
            try:
                rel = Path(f).resolve().relative_to(path.parent.resolve())
            except ValueError:
                pass
            add(f"![{Path(f).stem}]({rel.as_posix()})")
            add("")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(L) + "\n", encoding="utf-8")
    return path


def _why_differ(data: dict) -> list[str]:
    """The *Why the numbers differ* paragraphs, with every number taken from ``data``."""
    ph = data["phases"]
    st = data.get("studies") or {}
    out = []
    e1, e2 = ph.get("1", {}).get("methods", {}), ph.get("2", {}).get("methods", {})
    if "hinf" in e1 and "hinf" in e2:
        g1, g2 = e1["hinf"]["details"]["gamma_opt"], e2["hinf"]["details"]["gamma_opt"]
        txt = (f"* **H∞, phase 1.** γ_opt = {g1:.4f} with the chosen Kv = "
               f"{data['options']['kv_phase1']:g} (seed {SEED_TABLE5[1]['hinf']}). γ_opt grows "
               "monotonically with the missing Kv (table above)")
        kv = st.get("kv_phase1")
        if kv:
            ks = np.array([r["Kv"] for r in kv])
            gs = np.array([r["gamma_opt"] for r in kv])
            if gs.min() <= SEED_TABLE5[1]["hinf"] <= gs.max():
                kstar = float(np.interp(SEED_TABLE5[1]["hinf"], gs, ks))
                txt += (f"; the seed's value would correspond to Kv ≈ {kstar:.1f}, which is not "
                        "used, to avoid tuning to the table")
        out.append(txt + ".")
        txt = (f"* **H∞, phase 2.** γ_opt = {g2:.4f} with the printed gains, vs "
               f"{SEED_TABLE5[2]['hinf']} in the seed ({100 * (SEED_TABLE5[2]['hinf'] / g2 - 1):.1f} % "
               "higher). γ_opt does not depend on the state-space realisation, and the two "
               "readings of ε give")
        if st.get("eps"):
            txt += " " + " and ".join(f"{r['phase2_gamma_opt']:.4f} (ε = {r['eps']:g})"
                                      for r in st["eps"])
        txt += (". The bisection here is to 1e-4 and agrees with SLICOT SB10AD (test suite), so "
                "the difference is not numerical; the seed's phase-2 plant must differ from the "
                "printed data in a way the text does not record. The printed data are kept.")
        out.append(txt)
    if "h2hinf" in e1:
        d1 = e1["h2hinf"]["details"]
        out.append(f"* **H2/H∞, phase 1.** γ = {e1['h2hinf']['continuous']['gamma']:.4f} = "
                   f"(1 + {d1['margin']:g}) × γ_opt of the constrained channel "
                   f"({d1['gamma_opt_channel']:.4f}); the seed reports "
                   f"{SEED_TABLE5[1]['h2hinf']}. The coupled equations are singular at the "
                   "channel optimum, so a margin is needed, as for the H∞ central controller.")
    if "h2hinf" in e2:
        d2 = e2["h2hinf"]["details"]
        txt = (f"* **H2/H∞, phase 2.** γ = {e2['h2hinf']['continuous']['gamma']:.4f} "
               f"(channel optimum {d2['gamma_opt_channel']:.4f}); the seed reports "
               f"{SEED_TABLE5[2]['h2hinf']}.")
        e2s = st.get("phase2_e2")
        if e2s:
            lo = min(r["gamma_opt_channel"] for r in e2s)
            pr = [r for r in e2s if r["E2_entry"] == 10.0]
            txt += (f" Over the E2 magnitudes of the table the channel optimum never goes below "
                    f"{lo:.4f}, so {SEED_TABLE5[2]['h2hinf']} is out of reach with the printed "
                    "E1")
            if pr:
                txt += (f"; with the printed E2 entry 10 it would be "
                        f"{pr[0]['gamma_opt_channel']:.2f}")
            txt += "."
        out.append(txt)
    for p, e in (("1", e1), ("2", e2)):
        if "mu" not in e:
            continue
        its = e["mu"]["details"]["iterations"]
        seed = SEED_TABLE5[int(p)]["mu"]
        txt = (f"* **μ, phase {p}.** Iteration 1 is the H∞ design (γ = {its[0]['gamma']:.4f}, "
               f"seed {seed[0]}); iteration 2 reaches γ = {its[1]['gamma']:.4f} / μ = "
               f"{its[1]['mu_peak']:.4f} (seed {seed[1]})" if len(its) > 1 else
               f"* **μ, phase {p}.** only one iteration")
        ex = [r for r in st.get("mu_exact_dscales", []) if str(r["phase"]) == p]
        if ex:
            txt += (". With the exact pointwise D-scales instead of the ones regularised "
                    "towards the identity the peaks would be "
                    + ", ".join(f"{x:.4f}" for x in ex[0]["mu_peaks"])
                    + f", but that controller has ‖F_l(P, K)‖∞ = {ex[0]['hinf_norm_on_P']:.2f} "
                    f"(vs {e['mu']['continuous']['hinf_norm']:.2f} here): it exploits the "
                    "frequencies where μ does not depend on d with a very large high-frequency "
                    "gain (see assumptions)")
        out.append(txt + ". MATLAB `dkit`'s fitting choices in the seed are not recorded.")
    return out
