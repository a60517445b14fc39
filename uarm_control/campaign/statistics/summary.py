"""Per (law, disturbance): counts, score statistics and failure rates (``summary_table``)."""
from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..records import FAILURE_KINDS, failure_kinds
from .cells import cells, score, unique

__all__ = ["METRICS", "summary_table"]

#: The scores of a record, in the order of the tables.
METRICS: tuple[str, ...] = ("E_tau", "L2_sq_deg", "L2_deg")


def _describe(values: Sequence[float]) -> dict[str, float]:
    x = np.asarray(values, dtype=float)
    nan = float("nan")
    if x.size == 0:
        return dict(n=0, mean=nan, sd=nan, p5=nan, p50=nan, p95=nan)
    p5, p50, p95 = np.percentile(x, [5.0, 50.0, 95.0])
    return dict(n=int(x.size), mean=float(np.mean(x)), sd=float(np.std(x, ddof=1)) if x.size > 1 else nan,
                p5=float(p5), p50=float(p50), p95=float(p95))


def summary_table(runs: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per (law, disturbance): counts, score statistics and failure rates.

    Parameters
    ----------
    runs : iterable of dict
        The campaign's records (``uarm_control.campaign.records``).

    Returns
    -------
    list of dict
        One row per (law, disturbance) present, laws then profiles in the contract's order, with
        keys

        ``law``, ``disturbance``
        ``n``
            Runs of the cell.
        ``n_scored``
            Runs with every score of :data:`METRICS` (not faulted).
        ``E_tau``, ``L2_sq_deg``, ``L2_deg``
            Each a dict ``{n, mean, sd, p5, p50, p95}`` over the runs where that score is present:
            ``sd`` with ``ddof=1`` (``nan`` for fewer than 2 runs), percentiles by numpy's default
            (linear) interpolation, ``nan`` for no run.
        ``n_failed``, ``failure_rate``
            Failed runs, and their share of all ``n`` runs.
        ``final_error``
            ``{"max_abs": {n, mean, sd, p5, p50, p95} of max_j |e_j| (°), "median_abs": [median
            |e_j| per joint]}`` over the runs with a ``final_error_deg`` (faulted runs included:
            where the joints ended).
        ``failures``
            ``{kind: {"n": count, "rate": count / n}}`` for every kind of :data:`FAILURE_KINDS`
            (and any other kind found): runs whose ``failure`` has a reason of that kind. A run may
            have several kinds, so the rates may add up to more than ``failure_rate``.

    Examples
    --------
    >>> rows = summary_table([dict(sample=0, law="h2", disturbance="none", E_tau=1.0, L2_deg=2.0,
    ...                            L2_sq_deg=4.0, failed=False, failure="")])
    >>> rows[0]["n"], rows[0]["E_tau"]["mean"], rows[0]["failure_rate"]
    (1, 1.0, 0.0)
    """
    rows = []
    by_cell = cells(unique(runs))
    kinds = list(FAILURE_KINDS)
    for records in by_cell.values():
        for record in records:
            kinds += [k for k in failure_kinds(record) if k not in kinds]
    for (law, disturbance), records in by_cell.items():
        n = len(records)
        row: dict[str, Any] = dict(law=law, disturbance=disturbance, n=n,
                                   n_scored=sum(all(score(r, m) is not None for m in METRICS) for r in records))
        for metric in METRICS:
            row[metric] = _describe([s for s in (score(r, metric) for r in records) if s is not None])
        errors = np.abs(np.array([r["final_error_deg"] for r in records if r.get("final_error_deg")], dtype=float))
        row["final_error"] = dict(
            max_abs=_describe(errors.max(axis=1) if errors.size else []),
            median_abs=[float(v) for v in np.median(errors, axis=0)] if errors.size else [])
        failed = sum(bool(r.get("failed")) for r in records)
        row["n_failed"], row["failure_rate"] = failed, failed / n
        counts = {kind: sum(kind in failure_kinds(r) for r in records) for kind in kinds}
        row["failures"] = {kind: dict(n=c, rate=c / n) for kind, c in counts.items()}
        rows.append(row)
    return rows
