"""A moving average on the recorded stamps: the figures' torque, and the 10-ms mean reading.

The plant samples at 1 kHz and the torque the laws command chatters from sample to sample
(encoder quantisation through the derivative terms): drawn raw it is a solid band whose mean cannot
be read. The figures draw the 25-ms centred average over it; ``score --readings`` integrates the
trailing 10-ms average as one reading of eq. 28 (:mod:`.readings`). The scores themselves (eq. 28)
integrate the recorded samples.
"""
from __future__ import annotations

import numpy as np

__all__ = ["TORQUE_MEAN_S", "moving_average"]

#: The window the figures average the torque over (s).
TORQUE_MEAN_S = 0.025


def moving_average(stamps_ns: np.ndarray, values: np.ndarray, window_s: float = TORQUE_MEAN_S, *,
                   trailing: bool = False) -> np.ndarray:
    """Centred (or ``trailing``) boxcar mean of ``values`` over ``window_s`` of plant time, by the stamps.

    The mean at sample ``k`` is the plain mean of the samples ``i`` whose stamps lie in the half-open
    window ``[t_k − w/2, t_k + w/2)``: centred, so the average does not lag the positions and phase
    switches drawn on the same time axis (a trailing window of 25 ms would shift every feature by
    12.5 ms); half-open, so on a uniform grid of step ``Δt`` the window holds exactly ``w / Δt``
    samples when that is a whole number (25 at 1 kHz: the samples ``k − 12 … k + 12``, i.e.
    ``numpy.convolve(x, ones(25) / 25, "valid")`` away from the ends). The window is in time, not in
    samples: a gap in the stamps holds fewer samples, a denser grid more.

    ``trailing``: the window ``(t_k − w, t_k]`` instead, the mean of what was measured up to ``t_k``
    (a causal filter; on a uniform grid the last ``w / Δt`` samples, sample ``k`` included).

    Edges: near either end the window is cut to the samples that exist (at the first sample, the
    mean of those in ``[t_0, t_0 + w/2)``): every sample has a value, the trace spans the run, and
    a constant stays that constant up to the ends. NaN samples are left out of the mean; a window
    with no finite sample gives NaN.

    Parameters
    ----------
    stamps_ns
        Strictly increasing sample stamps (ns), shape ``(N,)``.
    values
        Samples, shape ``(N,)`` or ``(N, n)`` (one column per joint, each averaged alone).
    window_s
        Window length (s), > 0.

    Returns
    -------
    numpy.ndarray
        The averages, of ``values``' shape.

    Raises
    ------
    ValueError
        ``window_s`` not positive, or the shapes do not match.
    """
    if not window_s > 0.0:
        raise ValueError(f"window_s must be > 0, got {window_s}")
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    x = np.asarray(values, dtype=float)
    if x.shape[:1] != stamps.shape or stamps.ndim != 1:
        raise ValueError(f"values of shape {x.shape} do not match stamps of shape {stamps.shape}")
    columns = x.reshape(len(stamps), -1)
    if trailing:
        width = int(round(window_s * 1e9))
        lo = np.searchsorted(stamps, stamps - width, side="right")
        hi = np.arange(1, len(stamps) + 1)
    else:
        half = int(round(window_s * 1e9 / 2.0))
        lo = np.searchsorted(stamps, stamps - half, side="left")
        hi = np.searchsorted(stamps, stamps + half, side="left")
    finite = np.isfinite(columns)
    zero = np.zeros((1, columns.shape[1]))
    total = np.vstack([zero, np.cumsum(np.where(finite, columns, 0.0), axis=0)])
    count = np.vstack([zero, np.cumsum(finite, axis=0)])
    n = count[hi] - count[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, (total[hi] - total[lo]) / n, np.nan)
    return mean.reshape(x.shape)
