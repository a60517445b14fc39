"""Mixed H2/H∞ (seed 000, eqs. 13--17): Bernstein--Haddad coupled Riccati equations at
``(1 + mixed_margin) γ_opt`` of the constrained channel ``w → z∞ = E1 x + β E2 u``, checked against
LQG, the central H∞ controller at the same γ and the LMI multi-objective design; direct route:
the discrete-time multi-objective LMIs on the ZOH mixed plant."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ...contract import H2HINF
from ..discretize import c2d_zoh, d2c_tustin, residualize_states, sampled_data_norms
from ..h2 import h2syn
from ..hinf import hinf_central, hinfsyn
from ..lti import SS, is_stable, lft_lower
from ..mixed import (
    MixedProblem,
    MixedResult,
    MixedSynthesisError,
    bernstein_haddad,
    lmi_mixed_h2hinf,
    mixed_plant_h2,
    mixed_plant_hinf,
)
from ..norms import h2_norm, hinf_norm
from ..weights import seed_mixed_weights
from .base import MethodSynthesis, PhaseContext, SynthesisMethod, SynthesisPlant

__all__ = ["MixedMethod", "MixedDetails", "LmiCrossCheck", "SampledChannels", "MixedDirect"]

#: γ is relaxed by this factor, at most :data:`GAMMA_RELAXATIONS` times, if the continuation
#: cannot reach it
GAMMA_RELAX = 1.02
GAMMA_RELAXATIONS = 8


@dataclass(frozen=True)
class LmiCrossCheck:
    """The continuous LMI multi-objective design at the same γ (``failed``: only status)."""

    status: str
    seconds: float
    solver: str | None = None
    h2_cost_J: float | None = None
    h2_cost_bound: float | None = None
    hinf_channel_norm: float | None = None
    stable: bool | None = None
    failed: bool = False

    def as_dict(self) -> dict:
        """The design file's ``details.lmi``."""
        if self.failed:
            return dict(status=self.status, seconds=self.seconds)
        return dict(status=self.status, solver=self.solver, h2_cost_J=self.h2_cost_J,
                    h2_cost_bound=self.h2_cost_bound, hinf_channel_norm=self.hinf_channel_norm,
                    stable=self.stable, seconds=self.seconds)


@dataclass(frozen=True)
class SampledChannels:
    """The mixed channels of the exported discrete controller on their ZOH plants."""

    hinf_channel_norm: float
    h2_cost_J: float
    stable: bool

    def as_dict(self) -> dict:
        """The design file's ``details.sampled_data_channels``."""
        return dict(hinf_channel_norm=self.hinf_channel_norm, h2_cost_J=self.h2_cost_J,
                    stable=self.stable)


@dataclass
class MixedDetails:
    """Record of the mixed design: level, weights, costs and residuals (design file: ``details``)."""

    gamma_opt_channel: float
    margin: float
    beta: float
    E1: list
    E2: list
    hinf_channel_norm: float
    h2_cost_J: float
    auxiliary_cost_bound: float
    h2_cost_lqg: float
    h2_cost_central_hinf_same_gamma: float
    riccati_residuals: dict
    continuation_steps: int
    newton_function_evaluations: int
    phat_min_eig: float
    lmi: LmiCrossCheck | None = None
    sampled_data_channels: SampledChannels | None = None
    gamma_channel: str = "w -> z_inf = E1 x + beta E2 u (R1inf = R1, R2inf = beta^2 R2)"

    def as_dict(self) -> dict:
        """The design file's ``details`` (``lmi``, ``sampled_data_channels`` when computed)."""
        out = dict(gamma_channel=self.gamma_channel, gamma_opt_channel=self.gamma_opt_channel,
                   margin=self.margin, beta=self.beta, E1=self.E1, E2=self.E2,
                   hinf_channel_norm=self.hinf_channel_norm, h2_cost_J=self.h2_cost_J,
                   auxiliary_cost_bound=self.auxiliary_cost_bound, h2_cost_lqg=self.h2_cost_lqg,
                   h2_cost_central_hinf_same_gamma=self.h2_cost_central_hinf_same_gamma,
                   riccati_residuals=self.riccati_residuals,
                   continuation_steps=self.continuation_steps,
                   newton_function_evaluations=self.newton_function_evaluations,
                   phat_min_eig=self.phat_min_eig)
        if self.lmi is not None:
            out["lmi"] = self.lmi.as_dict()
        if self.sampled_data_channels is not None:
            out["sampled_data_channels"] = self.sampled_data_channels.as_dict()
        return out


@dataclass(frozen=True)
class MixedDirect:
    """The discrete-time multi-objective LMI design."""

    gamma: float
    gamma_opt_discrete_channel: float
    status: str
    method: str = ("discrete-time multi-objective LMI (Scherer-Gahinet-Chilali, common "
                   "Lyapunov matrix) on the ZOH mixed plant")

    def as_dict(self) -> dict:
        """The design file's ``digital.direct`` (before the norms)."""
        return dict(method=self.method, gamma=self.gamma,
                    gamma_opt_discrete_channel=self.gamma_opt_discrete_channel,
                    status=self.status)


def mixed_problem(ctx: PhaseContext) -> MixedProblem:
    """Seed 000's mixed problem of the phase (``E1``, ``E2`` of :func:`seed_mixed_weights`)."""
    b = ctx.plant.blocks()
    E1, E2 = seed_mixed_weights(ctx.phase, ctx.opts.phase2_e2)
    return MixedProblem(b["A"], b["B1"], b["B2"], b["C2"], b["D21"], E1, E2, ctx.opts.beta)


class MixedMethod(SynthesisMethod):
    """Bernstein--Haddad mixed H2/H∞ (sampled-data objective: the H2 cost subject to the H∞ bound)."""

    name = H2HINF

    def synthesize(self, ctx: PhaseContext) -> MethodSynthesis:
        """Solve (15)--(17) just above the channel optimum; verify; LMI cross-check."""
        opts, ny, nu = ctx.opts, ctx.ny, ctx.nu
        t = time.perf_counter()
        pb = mixed_problem(ctx)
        Pinf, P2 = mixed_plant_hinf(pb), mixed_plant_h2(pb)
        g_opt = hinfsyn(Pinf, ny, nu, rtol=opts.hinf_rtol, margin=0.0).gamma_opt
        res = self._solve(pb, (1 + opts.mixed_margin) * g_opt)
        seconds = time.perf_counter() - t
        gamma = res.gamma
        details = self._verify(ctx, pb, res, g_opt)
        if opts.lmi_crosscheck:
            details.lmi = self._lmi_crosscheck(ctx, pb, gamma)
        synth = SynthesisPlant(
            note="H2 channel z2 = E1 x + E2 u; the H-infinity channel uses beta E2 in place "
                 "of E2", plant=P2, partition=dict(nw=pb.B1.shape[1], nu=nu, nz=pb.E1.shape[0],
                                                    ny=ny),
            weights=dict(E1=pb.E1.tolist(), E2=pb.E2.tolist(), beta=opts.beta))
        Pinf_d, P2_d = c2d_zoh(Pinf, opts.dt), c2d_zoh(P2, opts.dt)

        def objective(Kd: SS) -> tuple[float, bool]:
            ri = sampled_data_norms(Pinf_d, Kd, ny, nu)
            r2 = sampled_data_norms(P2_d, Kd, ny, nu)
            return r2.h2 ** 2, bool(ri.stable and ri.hinf <= gamma * (1 + opts.sd_tolerance))

        def finish(Kd: SS) -> None:
            sdi = sampled_data_norms(Pinf_d, Kd, ny, nu)
            sd2 = sampled_data_norms(P2_d, Kd, ny, nu)
            details.sampled_data_channels = SampledChannels(
                hinf_channel_norm=sdi.hinf, h2_cost_J=sd2.h2 ** 2, stable=sdi.stable)

        return MethodSynthesis(K=res.K, gamma=gamma, details=details, synthesis_plant=synth,
                               seconds=seconds,
                               direct=lambda: self._direct(ctx, pb, Pinf, P2, Pinf_d, gamma),
                               objective=objective, finish=finish)

    @staticmethod
    def _solve(pb: MixedProblem, gamma: float) -> MixedResult:
        """:func:`bernstein_haddad` at ``gamma``, relaxed (bounded) if the continuation fails."""
        for _ in range(GAMMA_RELAXATIONS):
            try:
                return bernstein_haddad(pb, gamma)
            except MixedSynthesisError:
                gamma *= GAMMA_RELAX
        raise MixedSynthesisError("Bernstein-Haddad equations unsolvable near gamma_opt")

    @staticmethod
    def _verify(ctx: PhaseContext, pb: MixedProblem, res: MixedResult,
                g_opt: float) -> MixedDetails:
        """Norms of the mixed channels, compared with LQG and the central H∞ controller."""
        opts, ny, nu = ctx.opts, ctx.ny, ctx.nu
        Pinf, P2 = mixed_plant_hinf(pb), mixed_plant_h2(pb)
        cl_inf = lft_lower(Pinf, res.K, ny, nu)
        cl_2 = lft_lower(P2, res.K, ny, nu)
        J = h2_norm(cl_2) ** 2
        K_lqg = h2syn(P2, ny, nu, timeout=opts.timeout, check=False)
        J_lqg = h2_norm(lft_lower(P2, K_lqg, ny, nu)) ** 2
        K_c = hinf_central(Pinf, ny, nu, res.gamma)
        J_c = h2_norm(lft_lower(P2, K_c, ny, nu)) ** 2
        return MixedDetails(
            gamma_opt_channel=g_opt, margin=opts.mixed_margin, beta=opts.beta,
            E1=pb.E1.tolist(), E2=pb.E2.tolist(),
            hinf_channel_norm=hinf_norm(cl_inf), h2_cost_J=J,
            auxiliary_cost_bound=res.aux_cost, h2_cost_lqg=J_lqg,
            h2_cost_central_hinf_same_gamma=J_c,
            riccati_residuals=res.residuals, continuation_steps=res.steps,
            newton_function_evaluations=res.newton_iterations,
            phat_min_eig=float(np.linalg.eigvalsh(res.Phat).min()))

    @staticmethod
    def _lmi_crosscheck(ctx: PhaseContext, pb: MixedProblem, gamma: float) -> LmiCrossCheck:
        """The continuous LMI design at the same γ and its mixed-channel norms."""
        ny, nu = ctx.ny, ctx.nu
        t2 = time.perf_counter()
        try:
            lm = lmi_mixed_h2hinf(pb, gamma)
            cli = lft_lower(mixed_plant_hinf(pb), lm.K, ny, nu)
            cl2 = lft_lower(mixed_plant_h2(pb), lm.K, ny, nu)
            ok = is_stable(cli)
            return LmiCrossCheck(status=lm.status, solver=lm.solver,
                                 h2_cost_J=h2_norm(cl2) ** 2 if ok else None,
                                 h2_cost_bound=lm.h2_bound ** 2,
                                 hinf_channel_norm=hinf_norm(cli) if ok else None,
                                 stable=ok, seconds=time.perf_counter() - t2)
        except MixedSynthesisError as exc:
            return LmiCrossCheck(status=f"failed: {exc}", seconds=time.perf_counter() - t2,
                                 failed=True)

    @staticmethod
    def _direct(ctx: PhaseContext, pb: MixedProblem, Pinf: SS, P2: SS, Pinf_d: SS,
                gamma: float) -> tuple[SS, MixedDirect]:
        """Discrete-time multi-objective LMIs on the ZOH mixed plant.

        The discrete problem keeps the seed's structure: ZOH leaves ``C = E1`` and
        ``D12 = E2`` (resp. ``β E2``) unchanged.  The ``W_Δ`` states are residualised first, as
        in the discrete design plant (their ZOH image is a one-sample delay scaled by 1e-6); for
        phase 2 this turns the ``−1000 x_WΔ`` terms of ``E1`` into a ``−1e-3 u`` feedthrough,
        which the LMIs accept.
        """
        opts, ny, nu = ctx.opts, ctx.ny, ctx.nu
        nwp, nzp = pb.B1.shape[1], pb.E1.shape[0]
        idx = ctx.wdelta_states
        P2r = c2d_zoh(residualize_states(P2, idx), opts.dt)
        Pir = c2d_zoh(residualize_states(Pinf, idx), opts.dt)
        pbd = MixedProblem(P2r.A, P2r.B[:, :nwp], P2r.B[:, nwp:], P2r.C[nzp:],
                           P2r.D[nzp:, :nwp], P2r.C[:nzp], P2r.D[:nzp, nwp:], opts.beta)
        g_d = hinfsyn(d2c_tustin(Pinf_d), ny, nu, rtol=opts.hinf_rtol, margin=0.0).gamma_opt
        g_use = max(gamma, (1 + opts.mixed_margin) * g_d)
        lm = lmi_mixed_h2hinf(pbd, g_use, dt=opts.dt,
                              hinf_output=(Pir.C[:nzp], Pir.D[:nzp, nwp:]))
        return lm.K, MixedDirect(gamma=g_use, gamma_opt_discrete_channel=g_d, status=lm.status)
