"""The interface of one synthesis method: :class:`PhaseContext` in, :class:`MethodSynthesis` out.

A method (:class:`SynthesisMethod`) receives the generalized-plant context of one phase and
returns its continuous controller ``K`` with its level ``γ``, its typed details, the synthesis
plant entry of the design file, its direct discrete-time synthesis and the sampled-data objective
that chooses between the reduced + Tustin controller and the direct one
(:func:`~uarm_control.synthesis.digital.digitalize`).
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..digital import DirectDetails, Objective
from ..discretize import SampledDataNorms, sampled_data_norms
from ..generalized_plant import GeneralizedPlant
from ..lti import SS
from ..options import DesignOptions

__all__ = ["PhaseContext", "MethodSynthesis", "MethodDetails", "SynthesisPlant",
           "SynthesisMethod"]


@dataclass(frozen=True)
class PhaseContext:
    """Generalized plants of one phase, shared by every method.

    Attributes
    ----------
    phase : int
    opts : DesignOptions
    plant : GeneralizedPlant
        Seed 000's ``P(s)`` with its partition (``w1, w2, u → z1, z2, y``).
    P : SS
        Continuous ``P(s)``.
    Pr : SS
        ``P`` with the ``W_Δ`` states residualised (``W_Δ → W_Δ(0)``), continuous.
    Pd : SS
        Discrete design plant (``W_Δ → W_Δ(0)``, zero-order hold at ``dt``).
    Pt : SS
        Bilinear (Tustin) image of ``Pd``, continuous: the plant of the direct discrete
        syntheses that are continuous algorithms.
    on_iteration : callable, optional
        ``on_iteration(route, iteration)``: each iteration of an iterative synthesis (μ's D-K
        iterations) as it ends, ``route`` naming the plant (``continuous``: ``P``; ``direct``:
        ``Pt``). Progress only: it changes nothing.
    """

    phase: int
    opts: DesignOptions
    plant: GeneralizedPlant
    P: SS
    Pr: SS
    Pd: SS
    Pt: SS
    on_iteration: Callable[[str, Any], None] | None = field(default=None, compare=False)

    @property
    def ny(self) -> int:
        """Measurements ``y``."""
        return self.plant.ny

    @property
    def nu(self) -> int:
        """Controls ``u``."""
        return self.plant.nu

    @property
    def n(self) -> int:
        """Controlled joints (``= nu``; size of each uncertainty block)."""
        return self.plant.nu

    @property
    def wdelta_states(self) -> np.ndarray:
        """Indices of the ``W_Δ`` states in ``P``."""
        return np.arange(2 * self.n, 3 * self.n)

    def sampled(self, Kd: SS) -> SampledDataNorms:
        """Sampled-data norms of ``F_l(Pd, K_d)``."""
        return sampled_data_norms(self.Pd, Kd, self.ny, self.nu)

    def sampled_hinf(self, Kd: SS) -> tuple[float, bool]:
        """Objective: sampled-data H∞ norm (admissible = stable)."""
        r = self.sampled(Kd)
        return r.hinf, r.stable

    def sampled_h2(self, Kd: SS) -> tuple[float, bool]:
        """Objective: sampled-data H2 norm (admissible = stable)."""
        r = self.sampled(Kd)
        return r.h2, r.stable


class MethodDetails(Protocol):
    """Typed details of one method (design file: ``details``)."""

    def as_dict(self) -> dict: ...


@dataclass(frozen=True)
class SynthesisPlant:
    """The generalized plant a method synthesises on (design file: ``synthesis_plant``).

    ``plant`` is given only when it is not ``P`` itself (the mixed design's plants).
    """

    note: str
    plant: SS | None = None
    partition: dict | None = None
    weights: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """``{note}`` or ``{A, B, C, D, partition, note, <weights>}``."""
        if self.plant is None:
            return dict(note=self.note, **self.weights)
        out = self.plant.as_dict()
        out["partition"] = self.partition
        out.update(note=self.note, **self.weights)
        return out


@dataclass
class MethodSynthesis:
    """What a method hands to the pipeline.

    Attributes
    ----------
    K : SS
        Continuous controller (``u = K y``, positive feedback).
    gamma : float or None
        The method's level γ (``None`` for H2).
    details : MethodDetails
    synthesis_plant : SynthesisPlant
    seconds : float
        Synthesis time of ``K``.
    direct : callable
        ``direct() -> (K_d, DirectDetails)``: direct discrete-time synthesis.
    objective : callable
        Sampled-data objective choosing the exported controller.
    compare_direct : bool
        Compute the direct route even when reduction + Tustin is within tolerance.
    finish : callable or None
        ``finish(K_d)``: sampled-data checks of the exported controller, added to ``details``.
    """

    K: SS
    gamma: float | None
    details: MethodDetails
    synthesis_plant: SynthesisPlant
    seconds: float
    direct: Callable[[], tuple[SS, DirectDetails]]
    objective: Objective
    compare_direct: bool = False
    finish: Callable[[SS], None] | None = None


class SynthesisMethod(ABC):
    """One synthesis method (registered by :attr:`name` in :mod:`.methods`)."""

    #: key of the method in the design file and on the command line
    name: str = ""

    @abstractmethod
    def synthesize(self, ctx: PhaseContext) -> MethodSynthesis:
        """Continuous synthesis on ``ctx`` and the method's digital route."""
