"""The rig's sensors: encoder noise and quantization, and the velocity estimate.

(Friction is :mod:`.friction`, the drive between command and joint :mod:`.actuator`.) Defaults
and their reasons are in ``docs/assumptions.md``; :class:`~uarm_control.sim.config.RigConfig`
switches every non-ideality off with ``ideal=True``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["EncoderNoise", "quantize", "VelocityEstimator"]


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

    def skip(self) -> None:
        """Consume the sample :meth:`peek` showed."""
        self._next += 1


def quantize(position: Sequence[float], resolution: float) -> list[float]:
    """Encoder reading: each position rounded to the nearest multiple of ``resolution`` (rad),
    halves to even; ``resolution <= 0`` returns the positions unchanged (an ideal sensor)."""
    if resolution <= 0.0:
        return [float(x) for x in position]
    return [round(x / resolution) * resolution for x in position]


class VelocityEstimator:
    """The rig's velocity measurement: backward difference of encoder readings, low-pass filtered.

    .. math::  v_k = \\alpha v_{k-1} + (1-\\alpha)\\,\\frac{y_k - y_{k-1}}{T},\\qquad
               \\alpha = e^{-2\\pi f_c T}

    ``cutoff_hz <= 0`` disables the filter (plain backward difference). Works on plain lists:
    it runs once per plant period.
    """

    def __init__(self, n: int, period: float, cutoff_hz: float) -> None:
        if period <= 0.0:
            raise ValueError("sample period must be > 0")
        self.period = float(period)
        self.alpha = math.exp(-2.0 * math.pi * cutoff_hz * period) if cutoff_hz > 0.0 else 0.0
        self._previous = [0.0] * n
        self._estimate = [0.0] * n

    def reset(self, position: Sequence[float], velocity: Sequence[float] | None = None) -> None:
        """Start from reading ``position`` with estimate ``velocity`` (default zero)."""
        self._previous = [float(x) for x in position]
        self._estimate = [0.0] * len(self._previous) if velocity is None else [float(v) for v in velocity]

    def update(self, position: Sequence[float]) -> list[float]:
        """Feed the reading of the next sample; returns the new velocity estimate."""
        a, b, inv = self.alpha, 1.0 - self.alpha, 1.0 / self.period
        self._estimate = [a * v + b * (y - p) * inv for v, y, p in zip(self._estimate, position, self._previous)]
        self._previous = [float(y) for y in position]
        return list(self._estimate)

    @property
    def estimate(self) -> list[float]:
        return list(self._estimate)
