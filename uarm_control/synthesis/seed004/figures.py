"""Seed 004's figures (matplotlib ``Figure``, no pyplot): Figs. 3–6 of the seed."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ... import seed004
from ...atomic import save_figure
from ...contract import LMI_HINF, LMI_HINF_NOMINAL
from ..discretize import c2d_zoh
from .analysis import Seed004Design, default_omega, mu_curves, regulation_loop
from .design_file import residualize_above_nyquist

__all__ = ["make_seed004_figures"]

_LABEL = {LMI_HINF: "K (with 14d)", LMI_HINF_NOMINAL: "K̂ (without 14d)"}


def _db(x):
    return 20 * np.log10(np.maximum(x, 1e-300))


def _gain(designs, w) -> Figure:
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    for m, d in designs.items():
        ax.semilogx(w, _db(np.abs(d.K.freqresp(w)[:, 0, 0])), label=_LABEL[m])
    ax.set(xlabel="ω (rad/s)", ylabel="|K(jω)| (dB)", title="Controller gains (seed Fig. 3)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return fig


def _mu(designs, w, which) -> Figure:
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    for m, d in designs.items():
        c = mu_curves(d.gp, d.K, w)
        for name in which:
            ax.semilogx(w, _db(c[name]), label=f"{name}, {_LABEL[m]}")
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
    for m, d in designs.items():
        for k, name in ((hi, "k_high"), (lo, "k_low")):
            loop = regulation_loop(residualize_above_nyquist(d.K, 1e-3), k)
            if np.max(np.linalg.eigvals(loop.A).real) >= 0:
                continue                                   # K̂ at k_low: unstable
            Ld = c2d_zoh(loop, h)                          # exact for a step input
            x, y = np.zeros(loop.nx), np.empty_like(t)
            for i in range(len(t)):
                y[i] = (Ld.C @ x + Ld.D[:, 0])[0]
                x = Ld.A @ x + Ld.B[:, 0]
            ax.plot(t, y, label=f"{_LABEL[m]}, {name}")
    ax.set(xlabel="t (s)", ylabel="q_m (rad)", title="Step w → q_m, order-6 K (seed Fig. 5)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def make_seed004_figures(designs: dict[str, Seed004Design], directory) -> list[Path]:
    """Write ``seed004_{gain,mu_rs,mu_k,steps}.png`` to ``directory``; their paths."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    w = default_omega(1500)
    figs = {"seed004_gain.png": _gain(designs, w),
            "seed004_mu_rs.png": _mu(designs, w, ("RS",)),
            "seed004_mu_k.png": _mu({LMI_HINF: designs[LMI_HINF]}, w, ("RS", "NP", "RP")),
            "seed004_steps.png": _steps(designs)}
    figs["seed004_mu_rs.png"].axes[0].set_title("μ for robust stability (seed Fig. 4)")
    figs["seed004_mu_k.png"].axes[0].set_title("μ RS / NP / RP of K (seed Fig. 6)")
    paths = []
    for name, fig in figs.items():
        fig.tight_layout()
        paths.append(save_figure(fig, out / name))
    return paths
