"""μ-synthesis by D-K iteration (seed 000, steps 1--6) on ``Δ = diag(Δ_u, Δ_p)``; direct route:
the D-K iteration on the bilinear image of the ZOH plant, then Tustin back."""
from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import numpy as np

from ...contract import MU
from ..discretize import c2d_tustin
from ..lti import SS, is_stable, lft_lower
from ..mu import DKIteration, DKResult, DScaleFit, dk_iteration, mu_frequency_sweep
from .base import MethodSynthesis, PhaseContext, SynthesisMethod, SynthesisPlant

__all__ = ["MuMethod", "MuDetails", "MuDirect", "iteration_record", "dscale_record", "CONTINUOUS", "DIRECT"]

BLOCK_STRUCTURE = ("diag(Delta_u (n x n, w1 <- z1), Delta_p (n x n, w2 <- z2)), "
                   "D = diag(d I_n, I_n)")

#: the plants of the D-K iterations (``PhaseContext.on_iteration``'s ``route``): ``P``, its ``Pt``
CONTINUOUS, DIRECT = "continuous", "direct"

#: points of the discrete μ sweep on ``[1e-6, π/dt]`` (objective and sampled-data peak)
DISCRETE_MU_POINTS = 2000


def iteration_record(it: DKIteration) -> dict:
    """One D-K iteration as stored in the design file."""
    return dict(index=it.index, gamma=it.gamma, mu_peak=it.mu_peak,
                mu_peak_frequency=it.mu_peak_frequency, dscale_order=it.dscale_order,
                dscale_fit_rms_log=it.dscale_fit_rms, scaled_peak_with_fit=it.scaled_fit_peak,
                controller_order=it.controller_order, accepted=it.accepted,
                seconds=it.seconds)


def dscale_record(d: DScaleFit) -> dict:
    """The fitted D-scale as stored in the design file."""
    return dict(gain=d.gain, zeros=list(d.zeros), poles=list(d.poles), order=d.order,
                form="d(s) = gain * prod (s + z_i)/(s + p_i), on (z1, w1)")


@dataclass
class MuDetails:
    """Record of the D-K iteration (design file: ``details``)."""

    dk: DKResult
    grid: tuple[float, float, int]
    sampled_data_mu_peak: float | None = None

    @property
    def mu_peaks(self) -> list[float]:
        """μ peaks of the accepted iterations."""
        return self.dk.peaks

    @property
    def best(self) -> DKIteration:
        """The last accepted iteration (the controller returned)."""
        return [it for it in self.dk.iterations if it.accepted][-1]

    def as_dict(self) -> dict:
        """The design file's ``details``."""
        lo, hi, npts = self.grid
        out = dict(iterations=[iteration_record(it) for it in self.dk.iterations],
                   mu_peaks=self.dk.peaks, gammas=self.dk.gammas,
                   best_iteration=self.best.index, grid=dict(lo=lo, hi=hi, points=int(npts)),
                   block_structure=BLOCK_STRUCTURE)
        if self.dk.dscale is not None:
            out["dscale"] = dscale_record(self.dk.dscale)
        if self.sampled_data_mu_peak is not None:
            out["sampled_data_mu_peak"] = self.sampled_data_mu_peak
        return out


@dataclass(frozen=True)
class MuDirect:
    """D-K iteration on ``Pt`` (bilinear image of the ZOH plant)."""

    mu_peaks: list
    gammas: list
    gamma: float
    method: str = "D-K iteration on the bilinear image of the ZOH plant"

    def as_dict(self) -> dict:
        """The design file's ``digital.direct`` (before the norms)."""
        return dict(method=self.method, mu_peaks=self.mu_peaks, gammas=self.gammas,
                    gamma=self.gamma)


class MuMethod(SynthesisMethod):
    """D-K iteration (sampled-data objective: the peak of μ of the discrete loop)."""

    name = MU

    def synthesize(self, ctx: PhaseContext) -> MethodSynthesis:
        """D-K iteration on ``P`` with the options' grid, iterations and D-scale order."""
        opts, ny, nu, n = ctx.opts, ctx.ny, ctx.nu, ctx.n
        t = time.perf_counter()
        lo, hi, npts = opts.mu_grid
        omega = np.logspace(np.log10(lo), np.log10(hi), int(npts))
        dk = self._dk(ctx, ctx.P, omega, CONTINUOUS)
        seconds = time.perf_counter() - t
        details = MuDetails(dk=dk, grid=(lo, hi, npts))
        w_d = np.linspace(1e-6, np.pi / opts.dt, DISCRETE_MU_POINTS)

        def direct() -> tuple[SS, MuDirect]:
            dkt = self._dk(ctx, ctx.Pt, omega, DIRECT)
            best_d = [it for it in dkt.iterations if it.accepted][-1]
            return c2d_tustin(dkt.K, opts.dt), MuDirect(mu_peaks=dkt.peaks, gammas=dkt.gammas,
                                                        gamma=best_d.gamma)

        def objective(Kd: SS) -> tuple[float, bool]:
            cl = lft_lower(ctx.Pd, Kd, ny, nu)
            if not is_stable(cl):
                return np.inf, False
            return float(mu_frequency_sweep(cl, n, w_d)[0].max()), True

        def finish(Kd: SS) -> None:
            mud, _ = mu_frequency_sweep(lft_lower(ctx.Pd, Kd, ny, nu), n, w_d)
            details.sampled_data_mu_peak = float(mud.max())

        return MethodSynthesis(K=dk.K, gamma=details.best.gamma, details=details,
                               synthesis_plant=SynthesisPlant(
                                   note="P; iterations >= 2 use the D-scaled plant"),
                               seconds=seconds, direct=direct, objective=objective,
                               finish=finish)

    @staticmethod
    def _dk(ctx: PhaseContext, P: SS, omega: np.ndarray, route: str) -> DKResult:
        opts = ctx.opts
        report = None if ctx.on_iteration is None else functools.partial(ctx.on_iteration, route)
        return dk_iteration(P, ctx.n, ctx.plant.nw2, ctx.nu, ctx.plant.nz2, ctx.ny,
                            max_iter=opts.mu_max_iter, max_order=opts.mu_max_order, omega=omega,
                            margin=opts.hinf_margin, rtol=opts.hinf_rtol,
                            dscale_rel=opts.mu_dscale_rel, on_iteration=report)
