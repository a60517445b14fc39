"""Offline scoring of recorded runs: seed 000's E_τ and L2 (eq. 28), tables, figures.

From Python (what ``score`` and the study do)::

    from uarm_control.scoring import load_run, score_run, format_tables, write_json
    runs = [load_run(bag, need_phase=True) for bag in bags]
    scores = [score_run(run) for run in runs]          # RunScore; .record() is the JSON record
    print(format_tables(scores, paper=True))

Nothing here imports rclpy. Quadrature and time grid: ``docs/recording.md``.
"""
from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from .bagdata import BagError, RunData, load_run
from .metrics import RunScore, rms_error_deg, score_run, total_torque
from .paper import PAPER_VALUES, law_name, paper_value
from .report import L2_UNIT_NOTE, PaperFit, fit_summary, format_tables, paper_fit, records, write_csv, write_json


def score_bags(bags: Iterable[Path | str]) -> list[RunScore]:
    """:func:`score_run` of :func:`load_run` for each bag, in order.

    Raises
    ------
    BagError
        The first bag that cannot be scored (its path and the reason in the message).
    """
    return [score_run(load_run(bag)) for bag in bags]


__all__ = ["BagError", "L2_UNIT_NOTE", "PAPER_VALUES", "PaperFit", "RunData", "RunScore", "fit_summary",
           "format_tables", "law_name", "paper_fit",
           "load_run", "paper_value", "records", "rms_error_deg", "score_bags", "score_run", "total_torque",
           "write_csv", "write_json"]
