"""The campaign's records per (law, disturbance), in the contract's order, and their scores.

A ``run_key`` that occurs more than once counts once: its last record.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from ...contract import DISTURBANCE_PROFILES, LAWS
from ..records import run_key

__all__ = ["law_order", "disturbance_order", "cell_scores"]

#: Records by ``run_key`` ``(sample, law, disturbance)``.
Index = Mapping[tuple[int, str, str], Mapping[str, Any]]


def _ordered(values: Iterable[str], canonical: Sequence[str]) -> list[str]:
    present = set(values)
    return [v for v in canonical if v in present] + sorted(present - set(canonical))


def law_order(laws: Iterable[str]) -> list[str]:
    """``laws`` without repeats, in the contract's order (``ct``, the robust laws, ...), others sorted."""
    return _ordered(laws, LAWS)


def disturbance_order(disturbances: Iterable[str]) -> list[str]:
    """``disturbances`` without repeats, in the contract's order (``none``, ``td1``, ``td2``, ...)."""
    return _ordered(disturbances, DISTURBANCE_PROFILES)


def unique(runs: Iterable[Mapping[str, Any]]) -> dict[tuple[int, str, str], Mapping[str, Any]]:
    """Records by ``run_key``; a key seen twice keeps its last record."""
    index: dict[tuple[int, str, str], Mapping[str, Any]] = {}
    for record in runs:
        index[run_key(record)] = record
    return index


def score(record: Mapping[str, Any], metric: str) -> float | None:
    """The record's ``metric`` as a float, ``None`` if missing or not finite (a faulted run)."""
    value = record.get(metric)
    if value is None or isinstance(value, bool):
        return None
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def cells(index: Mapping[tuple[int, str, str], Mapping[str, Any]]) -> dict[tuple[str, str], list[Mapping[str, Any]]]:
    """Records per (law, disturbance), cells and records in a fixed order."""
    groups: dict[tuple[str, str], list[tuple[int, Mapping[str, Any]]]] = {}
    for (sample, law, disturbance), record in index.items():
        groups.setdefault((law, disturbance), []).append((sample, record))
    laws = law_order(law for law, _ in groups)
    disturbances = disturbance_order(d for _, d in groups)
    return {(law, d): [r for _, r in sorted(groups[law, d], key=lambda item: item[0])]
            for law in laws for d in disturbances if (law, d) in groups}


def cell_scores(runs: Iterable[Mapping[str, Any]], metric: str) -> dict[tuple[str, str], list[float]]:
    """The finite ``metric`` scores per (law, disturbance), samples ascending; a repeated run key
    counts once (its last record), cells without a score are left out."""
    out = {cell: [s for s in (score(r, metric) for r in records) if s is not None]
           for cell, records in cells(unique(runs)).items()}
    return {cell: values for cell, values in out.items() if values}
