"""Norms of a continuous closed loop ``F_l(P, K)``: :func:`closed_loop_norms` and the part of the
H2 norm below a frequency (:func:`band_limited_h2`)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .lti import SS, is_stable, lft_lower
from .norms import h2_norm, hinf_norm

__all__ = ["ClosedLoopNorms", "closed_loop_norms", "band_limited_h2"]


@dataclass(frozen=True)
class ClosedLoopNorms:
    """Stability and norms of ``F_l(P, K)`` (``w = [w1, w2] → z = [z1, z2]``).

    Attributes
    ----------
    stable : bool
    hinf_norm : float
        ``‖F_l(P, K)‖∞`` (``inf`` if unstable).
    hinf_frequency : float or None
        Frequency (rad/s) of the peak, ``None`` if unstable.
    h2_norm : float
        H2 norm of the strictly proper part (``inf`` if unstable).
    h2_norm_below_nyquist : float or None
        :func:`band_limited_h2` up to the requested band, ``None`` if not asked (or unstable).
    """

    stable: bool
    hinf_norm: float
    hinf_frequency: float | None
    h2_norm: float
    h2_norm_below_nyquist: float | None = None

    def as_dict(self) -> dict:
        """The design file's ``continuous`` entry (``h2_norm_below_nyquist`` only if computed)."""
        out = dict(stable=self.stable, hinf_norm=self.hinf_norm,
                   hinf_frequency=self.hinf_frequency, h2_norm=self.h2_norm)
        if self.h2_norm_below_nyquist is not None:
            out["h2_norm_below_nyquist"] = self.h2_norm_below_nyquist
        return out


def band_limited_h2(G: SS, omega_max: float, points: int = 6000) -> float:
    """``((1/π) ∫₀^ω_max ‖G(jω) − G(∞)‖_F² dω)^½``: the part of the H2 norm below ``ω_max``.

    Compared with the sampled-data H2 norm it shows how much of a loop's spectrum lies above
    the Nyquist frequency (which no sampled loop can reproduce).
    """
    w = np.concatenate([np.linspace(0.0, 1.0, 200)[:-1] * min(1.0, omega_max),
                        np.logspace(0, np.log10(omega_max), points)]) if omega_max > 1 \
        else np.linspace(0.0, omega_max, points)
    F = G.freqresp(w) - G.D[None]
    f = np.sum(np.abs(F) ** 2, axis=(1, 2))
    return float(np.sqrt(np.trapezoid(f, w) / np.pi))


def closed_loop_norms(P: SS, K: SS, ny: int, nu: int, band: float | None = None
                      ) -> ClosedLoopNorms:
    """Stability, H∞ norm (and its frequency) and strictly-proper H2 norm of ``F_l(P, K)``.

    With ``band`` (rad/s), also the band-limited H2 norm (:func:`band_limited_h2`).
    """
    cl = lft_lower(P, K, ny, nu)
    if not is_stable(cl):
        return ClosedLoopNorms(stable=False, hinf_norm=float("inf"), hinf_frequency=None,
                               h2_norm=float("inf"))
    g, w = hinf_norm(cl, return_frequency=True)
    return ClosedLoopNorms(stable=True, hinf_norm=float(g), hinf_frequency=float(w),
                           h2_norm=float(h2_norm(cl)),
                           h2_norm_below_nyquist=None if band is None
                           else band_limited_h2(cl, band))
