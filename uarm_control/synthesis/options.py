"""Options of a design run (:class:`DesignOptions`); the defaults reproduce the documented choices."""
from __future__ import annotations

import math
from dataclasses import dataclass

from .. import seed000
from ..contract import RATE_RANGE_HZ

__all__ = ["DesignOptions", "MIN_PHASE2_E2"]

#: Smallest phase-2 E2 entry e: the mixed design's R2 = E2'E2 = e² I must stay above ~1e-12 of the
#: problem's unit-scale terms to be positive definite in double precision (1e-300 gave a traceback).
MIN_PHASE2_E2 = 1e-6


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
        Entry ``e`` of the repaired phase-2 ``E2 = [[0, 0], [0, 0], [e, 0], [0, e]]``; default the
        seed's printed 10 (:data:`uarm_control.seed000.PHASE2_E2_PRINTED`).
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
    phase2_e2: float = seed000.PHASE2_E2_PRINTED
    mixed_margin: float = 1e-2
    mu_max_iter: int = 4
    mu_max_order: int = 4
    mu_grid: tuple[float, float, int] = (1e-6, 1e8, 280)
    mu_dscale_rel: float = 0.01
    sd_tolerance: float = 0.05
    prewarp: float | None = None
    lmi_crosscheck: bool = True
    timeout: float = 60.0

    def __post_init__(self) -> None:
        """Refuse options that make no design, with the option's name (``design`` turns the
        ``ValueError`` into one line and exit status 2)."""
        def positive(name: str, value: float, upper: float = math.inf) -> None:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and 0.0 < value < upper):
                bound = "" if math.isinf(upper) else f" and < {upper:g}"
                raise ValueError(f"{name} must be a finite number > 0{bound}, got {value!r}")
        positive("dt", self.dt, 0.1)   # a 10 Hz loop is already far below the weights' bandwidths
        if self.dt < 1.0 / RATE_RANGE_HZ[1]:  # the nodes' fastest rate: no node could run it
            raise ValueError(f"dt must be at least {1.0 / RATE_RANGE_HZ[1]:g} s (the nodes run at most "
                             f"{RATE_RANGE_HZ[1]:g} Hz), got {self.dt!r}")
        positive("kv_phase1", self.kv_phase1)
        if self.eps is not None:
            positive("eps", self.eps, 1.0)  # F_e(0) = 1/eps: eps >= 1 asks for no low-frequency gain
        positive("hinf_rtol", self.hinf_rtol, 1.0)
        if not (math.isfinite(self.hinf_margin) and self.hinf_margin >= 0.0):
            raise ValueError(f"hinf_margin must be a finite number >= 0, got {self.hinf_margin!r}")
        if not (math.isfinite(self.mixed_margin) and self.mixed_margin >= 0.0):
            raise ValueError(f"mixed_margin must be a finite number >= 0, got {self.mixed_margin!r}")
        positive("beta", self.beta)
        positive("phase2_e2", self.phase2_e2, 1e3)
        if self.phase2_e2 < MIN_PHASE2_E2:  # R2 = E2'E2 = e^2 I below 1e-12 of the unit-scale terms
            raise ValueError(f"phase2_e2 must be at least {MIN_PHASE2_E2:g} (R2 = E2'E2 = e^2 I is numerically "
                             f"singular below), got {self.phase2_e2!r}")
        positive("sd_tolerance", self.sd_tolerance)
        positive("timeout", self.timeout)
        if self.prewarp is not None:
            positive("prewarp", self.prewarp, math.pi / self.dt)  # below the Nyquist frequency

