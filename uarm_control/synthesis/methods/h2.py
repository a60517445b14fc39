"""H2: ``control.h2syn`` on ``P`` with ``D11 := 0`` (the full H2 norm is infinite: ``W_e`` has a
direct feedthrough); direct route: the discrete Riccati H2 controller on the ZOH plant."""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

from ...contract import H2
from ..h2 import dh2syn, h2syn, zero_d11
from ..lti import SS
from .base import MethodSynthesis, PhaseContext, SynthesisMethod, SynthesisPlant

__all__ = ["H2Method", "H2Details", "H2Direct"]


@dataclass(frozen=True)
class H2Details:
    """How the H2 problem is posed."""

    d11_treatment: str = ("synthesis on P with D11 := 0 (strictly proper K); h2_norm is that "
                          "of the strictly proper part")

    def as_dict(self) -> dict:
        """The design file's ``details``."""
        return asdict(self)


@dataclass(frozen=True)
class H2Direct:
    """The direct discrete-time H2 synthesis (no γ)."""

    method: str = ("discrete Riccati H2 (predictor form) on the ZOH plant with D11 = 0")

    @property
    def gamma(self) -> None:
        """H2 has no level γ."""
        return None

    def as_dict(self) -> dict:
        """The design file's ``digital.direct`` (before the norms)."""
        return asdict(self)


class H2Method(SynthesisMethod):
    """H2-optimal output feedback (sampled-data objective: the H2 norm)."""

    name = H2

    def synthesize(self, ctx: PhaseContext) -> MethodSynthesis:
        """``K = h2syn(P with D11 = 0)``."""
        t = time.perf_counter()
        K = h2syn(ctx.P, ctx.ny, ctx.nu, timeout=ctx.opts.timeout, check=False)
        seconds = time.perf_counter() - t

        def direct() -> tuple[SS, H2Direct]:
            return dh2syn(zero_d11(ctx.Pd, ctx.ny, ctx.nu), ctx.ny, ctx.nu), H2Direct()

        return MethodSynthesis(K=K, gamma=None, details=H2Details(),
                               synthesis_plant=SynthesisPlant(note="P with D11 set to 0"),
                               seconds=seconds, direct=direct, objective=ctx.sampled_h2)
