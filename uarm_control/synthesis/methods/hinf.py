"""H∞: γ-bisection to ``γ_opt`` and the central controller at ``(1 + margin) γ_opt`` (Glover--Doyle);
direct route: the same synthesis on the bilinear image of the ZOH plant, then Tustin back."""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

from ...contract import HINF
from ..discretize import c2d_tustin
from ..hinf import hinfsyn
from ..lti import SS
from .base import MethodSynthesis, PhaseContext, SynthesisMethod, SynthesisPlant

__all__ = ["HinfMethod", "HinfDetails", "HinfDirect"]


@dataclass(frozen=True)
class HinfDetails:
    """Bisection record of the H∞ design."""

    gamma_opt: float
    gamma_lower: float
    bisection_rtol: float
    margin: float
    feasibility_tests: int

    def as_dict(self) -> dict:
        """The design file's ``details``."""
        return asdict(self)


@dataclass(frozen=True)
class HinfDirect:
    """H∞ synthesis on ``Pt`` (bilinear image of the ZOH plant)."""

    gamma: float
    gamma_opt: float
    method: str = ("bilinear image of the ZOH plant + continuous H-infinity synthesis")

    def as_dict(self) -> dict:
        """The design file's ``digital.direct`` (before the norms)."""
        return dict(method=self.method, gamma=self.gamma, gamma_opt=self.gamma_opt)


class HinfMethod(SynthesisMethod):
    """Suboptimal central H∞ controller (sampled-data objective: the H∞ norm).

    The direct route is always computed for comparison (``compare_direct``).
    """

    name = HINF

    def synthesize(self, ctx: PhaseContext) -> MethodSynthesis:
        """``hinfsyn(P)`` at ``(1 + hinf_margin) γ_opt``."""
        opts = ctx.opts
        t = time.perf_counter()
        r = hinfsyn(ctx.P, ctx.ny, ctx.nu, rtol=opts.hinf_rtol, margin=opts.hinf_margin,
                    check=False)
        seconds = time.perf_counter() - t

        def direct() -> tuple[SS, HinfDirect]:
            rt = hinfsyn(ctx.Pt, ctx.ny, ctx.nu, rtol=opts.hinf_rtol, margin=opts.hinf_margin)
            return c2d_tustin(rt.K, opts.dt), HinfDirect(gamma=rt.gamma, gamma_opt=rt.gamma_opt)

        details = HinfDetails(gamma_opt=r.gamma_opt, gamma_lower=r.gamma_lower,
                              bisection_rtol=opts.hinf_rtol, margin=opts.hinf_margin,
                              feasibility_tests=r.iterations)
        return MethodSynthesis(K=r.K, gamma=r.gamma, details=details,
                               synthesis_plant=SynthesisPlant(note="P"), seconds=seconds,
                               direct=direct, objective=ctx.sampled_hinf, compare_direct=True)
