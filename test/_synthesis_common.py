"""Shared, cached results for the synthesis tests (one full design run per test run, shared by the
pytest-xdist workers: ``_shared``)."""
from __future__ import annotations

import functools
import json
from pathlib import Path

import control
import numpy as np
from _shared import shared_file


def _design(path: Path) -> None:
    from uarm_control.cli.design import main

    assert main(["--json", str(path), "--quiet"]) == 0


def design_path() -> Path:
    """The design file of ``design --json`` (seed 000, every controller), made once per test run."""
    return shared_file("design/design.json", _design)


@functools.cache
def design_run() -> tuple[dict, str]:
    """``(content, path)`` of :func:`design_path`."""
    path = design_path()
    return json.loads(path.read_text()), str(path)


def ss_from(d: dict, dt=None) -> control.StateSpace:
    """``control.StateSpace`` from a design-file matrix dict (independent of our SS class)."""
    D = np.asarray(d["D"], float)
    n = len(d["A"])
    A = np.asarray(d["A"], float).reshape(n, n) if n else np.zeros((0, 0))
    B = np.asarray(d["B"], float).reshape(n, D.shape[1]) if n else np.zeros((0, D.shape[1]))
    C = np.asarray(d["C"], float).reshape(D.shape[0], n) if n else np.zeros((D.shape[0], 0))
    return control.ss(A, B, C, D, 0 if dt is None else dt)


def grid_peak(sys: control.StateSpace, omega: np.ndarray) -> float:
    """Peak of the largest singular value on a frequency grid, via python-control."""
    resp = control.frequency_response(sys, omega, squeeze=False)
    G = np.asarray(resp.frdata if hasattr(resp, "frdata") else resp.fresp)   # (p, m, F)
    G = np.moveaxis(G.reshape(sys.noutputs, sys.ninputs, -1), -1, 0)
    return float(np.linalg.norm(G, ord=2, axis=(1, 2)).max())
