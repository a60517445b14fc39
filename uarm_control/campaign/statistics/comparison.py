"""The paired comparison "A < B" of two laws on a metric in a disturbance, over the samples (rigs)
where both are scored: mean paired log ratio, seeded percentile bootstrap interval, exact sign
test, verdict."""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import stats

from .cells import Index, score, unique

__all__ = ["LOG_FLOOR", "N_RESAMPLES", "BOOTSTRAP_SEED", "HOLDS", "REVERSED", "UNDECIDED", "TOO_FEW",
           "Comparison", "paired_scores", "paired_comparison"]

#: Scores are positive; a score at or below zero is taken as this floor in a log ratio.
LOG_FLOOR: float = 1e-12
#: Bootstrap resamples and the seed that makes the intervals reproducible.
N_RESAMPLES: int = 2000
BOOTSTRAP_SEED: int = 0

#: Verdicts of one pairwise ordering.
HOLDS, REVERSED, UNDECIDED, TOO_FEW = "holds", "reversed", "undecided", "too few samples"


@dataclass(frozen=True)
class Comparison:
    """The paired comparison "``better`` < ``worse``" on ``metric`` under disturbance ``disturbance``.

    Attributes
    ----------
    better, worse : str
        Laws ``A`` and ``B`` of the ordering ``A < B``.
    metric, disturbance : str
        What is compared, and where.
    n : int
        Samples where both runs are scored (the pairs).
    mean_log_ratio : float
        Mean over the pairs of ``ln(B / A)``; positive when ``A`` is lower. ``nan`` if ``n = 0``.
    ratio : float
        ``exp(mean_log_ratio)``: the geometric mean of ``B / A``.
    interval : (float, float)
        Percentile bootstrap interval of ``mean_log_ratio`` at ``confidence`` (``nan`` if ``n < 2``).
    confidence : float
        Two-sided level of ``interval``.
    n_better, n_ties : int
        Pairs with ``A < B``, and with ``A == B``.
    share_better : float
        ``n_better / n``.
    p_value : float
        Exact two-sided sign test of ``P(A < B) = 1/2`` over the pairs that are not ties.
    verdict : str
        :data:`HOLDS` (``interval`` above 0), :data:`REVERSED` (below 0), :data:`UNDECIDED`, or
        :data:`TOO_FEW` (``n < 2``).
    samples : tuple of int
        The paired samples, ascending.
    """

    better: str
    worse: str
    metric: str
    disturbance: str
    n: int
    mean_log_ratio: float
    ratio: float
    interval: tuple[float, float]
    confidence: float
    n_better: int
    n_ties: int
    share_better: float
    p_value: float
    verdict: str
    samples: tuple[int, ...] = field(repr=False, default=())


def paired_scores(runs: Iterable[Mapping[str, Any]], metric: str, disturbance: str, a: str, b: str,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The samples where laws ``a`` and ``b`` are both scored on ``metric`` in ``disturbance``.

    Returns
    -------
    samples : ndarray of int
        Ascending.
    score_a, score_b : ndarray of float
        The two laws' scores on those samples.
    """
    return paired(unique(runs), metric, disturbance, a, b)



def paired(index: Index, metric: str, disturbance: str, a: str, b: str,
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    scores: dict[str, dict[int, float]] = {a: {}, b: {}}
    for (sample, law, d), record in index.items():
        if d == disturbance and law in scores:
            value = score(record, metric)
            if value is not None:
                scores[law][sample] = value
    samples = np.array(sorted(set(scores[a]) & set(scores[b])), dtype=int)
    return (samples, np.array([scores[a][s] for s in samples], dtype=float),
            np.array([scores[b][s] for s in samples], dtype=float))


def _bootstrap_means(d: np.ndarray, n_resamples: int, seed: int) -> np.ndarray:
    """Means of ``n_resamples`` resamples (with replacement) of ``d``, from ``default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    means = np.empty(n_resamples)
    block = max(1, 2_000_000 // max(d.size, 1))  # bounded memory for large campaigns
    for start in range(0, n_resamples, block):
        stop = min(n_resamples, start + block)
        means[start:stop] = d[rng.integers(0, d.size, size=(stop - start, d.size))].mean(axis=1)
    return means


def paired_comparison(runs: Iterable[Mapping[str, Any]], metric: str, disturbance: str, better: str,
                      worse: str, *, confidence: float = 0.95, n_resamples: int = N_RESAMPLES,
                      seed: int = BOOTSTRAP_SEED) -> Comparison:
    """How surely ``better``'s ``metric`` is lower than ``worse``'s under disturbance ``disturbance``.

    Over the samples where both runs are scored, the statistic is the mean paired log ratio
    ``mean_i ln(B_i / A_i)`` (``A`` = ``better``, ``B`` = ``worse``; scores at or below zero are
    taken as :data:`LOG_FLOOR`). A log ratio is scale-free (a factor 2 either way weighs alike) and
    tames the heavy right tail of Monte-Carlo scores.

    Parameters
    ----------
    runs : iterable of dict
        The campaign's records.
    metric : str
        ``E_tau``, ``L2_sq_deg`` or ``L2_deg``.
    disturbance : str
        The disturbance.
    better, worse : str
        Laws ``A`` and ``B`` of the ordering ``A < B``.
    confidence : float, optional
        Two-sided level of the percentile bootstrap interval (default 0.95).
    n_resamples : int, optional
        Bootstrap resamples of the samples, with replacement (default :data:`N_RESAMPLES`).
    seed : int, optional
        Seed of the bootstrap's generator (default :data:`BOOTSTRAP_SEED`): the same records give
        the same interval.

    Returns
    -------
    Comparison
        With the verdict :data:`HOLDS` if the interval's lower end is above 0, :data:`REVERSED` if
        its upper end is below 0, :data:`UNDECIDED` otherwise, :data:`TOO_FEW` with fewer than 2
        pairs. ``share_better`` and the exact two-sided sign test
        (:func:`scipy.stats.binomtest` of the pairs with ``A < B`` among those that are not ties)
        need no assumption on the distribution of the ratio.

    Notes
    -----
    The bootstrap resamples whole samples (rigs), so it keeps the pairing. A percentile interval
    needs enough resamples in its tails: at the Bonferroni levels of :func:`evaluate_claim` (down
    to ``0.05 / 18`` per tail) 2000 resamples leave a handful beyond each end, enough for a
    verdict, not for a third digit.
    """
    return comparison(unique(runs), metric, disturbance, better, worse, confidence, n_resamples, seed)


def comparison(index: Index, metric: str, disturbance: str, better: str, worse: str, confidence: float,
                n_resamples: int, seed: int) -> Comparison:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), not {confidence}")
    samples, a, b = paired(index, metric, disturbance, better, worse)
    n = int(samples.size)
    nan = float("nan")
    if n == 0:
        return Comparison(better, worse, metric, disturbance, 0, nan, nan, (nan, nan), confidence, 0, 0, nan,
                          1.0, TOO_FEW, ())
    d = np.log(np.maximum(b, LOG_FLOOR)) - np.log(np.maximum(a, LOG_FLOOR))
    mean = float(np.mean(d))
    n_better, n_ties = int(np.sum(a < b)), int(np.sum(a == b))
    n_untied = n - n_ties
    p_value = float(stats.binomtest(n_better, n_untied, 0.5).pvalue) if n_untied else 1.0
    if n < 2:
        interval, verdict = (nan, nan), TOO_FEW
    else:
        alpha = 1.0 - confidence
        means = _bootstrap_means(d, n_resamples, seed)
        low, high = np.quantile(means, [alpha / 2.0, 1.0 - alpha / 2.0])
        interval = (float(low), float(high))
        verdict = HOLDS if low > 0.0 else REVERSED if high < 0.0 else UNDECIDED
    return Comparison(better, worse, metric, disturbance, n, mean, math.exp(mean), interval, confidence,
                      n_better, n_ties, n_better / n, p_value, verdict, tuple(int(s) for s in samples))
