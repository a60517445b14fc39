"""A first-order, monotone screen of the perturbed rig parameters: ``|Spearman ρ|`` of every
feature against a metric, per (law, disturbance)."""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats

from .cells import cells, score, unique

__all__ = ["SENSITIVITY_METRICS", "EXCLUDED_FEATURES", "features", "noise_threshold", "sensitivity_ranking"]

#: The metrics the sensitivity ranking screens.
SENSITIVITY_METRICS: tuple[str, ...] = ("E_tau", "L2_sq_deg")
#: Parameters that are never features: ``noise_seed`` is a random seed, not a physical quantity.
EXCLUDED_FEATURES: tuple[str, ...] = ("noise_seed",)


def _flatten(params: Mapping[str, Any]) -> dict[str, float]:
    """Numeric parameters by feature name; a per-joint list ``x`` becomes ``x[0]``, ``x[1]``, ..."""
    out: dict[str, float] = {}
    for name, value in params.items():
        if name in EXCLUDED_FEATURES:
            continue
        if isinstance(value, (list, tuple, np.ndarray)):
            for i, item in enumerate(value):
                if isinstance(item, (int, float, np.number)) and math.isfinite(float(item)):
                    out[f"{name}[{i}]"] = float(item)
        elif isinstance(value, (int, float, np.number)) and math.isfinite(float(value)):
            out[name] = float(value)
    return out


def features(runs: Iterable[Mapping[str, Any]]) -> list[str]:
    """The perturbed features of the records' ``params``: numeric, flattened per joint, not
    constant across the runs, not in :data:`EXCLUDED_FEATURES`; in order of first appearance."""
    values: dict[str, set[float]] = {}
    for record in unique(runs).values():
        for name, value in _flatten(record.get("params") or {}).items():
            values.setdefault(name, set()).add(value)
    return [name for name, seen in values.items() if len(seen) > 1]


def noise_threshold(n: int) -> float:
    """``2 / √n``: with ``n`` samples, a Spearman ``|ρ|`` below it is indistinguishable from noise.

    Under independence ρ is about normal with standard deviation ``1 / √(n − 1)``, so ``2 / √n``
    is close to its two-sided 5 % critical value (``nan`` for ``n < 1``).
    """
    return 2.0 / math.sqrt(n) if n >= 1 else float("nan")


def sensitivity_ranking(runs: Iterable[Mapping[str, Any]], metrics: Sequence[str] = SENSITIVITY_METRICS,
                        *, min_samples: int = 3) -> list[dict[str, Any]]:
    """The perturbed features ranked by ``|Spearman ρ|`` with each metric, per (law, disturbance).

    Parameters
    ----------
    runs : iterable of dict
        The campaign's records; each run's ``params`` gives the features (:func:`features`).
    metrics : sequence of str, optional
        Scores to explain (default :data:`SENSITIVITY_METRICS`: ``E_tau`` and ``L2_sq_deg``).
    min_samples : int, optional
        Fewest scored runs of a cell for which a rank correlation is computed (default 3); a
        cell with fewer has no entry.

    Returns
    -------
    list of dict
        One entry per (law, disturbance, metric, feature), with keys ``law``, ``disturbance``,
        ``metric``, ``feature``, ``rank`` (1 = strongest), ``rho`` (:func:`scipy.stats.spearmanr`),
        ``p_value`` (its two-sided test of ρ = 0), ``rho_sq`` and ``n`` (the scored runs used).
        Cells in the contract's order, metrics in the given order, then ``|ρ|`` descending (ties
        by feature name). Features constant within a cell, and a metric constant within it, give
        no entry.

    Notes
    -----
    This is a first-order, monotone screen: each feature alone against the metric, through ranks.
    ``ρ²`` is the share of the metric's rank variance that the feature's ranks explain alone (the
    R² of a straight-line fit of one rank on the other); the ``ρ²`` of several features do not add
    up when the features interact or are correlated, and a feature that matters only through an
    interaction, or non-monotonically, is not seen. It is chosen because Monte-Carlo scores have
    heavy tails (a few near-unstable rigs) that would dominate a Pearson correlation or a linear
    regression, while ranks are unmoved by them, and because it needs no model of the plant or of
    the score. With ``N`` samples, ``|ρ|`` below about ``2 / √N`` (:func:`noise_threshold`) is
    indistinguishable from noise; and among ``k`` features about ``0.05 k`` exceed it by chance.
    """
    index = unique(runs)
    candidates = features(index.values())
    out: list[dict[str, Any]] = []
    for (law, disturbance), records in cells(index).items():
        for metric in metrics:
            pairs = [(_flatten(r.get("params") or {}), score(r, metric)) for r in records]
            pairs = [(p, s) for p, s in pairs if s is not None]
            if len(pairs) < min_samples or len({s for _, s in pairs}) < 2:
                continue
            entries: list[dict[str, Any]] = []
            for feature in candidates:
                xs = [(p[feature], s) for p, s in pairs if feature in p]
                if len(xs) < min_samples or len({x for x, _ in xs}) < 2:
                    continue
                x, y = np.array(xs, dtype=float).T
                if np.ptp(y) == 0.0:
                    continue
                result = stats.spearmanr(x, y)
                rho, p_value = float(result.statistic), float(result.pvalue)
                if math.isfinite(rho):
                    entries.append(dict(law=law, disturbance=disturbance, metric=metric, feature=feature,
                                        rho=rho, p_value=p_value, rho_sq=rho * rho, n=len(xs)))
            entries.sort(key=lambda e: (-abs(e["rho"]), e["feature"]))
            for rank, entry in enumerate(entries, start=1):
                entry["rank"] = rank
            out += entries
    return out
