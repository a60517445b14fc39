"""The rig's sensors: encoder noise and quantization, and the velocity estimate.

(Friction is :mod:`.friction`, the drive between command and joint :mod:`.actuator`.) Defaults
and their reasons are in ``docs/assumptions.md``; :class:`~uarm_control.sim.config.RigConfig`
switches every non-ideality off with ``ideal=True``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["EncoderNoise", "filtered_velocity", "quantize"]


class EncoderNoise:
    """Gaussian reading noise of standard deviation ``sigma`` (rad) per joint and sample, from a
    generator seeded with ``seed``: the same seed gives the same noise sequence after every
    :meth:`reset`. ``sigma == 0`` gives zeros and draws nothing.
    """

    BLOCK = 4096  # samples drawn at a time (one numpy call per block instead of per period)

    def __init__(self, n: int, sigma: float, seed: int) -> None:
        if not (sigma >= 0.0 and math.isfinite(sigma)):
            raise ValueError(f"encoder_noise must be finite and >= 0, got {sigma}")
        self.n, self.sigma, self.seed = n, float(sigma), int(seed)
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._array = np.zeros((0, self.n))
        self._block: list[list[float]] = []
        self._next = 0

    def _refill(self) -> None:
        if self._next == len(self._block):
            self._array = self.sigma * self._rng.standard_normal((self.BLOCK, self.n))
            self._block = self._array.tolist()
            self._next = 0

    def sample(self) -> list[float]:
        """The noise of the next reading, one value per joint (rad)."""
        if self.sigma == 0.0:
            return [0.0] * self.n
        self._refill()
        row = self._block[self._next]
        self._next += 1
        return row

    def peek(self) -> tuple[np.ndarray, int]:
        """``(block, row)``: ``block[row]`` is what :meth:`sample` returns next (the compiled rig reads
        it there; :meth:`skip` then consumes it). Only for ``sigma > 0``."""
        self._refill()
        return self._array, self._next

    def skip(self, count: int = 1) -> None:
        """Consume the sample :meth:`peek` showed (``count``: that many, all within the block)."""
        self._next += count


def quantize(position: Sequence[float], resolution: float) -> list[float]:
    """Encoder reading: each position rounded to the nearest multiple of ``resolution`` (rad),
    halves to even; ``resolution <= 0`` returns the positions unchanged (an ideal sensor)."""
    if resolution <= 0.0:
        return [float(x) for x in position]
    return [round(x / resolution) * resolution for x in position]


def filtered_velocity(alpha: float, inverse_period: float, estimate: Sequence[float], position: Sequence[float],
                      previous: Sequence[float]) -> list[float]:
    """The rig's velocity measurement: the backward difference of encoder readings, low-pass filtered.

    .. math::  v_k = \\alpha v_{k-1} + (1-\\alpha)\\,\\frac{y_k - y_{k-1}}{T},\\qquad
               \\alpha = e^{-2\\pi f_c T}

    (``α = 0``: no filter, the plain backward difference.) ``estimate`` is ``v_{k−1}``, ``position``
    ``y_k``, ``previous`` ``y_{k−1}``, ``inverse_period`` ``1/T``; returns ``v_k`` per joint.
    """
    a, b = alpha, 1.0 - alpha
    return [a * v + b * (y - p) * inverse_period for v, y, p in zip(estimate, position, previous)]
