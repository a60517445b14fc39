"""The four synthesis methods, one module each, behind :class:`~.base.SynthesisMethod`.

Each method takes the phase's :class:`~.base.PhaseContext` (continuous ``P``, discrete design
plant ``Pd``, its bilinear image ``Pt``, sizes and options) and returns a
:class:`~.base.MethodSynthesis`: continuous controller, γ, typed details, synthesis plant entry,
direct discrete-time route and sampled-data objective.

========  ==========================================================================
``h2``    :class:`~.h2.H2Method`: ``h2syn`` with ``D11 := 0``
``hinf``  :class:`~.hinf.HinfMethod`: γ-bisection + central controller
``h2hinf`` :class:`~.h2hinf.MixedMethod`: Bernstein--Haddad coupled Riccati equations
``mu``    :class:`~.mu.MuMethod`: D-K iteration
========  ==========================================================================
"""
from __future__ import annotations

from .base import MethodSynthesis, PhaseContext, SynthesisMethod, SynthesisPlant
from .h2 import H2Method
from .h2hinf import MixedMethod
from .hinf import HinfMethod
from .mu import MuMethod

__all__ = ["REGISTRY", "METHODS", "get_method", "MethodSynthesis", "PhaseContext",
           "SynthesisMethod", "SynthesisPlant"]

#: the methods by name, in the order of the design file
REGISTRY: dict[str, SynthesisMethod] = {m.name: m for m in (H2Method(), HinfMethod(),
                                                              MixedMethod(), MuMethod())}

#: method names in design order
METHODS: tuple[str, ...] = tuple(REGISTRY)


def get_method(name: str) -> SynthesisMethod:
    """The registered method ``name`` (``KeyError`` with the known names otherwise)."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown method {name!r} (known: {', '.join(METHODS)})") from None
