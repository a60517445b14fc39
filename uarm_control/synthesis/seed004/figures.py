"""Seed 004's figures (matplotlib ``Figure``, no pyplot): Figs. 3–6 of the seed.

μ for robust stability is drawn for δ complex (the curve ``|N₁₁|``) and δ real (the exact value
``|N₁₁(jω_c)|`` at the phase crossings, markers; zero elsewhere); Fig. 6 adds the RP bound for δ real.
Problem (22)'s controllers, when given, are drawn dashed beside problem (14)'s.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ... import seed004
from ...atomic import save_figure
from ...contract import LMI_HINF, LMI_HINF_NOMINAL
from ..discretize import c2d_zoh
from .analysis import Seed004Design, closed_loop_response, default_omega, mu_curves, regulation_loop, uncertainty_loop
from .design_file import exported_controller

__all__ = ["make_seed004_figures"]

_LABEL = {LMI_HINF: "K (with 14d)", LMI_HINF_NOMINAL: "K̂ (without 14d)"}


def _label(d: Seed004Design) -> str:
    return _LABEL[d.method] + ("" if d.problem == "14" else ", problem (22)")


def _style(d: Seed004Design) -> dict:
    return {} if d.problem == "14" else {"ls": "--"}


def _db(x):
    return 20 * np.log10(np.maximum(x, 1e-300))


def _gain(designs, w) -> Figure:
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    for d in designs:
        ax.semilogx(w, _db(np.abs(d.K.freqresp(w)[:, 0, 0])), label=_label(d), **_style(d))
    ax.set(xlabel="ω (rad/s)", ylabel="|K(jω)| (dB)", title="Controller gains (seed Fig. 3)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return fig


def _mu(designs, w, which) -> Figure:
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    for d in designs:
        c = mu_curves(d.gp, d.K, w)
        for name in which:
            line, = ax.semilogx(w, _db(c[name]), label=f"{name}{'' if name != 'RS' else ' (δ complex)'}, {_label(d)}",
                                **_style(d))
            if name == "RS":
                crossings = [x for x in d.peaks["RS_real"]["crossings"] if x > 0]
                if crossings:
                    v = np.abs(closed_loop_response(d.gp, d.K, np.asarray(crossings))[:, 0, 0])
                    ax.semilogx(crossings, _db(v), "o", color=line.get_color(), ms=5, mfc=(1.0, 1.0, 1.0, 0.0),
                                label=f"RS (δ real, at the phase crossings), {_label(d)}")
                if 0.0 in d.peaks["RS_real"]["crossings"]:    # N₁₁(0) = −k̄/k for every K: drawn at the left edge
                    N = uncertainty_loop(d.gp, d.K)
                    dc = abs(float((N.D - N.C @ np.linalg.solve(N.A, N.B))[0, 0]))
                    ax.semilogx([w[0]], _db(np.array([dc])), "<", color=line.get_color(), ms=6,
                                label=f"RS (δ real) at ω = 0, {_label(d)}")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set(xlabel="ω (rad/s)", ylabel="μ (dB)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return fig


def _steps(designs) -> Figure:
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    h = 1e-4
    t = np.arange(0.0, 3.0, h)
    lo, hi = seed004.TABLE_1["k_low"], seed004.TABLE_1["k_high"]
    for d in designs:
        for k, name in ((hi, "k_high"), (lo, "k_low")):
            loop = regulation_loop(exported_controller(d.lmi.K_tilde, d.gp.weights.W_I, 1e-3).K, k)
            if np.max(np.linalg.eigvals(loop.A).real) >= 0:
                continue                                   # K̂ at k_low: unstable
            Ld = c2d_zoh(loop, h)                          # exact for a step input
            x, y = np.zeros(loop.nx), np.empty_like(t)
            for i in range(len(t)):
                y[i] = (Ld.C @ x + Ld.D[:, 0])[0]
                x = Ld.A @ x + Ld.B[:, 0]
            ax.plot(t, y, label=f"{_label(d)}, {name}", **_style(d))
    ax.set(xlabel="t (s)", ylabel="q_m (rad)", title="Step w → q_m, exported order-6 K (seed Fig. 5)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def make_seed004_figures(designs: dict[str, Seed004Design], directory,
                         problem_22: dict[str, Seed004Design] | None = None) -> list[Path]:
    """Write ``seed004_{gain,mu_rs,mu_k,steps}.png`` to ``directory``; their paths.

    ``designs``: problem (14)'s ``K``, ``K̂``; ``problem_22``: (22)'s, drawn dashed in the gain,
    μ_RS and step figures (Fig. 6 is ``K`` of (14) only)."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    w = default_omega(1500)
    both = list(designs.values()) + list((problem_22 or {}).values())
    figs = {"seed004_gain.png": _gain(both, w),
            "seed004_mu_rs.png": _mu(both, w, ("RS",)),
            "seed004_mu_k.png": _mu([designs[LMI_HINF]], w, ("RS", "NP", "RP", "RP_real")),
            "seed004_steps.png": _steps(both)}
    figs["seed004_mu_rs.png"].axes[0].set_title("μ for robust stability (seed Fig. 4)")
    figs["seed004_mu_k.png"].axes[0].set_title("μ RS / NP / RP of K (seed Fig. 6)")
    paths = []
    for name, fig in figs.items():
        for ax in fig.axes:
            ax.legend(fontsize=6)
        fig.tight_layout()
        paths.append(save_figure(fig, out / name))
    return paths
