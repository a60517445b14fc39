"""Solving an SDP with cvxpy: a bounded ladder of solver settings, the final status (one place)."""
from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import cvxpy as cp

__all__ = ["solve_sdp"]

#: Statuses after which the ladder stops (the caller checks the solution itself).
SOLVED = ("optimal", "optimal_inaccurate")


def solve_sdp(prob: cp.Problem, solver: str, ladder: Sequence[Mapping[str, Any]] = ({},)) -> str:
    """Solve ``prob`` with ``solver``, trying each settings dict of ``ladder`` in turn until one
    ends ``optimal`` (or ``optimal_inaccurate``); the final status, or ``"solver error: …"``."""
    status = "not solved"
    for settings in ladder:
        try:
            with warnings.catch_warnings():   # the status is checked and reported instead
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver=solver, **settings)
            status = prob.status
        except cp.error.SolverError as exc:
            status = f"solver error: {exc}"
            continue
        if status in SOLVED:
            break
    return status
