"""Mixed H2/H∞ control: Bernstein--Haddad (1989) coupled Riccati equations and an LMI cross-check.

Modules
-------
problem
    :class:`MixedProblem` (seed 000, eqs. 13--14) and the generalized plants of its H2 channel
    ``w → z2 = E1 x + E2 u`` and H∞ channel ``w → z∞ = E1 x + β E2 u``.
bernstein_haddad
    The coupled Riccati equations (15)--(17) solved by continuation in ``λ = γ⁻²``, and the
    auxiliary cost bound ``tr(Q̃ R̃)``.
lmi
    The multi-objective LMI formulation (Scherer, Gahinet, Chilali 1997), continuous and
    discrete (delta form).
"""
from .bernstein_haddad import MixedResult, auxiliary_cost, bernstein_haddad
from .lmi import LmiMixedResult, lmi_mixed_h2hinf
from .problem import MixedProblem, MixedSynthesisError, mixed_plant_h2, mixed_plant_hinf

__all__ = ["MixedProblem", "MixedResult", "bernstein_haddad", "mixed_plant_h2",
           "mixed_plant_hinf", "auxiliary_cost", "lmi_mixed_h2hinf", "LmiMixedResult",
           "MixedSynthesisError"]
