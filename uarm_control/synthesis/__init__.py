"""Robust controller synthesis for seed 000 (H2, H∞, mixed H2/H∞, μ) -- pure Python, no ROS.

Modules
-------
weights, generalized_plant
    Tables 2--4 (and the mixed design's E1, E2) and the generalized plant P(s) after eq. 25.
lti, norms, riccati, closed_loop
    State-space helpers, LFTs, H∞/H2 norms, Hamiltonian Riccati solver, closed-loop norms.
h2, hinf, mixed, mu
    The four syntheses (control.h2syn with D11 := 0; γ-bisection + central controller;
    Bernstein--Haddad coupled Riccati equations + LMI cross-check; D-K iteration).
methods
    One module per method behind one interface (``PhaseContext`` → ``MethodSynthesis``),
    registry ``METHODS = ("h2", "hinf", "h2hinf", "mu")``.
reduction, discretize, digital
    Controller reduction with error bounds, Tustin/ZOH, the discrete design plant, the
    sampled-data evaluation and the choice of the digital route.
options, pipeline, design_file, report
    The design options, the complete design run, the design file of INTERFACES.md (writer,
    reader, validator) and the docs/design.md report (studies, figures, markdown).

The controller node loads its controllers with
:func:`~uarm_control.synthesis.design_file.load_discrete_controller`.
"""
from .design_file import (
                          DesignFileError,
                          DiscreteController,
                          available_controllers,
                          load_discrete_controller,
                          read_design_file,
)

__all__ = ["DesignFileError", "DiscreteController", "available_controllers", "load_discrete_controller",
           "read_design_file"]
