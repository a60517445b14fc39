"""From a continuous controller to the digital one the node runs, with the route's record.

Route 1 (always): balanced residualisation of the modes above ``π/dt`` (with its error bound),
then Tustin at the control period.  Route 2 (when route 1 is not within the tolerance of the
continuous norms, or when the method asks for the comparison): the method's direct
discrete-time synthesis.  The exported controller is the better one by the method's own
sampled-data objective.  :class:`DigitalRoute` records both (``as_dict()`` is the design file's
``digital`` entry).
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Protocol, cast

import numpy as np

from .closed_loop import ClosedLoopNorms, closed_loop_norms
from .discretize import SampledDataNorms, c2d_tustin, c2d_zoh, sampled_data_norms
from .lti import SS
from .options import DesignOptions
from .reduction import reduce_for_sampling

__all__ = ["DirectDetails", "DirectRoute", "DigitalRoute", "ReductionInfo", "RouteNorms",
           "Objective", "digitalize", "within_tolerance"]

#: sampled-data objective of a method: ``objective(K_d) -> (score, admissible)``, lower is better
Objective = Callable[[SS], tuple[float, bool]]


class DirectDetails(Protocol):
    """What a method reports about its direct discrete-time synthesis."""

    @property
    def method(self) -> str: ...      # read-only: the details are frozen dataclasses

    @property
    def gamma(self) -> float | None: ...

    def as_dict(self) -> dict: ...


@dataclass(frozen=True)
class ReductionInfo:
    """Balanced residualisation/truncation of the controller before Tustin."""

    cutoff_rad_s: float
    fast_states_residualized: int
    slow_states_truncated: int
    order_before: int
    order_after: int
    error_bound_hinf: float
    error_hinf: float
    fast_hankel_singular_values: list
    continuous_loop_stable_with_reduced: bool

    def as_dict(self) -> dict:
        """The design file's ``digital.reduction`` entry."""
        return asdict(self)


@dataclass
class RouteNorms:
    """Sampled-data norms of one candidate digital controller on one discrete plant."""

    stable: bool
    hinf_norm: float
    h2_norm: float
    spectral_radius: float | None = None
    note: str | None = None
    objective: float | None = None

    @classmethod
    def of(cls, sd: SampledDataNorms, *, spectral_radius: bool = False,
           note: str | None = None) -> RouteNorms:
        """From :class:`SampledDataNorms` (with its spectral radius if asked)."""
        return cls(sd.stable, sd.hinf, sd.h2, sd.spectral_radius if spectral_radius else None,
                   note)

    def as_dict(self) -> dict:
        """``{stable, hinf_norm, h2_norm[, spectral_radius][, note][, objective]}``."""
        out = dict(stable=self.stable, hinf_norm=self.hinf_norm, h2_norm=self.h2_norm)
        for key in ("spectral_radius", "note", "objective"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        return out


@dataclass
class DirectRoute:
    """The direct discrete-time synthesis: its details and sampled-data norms, or its failure."""

    details: DirectDetails | None = None
    stable: bool | None = None
    hinf_norm: float | None = None
    h2_norm: float | None = None
    order: int | None = None
    objective: float | None = None
    failed: str | None = None

    def as_dict(self) -> dict:
        """The design file's ``digital.direct`` entry."""
        if self.failed is not None:
            return dict(failed=self.failed)
        # not failed: digitalize sets the details (a cast: a hand-made DirectRoute() still fails
        # here as before)
        out = dict(cast(DirectDetails, self.details).as_dict(), stable=self.stable, hinf_norm=self.hinf_norm,
                   h2_norm=self.h2_norm, order=self.order)
        if self.objective is not None:
            out["objective"] = self.objective
        return out


@dataclass
class DigitalRoute:
    """How the exported digital controller was obtained (design file: ``digital``)."""

    route: str
    prewarp: float | None
    reduction: ReductionInfo
    reduced_tustin: RouteNorms
    continuous_inband_weight: dict
    within_tolerance: bool
    within_tolerance_of_inband: bool
    tolerance: float
    plain_zoh_full_order: RouteNorms
    naive_full_plant_zoh: RouteNorms
    direct: DirectRoute | None = None
    seconds: float = 0.0

    def exported_gamma(self, gamma: float | None) -> float | None:
        """γ of the exported controller: the direct synthesis' γ if that route was taken."""
        if self.route == "direct-discrete":
            # the route is only taken once ``direct`` is set (cast: an inconsistent hand-made
            # DigitalRoute still fails here as before)
            g = getattr(cast(DirectRoute, self.direct).details, "gamma", None)
            return gamma if g is None else g
        return gamma

    def as_dict(self) -> dict:
        """The design file's ``digital`` entry."""
        out = dict(route=self.route, prewarp=self.prewarp, reduction=self.reduction.as_dict(),
                   reduced_tustin=self.reduced_tustin.as_dict(),
                   continuous_inband_weight=dict(self.continuous_inband_weight),
                   within_tolerance=self.within_tolerance,
                   within_tolerance_of_inband=self.within_tolerance_of_inband,
                   tolerance=self.tolerance,
                   plain_zoh_full_order=self.plain_zoh_full_order.as_dict(),
                   naive_full_plant_zoh=self.naive_full_plant_zoh.as_dict())
        if self.direct is not None:
            out["direct"] = self.direct.as_dict()
        out["seconds"] = self.seconds
        return out


def within_tolerance(sd: SampledDataNorms, cont: ClosedLoopNorms, tol: float) -> bool:
    """Both sampled-data norms within the relative tolerance ``tol`` of the continuous ones."""
    return bool(sd.stable and abs(sd.hinf / cont.hinf_norm - 1) <= tol
                and abs(sd.h2 / cont.h2_norm - 1) <= tol)


def _reduced_route(K: SS, P: SS, Pr: SS, Pd: SS, ny: int, nu: int, opts: DesignOptions,
                   cont: ClosedLoopNorms) -> tuple[SS, SampledDataNorms, DigitalRoute]:
    """Reduction + Tustin, and the plain/naive ZOH comparisons (route 1)."""
    dt = opts.dt
    red = reduce_for_sampling(K, cutoff=np.pi / dt)
    Kd = c2d_tustin(red.K, dt, opts.prewarp)
    sd = sampled_data_norms(Pd, Kd, ny, nu)
    cont_red = closed_loop_norms(P, red.K, ny, nu)
    inband = closed_loop_norms(Pr, K, ny, nu)
    reduction = ReductionInfo(
        cutoff_rad_s=red.cutoff, fast_states_residualized=red.removed_fast,
        slow_states_truncated=red.truncated_slow, order_before=K.nx, order_after=red.K.nx,
        error_bound_hinf=red.bound, error_hinf=red.error,
        fast_hankel_singular_values=red.fast_hsv.tolist(),
        continuous_loop_stable_with_reduced=cont_red.stable)
    Kz = c2d_zoh(K, dt)
    sdz = sampled_data_norms(Pd, Kz, ny, nu)
    # the naive meaning of "discretised P": ZOH of the full plant, W_Delta pole included
    sdn = sampled_data_norms(c2d_zoh(P, dt), Kz, ny, nu)
    info = DigitalRoute(
        route="reduction+tustin", prewarp=opts.prewarp, reduction=reduction,
        reduced_tustin=RouteNorms.of(sd, spectral_radius=True),
        continuous_inband_weight=dict(hinf_norm=inband.hinf_norm, h2_norm=inband.h2_norm),
        within_tolerance=within_tolerance(sd, cont, opts.sd_tolerance),
        within_tolerance_of_inband=within_tolerance(sd, inband, opts.sd_tolerance),
        tolerance=opts.sd_tolerance,
        plain_zoh_full_order=RouteNorms.of(sdz),
        naive_full_plant_zoh=RouteNorms.of(sdn, note="ZOH of the full P (10^6 rad/s W_Delta "
                                                     "pole aliased) with a ZOH of the "
                                                     "full-order K"))
    return Kd, sd, info


def digitalize(K: SS, P: SS, Pr: SS, Pd: SS, ny: int, nu: int, opts: DesignOptions,
               cont: ClosedLoopNorms,
               direct: Callable[[], tuple[SS, DirectDetails]] | None,
               objective: Objective, force_direct_compare: bool
               ) -> tuple[SS, SampledDataNorms, DigitalRoute]:
    """Reduce + Tustin; if not within tolerance, also direct discrete synthesis.

    Parameters
    ----------
    K : SS
        Continuous controller.
    P, Pr, Pd : SS
        Continuous generalized plant, the same with ``W_Δ → W_Δ(0)``, and the discrete design
        plant.
    ny, nu : int
        Measurement and control sizes.
    opts : DesignOptions
    cont : ClosedLoopNorms
        Norms of ``F_l(P, K)``.
    direct : callable or None
        The method's direct discrete-time synthesis, ``direct() -> (K_d, details)``.
    objective : callable
        The method's sampled-data objective; the candidate run by the node is the better one
        (``objective(K_d) -> (score, admissible)``, lower is better).
    force_direct_compare : bool
        Compute the direct route even when route 1 is within tolerance (not chosen then).

    Returns
    -------
    Kd : SS
        The exported discrete controller.
    sd : SampledDataNorms
        Its sampled-data norms on ``Pd``.
    info : DigitalRoute
    """
    t0 = time.perf_counter()
    Kd, sd, info = _reduced_route(K, P, Pr, Pd, ny, nu, opts, cont)
    within = info.within_tolerance
    chosen, chosen_sd = Kd, sd
    if direct is not None and (not within or force_direct_compare):
        try:
            Kdd, dinfo = direct()
            sdd = sampled_data_norms(Pd, Kdd, ny, nu)
            info.direct = DirectRoute(dinfo, stable=sdd.stable, hinf_norm=sdd.hinf,
                                      h2_norm=sdd.h2, order=Kdd.nx)
            if not within:
                s_red, ok_red = objective(Kd) if sd.stable else (np.inf, False)
                s_dir, ok_dir = objective(Kdd) if sdd.stable else (np.inf, False)
                info.direct.objective = s_dir
                info.reduced_tustin.objective = s_red
                if (ok_dir and not ok_red) or (ok_dir == ok_red and s_dir < s_red):
                    chosen, chosen_sd = Kdd, sdd
                    info.route = "direct-discrete"
        except Exception as exc:  # noqa: BLE001 - the direct route is a fallback
            info.direct = DirectRoute(failed=f"{type(exc).__name__}: {exc}")
    info.seconds = time.perf_counter() - t0
    return chosen, chosen_sd, info

