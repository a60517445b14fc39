"""PNG figures of one design run: singular values of ``S`` and ``KS`` against the weights
(eqs. 24--25), the weights alone and μ of the closed loops, continuous and sampled-data.

Figures are drawn on :class:`matplotlib.figure.Figure` objects (no pyplot, no global backend
selection: importing this module does not change the caller's matplotlib state).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ...atomic import save_figure
from ...contract import HINF, MU
from ..lti import SS, lft_lower
from ..mu import mu_frequency_sweep
from ..weights import performance_weight_value, uncertainty_weight_value

__all__ = ["make_figures", "loop_transfer", "COLORS", "LABELS"]

COLORS = dict(h2="tab:blue", hinf="tab:red", h2hinf="tab:green", mu="tab:purple")
LABELS = dict(h2="$H_2$", hinf=r"$H_\infty$", h2hinf=r"$H_2/H_\infty$", mu=r"$\mu$")
DPI = 110


def _sigma(G: np.ndarray) -> np.ndarray:
    return np.linalg.norm(G, ord=2, axis=(1, 2))


def loop_transfer(plant, K: SS, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``S = (I − G K)⁻¹`` and ``K S`` (positive feedback ``u = K y``, ``y = G u + ...``).

    ``G`` is ``P22`` (``u → y``) of the generalized plant ``plant`` (continuous or discrete).
    """
    ny = plant.ny
    P = SS(plant.A, plant.B[:, plant.nw:], plant.C[plant.nz:], plant.D[plant.nz:, plant.nw:],
           plant.dt)
    Gf = P.freqresp(omega)
    Kf = K.freqresp(omega)
    eye = np.eye(ny)[None]
    S = np.linalg.inv(eye - Gf @ Kf)
    return S, Kf @ S


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    return save_figure(fig, path, dpi=DPI)


def _sensitivity_figure(pd, kind: str, w, wd, We, Wd, dt: float, path: Path) -> Path:
    """``σ̄(S)`` (``kind = "S"``) or ``σ̄(KS)`` of every method with the weight bound."""
    nyq = np.pi / dt
    ghinf = pd.methods[HINF].gamma if HINF in pd.methods else None
    fig = Figure(figsize=(7.5, 4.6))
    ax = fig.subplots()
    for m, md in pd.methods.items():
        S, KS = loop_transfer(pd.plant, md.K, w)
        ax.loglog(w, _sigma(S if kind == "S" else KS), color=COLORS[m],
                  label=f"{LABELS[m]} (continuous)", zorder=3)
        Sd, KSd = loop_transfer(pd.discrete_plant, md.Kd, wd)
        ax.loglog(wd, _sigma(Sd if kind == "S" else KSd), color=COLORS[m], ls=":",
                  lw=2.0, label=f"{LABELS[m]} (discrete, dt={dt:g} s)", zorder=4)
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
    ax.set_title(f"Phase {pd.phase}: {title} (gray: Nyquist $\\pi/dt$)", fontsize=10)
    ax.grid(True, which="major", alpha=0.4)
    ax.legend(fontsize=7, ncol=2, loc="best")
    return _save(fig, path)


def _weights_figure(pd, w, We, Wd, dt: float, path: Path) -> Path:
    """Bode magnitude of ``1/W_e`` and ``1/W_Δ``."""
    par = pd.params
    fig = Figure(figsize=(7.0, 4.0))
    ax = fig.subplots()
    ax.loglog(w, 1.0 / We, label=r"$1/|W_e|$ (bound on $|S|$)")
    ax.loglog(w, 1.0 / Wd, label=r"$1/|W_\Delta|$ (bound on $|KS|$)")
    ax.axvline(np.pi / dt, color="gray", lw=0.8, label=r"Nyquist $\pi/dt$")
    ax.set_xlabel("frequency (rad/s)")
    ax.set_ylabel("magnitude")
    ax.set_title(fr"Phase {pd.phase} weights: $M_s$={par.Ms:g}, $\omega_b$={par.wb:g}, "
                 fr"$\varepsilon$={par.eps:g}; $M_u$={par.Mu:g}, "
                 fr"$\omega_{{bc}}$={par.wbc:g}, $\varepsilon_1$={par.eps1:g}", fontsize=10)
    ax.grid(True, which="major", alpha=0.4)
    ax.legend(fontsize=8)
    return _save(fig, path)


def _mu_figure(pd, w, wd, dt: float, path: Path) -> Path:
    """μ of every method's continuous loop and of the μ controller's discrete loop."""
    plant, md = pd.plant, pd.methods[MU]
    fig = Figure(figsize=(7.0, 4.0))
    ax = fig.subplots()
    P = SS(plant.A, plant.B, plant.C, plant.D)
    for m, mdd in pd.methods.items():
        N = lft_lower(P, mdd.K, plant.ny, plant.nu)
        mu, _ = mu_frequency_sweep(N, plant.nu, w)
        ax.semilogx(w, mu, color=COLORS[m], label=f"{LABELS[m]} controller")
    dpl = pd.discrete_plant
    Pd = SS(dpl.A, dpl.B, dpl.C, dpl.D, dt)
    Nd = lft_lower(Pd, md.Kd, plant.ny, plant.nu)
    mud, _ = mu_frequency_sweep(Nd, plant.nu, wd)
    ax.semilogx(wd, mud, color=COLORS[MU], ls=":", lw=2.0,
                label=r"$\mu$ controller, discrete loop")
    ax.axvline(np.pi / dt, color="gray", lw=0.8)
    ax.set_xlabel("frequency (rad/s)")
    ax.set_ylabel(r"$\mu$ upper bound (exact here)")
    peaks = ", ".join(f"{p:.3f}" for p in md.details.mu_peaks)
    ax.set_title(f"Phase {pd.phase}: robust performance $\\mu$ (D-K peaks: {peaks})",
                 fontsize=10)
    ax.grid(True, which="major", alpha=0.4)
    ax.legend(fontsize=8)
    return _save(fig, path)


def make_figures(designs: dict, outdir: str | Path, dt: float) -> list[Path]:
    """Singular-value plots of S, KS with the weights (eqs. 24--25), μ per iteration, and the
    sampled-data vs continuous closed loops.  Returns the written PNG paths.

    Per phase: ``phase{p}_S.png``, ``phase{p}_KS.png``, ``phase{p}_weights.png`` and, when μ
    was designed, ``phase{p}_mu.png``.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    files = []
    w = np.logspace(-5, 7, 1200)
    wd = np.logspace(-5, np.log10(np.pi / dt), 800)
    for ph, pd in designs.items():
        par = pd.params
        We = np.abs(performance_weight_value(1j * w, par.Ms, par.wb, par.eps))
        Wd = np.abs(uncertainty_weight_value(1j * w, par.Mu, par.wbc, par.eps1))
        for kind in ("S", "KS"):
            files.append(_sensitivity_figure(pd, kind, w, wd, We, Wd, dt,
                                             outdir / f"phase{ph}_{kind}.png"))
        files.append(_weights_figure(pd, w, We, Wd, dt, outdir / f"phase{ph}_weights.png"))
        if MU in pd.methods:
            files.append(_mu_figure(pd, w, wd, dt, outdir / f"phase{ph}_mu.png"))
    return files
