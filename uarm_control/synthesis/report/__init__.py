"""Sensitivity studies, figures and the ``docs/design.md`` report, all from one ``design`` run.

Modules
-------
studies
    :func:`sensitivity_studies`: γ vs the damaged/ambiguous seed data and the design margins
    (computing; JSON-ready, stored in the design file).
figures
    :func:`make_figures`: PNG singular-value and μ plots of the designs.
markdown, differences
    :func:`render_report`: the markdown page, rendered from the design-file dictionary only.
table5
    :func:`table5`: seed 000's Table 5 beside ours, compact (what the study prints).
"""
from .common import SEED_TABLE5
from .figures import make_figures
from .markdown import render_markdown, render_report
from .studies import sensitivity_studies
from .table5 import table5

__all__ = ["sensitivity_studies", "make_figures", "render_report", "render_markdown",
           "SEED_TABLE5", "table5"]
