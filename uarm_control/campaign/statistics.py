"""Statistics of a campaign's records: summaries, the seed's orderings with paired bootstrap
confidence, and a sensitivity ranking of the perturbed parameters.

A campaign runs every law under every disturbance profile on the same ``N`` perturbed rigs: the
sample index ``i`` is the same rig for every law, so two laws are compared *paired* over the
samples (the rig-to-rig spread, which is common to both, cancels in the per-sample ratio).

summary_table        per (law, disturbance): counts, mean / sd / percentiles, failure rates
paired_comparison    "A < B" on a metric in a profile: mean paired log ratio, bootstrap interval,
                     sign test
evaluate_claims      the seed's claims (:data:`CLAIMS`) as verdicts, Bonferroni-corrected
sensitivity_ranking  |Spearman ρ| of every perturbed feature against a metric

Pure numpy / scipy; every result is a deterministic function of the records (the bootstrap is
seeded). A ``run_key`` that occurs more than once counts once: its last record.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import stats

from ..contract import DISTURBANCE_PROFILES, H2, H2HINF, HINF, LAWS, MU, NO_DISTURBANCE, SEED000_DISTURBANCE_PROFILES
from .records import FAILURE_KINDS, failure_kinds, run_key

__all__ = ["METRICS", "SENSITIVITY_METRICS", "EXCLUDED_FEATURES", "LOG_FLOOR", "N_RESAMPLES",
           "BOOTSTRAP_SEED", "HOLDS", "REVERSED", "UNDECIDED", "TOO_FEW", "SURVIVES", "FAILS",
           "NOT_TESTED", "Claim", "Comparison", "ClaimResult", "CLAIMS", "summary_table",
           "paired_scores", "paired_comparison", "evaluate_claim", "evaluate_claims", "features",
           "sensitivity_ranking", "noise_threshold", "law_order", "disturbance_order", "cell_scores"]

#: The scores of a record, in the order of the tables.
METRICS: tuple[str, ...] = ("E_tau", "L2_sq_deg", "L2_deg")
#: The metrics the sensitivity ranking screens.
SENSITIVITY_METRICS: tuple[str, ...] = ("E_tau", "L2_sq_deg")
#: Parameters that are never features: ``noise_seed`` is a random seed, not a physical quantity.
EXCLUDED_FEATURES: tuple[str, ...] = ("noise_seed",)
#: Scores are positive; a score at or below zero is taken as this floor in a log ratio.
LOG_FLOOR: float = 1e-12
#: Bootstrap resamples and the seed that makes the intervals reproducible.
N_RESAMPLES: int = 2000
BOOTSTRAP_SEED: int = 0

#: Verdicts of one pairwise ordering.
HOLDS, REVERSED, UNDECIDED, TOO_FEW = "holds", "reversed", "undecided", "too few samples"
#: Verdicts of a claim (besides :data:`UNDECIDED` and :data:`TOO_FEW`).
SURVIVES, FAILS, NOT_TESTED = "survives", "fails", "not tested"

_, _TD1, _TD2 = SEED000_DISTURBANCE_PROFILES


# -- the seed's claims ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Claim:
    """One claim of the seed, as pairwise orderings of the laws on one metric.

    Attributes
    ----------
    id : str
        Short name (``C1`` ...).
    text : str
        The claim in words.
    metric : str
        The record's score compared (``E_tau``, ``L2_sq_deg`` ...).
    disturbances : tuple of str
        The profiles in which the claim is made; every comparison is made in each of them.
    comparisons : tuple of (str, str)
        ``(A, B)``: law ``A`` scores lower than law ``B``.
    """

    id: str
    text: str
    metric: str
    disturbances: tuple[str, ...]
    comparisons: tuple[tuple[str, str], ...]


#: The seed's claims about the four robust laws (seed 000, Tables 6–8; ``ct`` is not in them). The
#: seed's L2 is read as the mean square (docs/assumptions.md, S1): the L2 claims compare
#: ``L2_sq_deg``. Per sample ``ln(L2_sq ratio) = 2 ln(L2 ratio)``, so every verdict is the same on
#: ``L2_deg``.
CLAIMS: tuple[Claim, ...] = (
    Claim("C1", "H∞ gives the least total torque E_τ", "E_tau",
          (NO_DISTURBANCE, _TD1, _TD2), ((HINF, H2), (HINF, H2HINF), (HINF, MU))),
    Claim("C2", "H2/H∞ gives the least position error without disturbance", "L2_sq_deg",
          (NO_DISTURBANCE,), ((H2HINF, H2), (H2HINF, HINF), (H2HINF, MU))),
    Claim("C3", "μ gives the least position error under disturbance (and μ < H∞ < H2 in L2)",
          "L2_sq_deg", (_TD1, _TD2), ((MU, H2), (MU, HINF), (MU, H2HINF), (HINF, H2))),
    Claim("C4", "H2 is the worst under disturbance", "L2_sq_deg",
          (_TD1, _TD2), ((HINF, H2), (H2HINF, H2), (MU, H2))),
)


@dataclass(frozen=True)
class Comparison:
    """The paired comparison "``better`` < ``worse``" on ``metric`` in profile ``disturbance``.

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


@dataclass(frozen=True)
class ClaimResult:
    """A claim's verdict from its pairwise comparisons.

    Attributes
    ----------
    claim : Claim
    verdict : str
        :data:`SURVIVES` (every comparison holds at the corrected level), :data:`FAILS` (one is
        reversed), :data:`UNDECIDED`, :data:`TOO_FEW` (no comparison has 2 pairs) or
        :data:`NOT_TESTED` (none of its comparisons has its laws and profile in the data).
    m : int
        Comparisons tested.
    confidence : float
        The Bonferroni-corrected level of every interval, ``1 − 0.05 / m``.
    comparisons : tuple of Comparison
        The tested comparisons, profile by profile.
    untested : tuple of (str, str, str)
        ``(A, B, disturbance)`` of the comparisons whose laws or profile are absent.
    n_samples : int
        Samples where every tested comparison is scored.
    share_all : float
        Share of those samples in which every tested comparison holds at once (``nan`` if none).
    """

    claim: Claim
    verdict: str
    m: int
    confidence: float
    comparisons: tuple[Comparison, ...]
    untested: tuple[tuple[str, str, str], ...]
    n_samples: int
    share_all: float


# -- records ----------------------------------------------------------------------------------------------
def _ordered(values: Iterable[str], canonical: Sequence[str]) -> list[str]:
    present = set(values)
    return [v for v in canonical if v in present] + sorted(present - set(canonical))


def law_order(laws: Iterable[str]) -> list[str]:
    """``laws`` without repeats, in the contract's order (``ct``, the robust laws, ...), others sorted."""
    return _ordered(laws, LAWS)


def disturbance_order(disturbances: Iterable[str]) -> list[str]:
    """``disturbances`` without repeats, in the contract's order (``none``, ``td1``, ``td2``, ...)."""
    return _ordered(disturbances, DISTURBANCE_PROFILES)


def _unique(runs: Iterable[Mapping[str, Any]]) -> dict[tuple[int, str, str], Mapping[str, Any]]:
    """Records by ``run_key``; a key seen twice keeps its last record."""
    index: dict[tuple[int, str, str], Mapping[str, Any]] = {}
    for record in runs:
        index[run_key(record)] = record
    return index


def _score(record: Mapping[str, Any], metric: str) -> float | None:
    """The record's ``metric`` as a float, ``None`` if missing or not finite (a faulted run)."""
    value = record.get(metric)
    if value is None or isinstance(value, bool):
        return None
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _cells(index: Mapping[tuple[int, str, str], Mapping[str, Any]]) -> dict[tuple[str, str], list[Mapping[str, Any]]]:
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
    out = {cell: [s for s in (_score(r, metric) for r in records) if s is not None]
           for cell, records in _cells(_unique(runs)).items()}
    return {cell: values for cell, values in out.items() if values}


# -- summary ------------------------------------------------------------------------------------------------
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
    cells = _cells(_unique(runs))
    kinds = list(FAILURE_KINDS)
    for records in cells.values():
        for record in records:
            kinds += [k for k in failure_kinds(record) if k not in kinds]
    for (law, disturbance), records in cells.items():
        n = len(records)
        row: dict[str, Any] = dict(law=law, disturbance=disturbance, n=n,
                                   n_scored=sum(all(_score(r, m) is not None for m in METRICS) for r in records))
        for metric in METRICS:
            row[metric] = _describe([s for s in (_score(r, metric) for r in records) if s is not None])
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


# -- paired comparisons ---------------------------------------------------------------------------------------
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
    return _paired(_unique(runs), metric, disturbance, a, b)


_Index = Mapping[tuple[int, str, str], Mapping[str, Any]]


def _paired(index: _Index, metric: str, disturbance: str, a: str, b: str,
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    scores: dict[str, dict[int, float]] = {a: {}, b: {}}
    for (sample, law, d), record in index.items():
        if d == disturbance and law in scores:
            value = _score(record, metric)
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
    """How surely ``better``'s ``metric`` is lower than ``worse``'s in profile ``disturbance``.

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
        The profile.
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
    return _comparison(_unique(runs), metric, disturbance, better, worse, confidence, n_resamples, seed)


def _comparison(index: _Index, metric: str, disturbance: str, better: str, worse: str, confidence: float,
                n_resamples: int, seed: int) -> Comparison:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), not {confidence}")
    samples, a, b = _paired(index, metric, disturbance, better, worse)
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


# -- claims -------------------------------------------------------------------------------------------------------
def evaluate_claim(runs: Iterable[Mapping[str, Any]], claim: Claim, *, level: float = 0.05,
                   n_resamples: int = N_RESAMPLES, seed: int = BOOTSTRAP_SEED) -> ClaimResult:
    """A claim's verdict: every comparison, in every profile, at a Bonferroni-corrected level.

    Only comparisons whose two laws and profile are in the data are tested; their number is
    ``m``, and each interval is the two-sided ``1 − level / m`` percentile bootstrap interval, so
    that the claim as a whole (all ``m`` orderings at once) survives at family-wise level
    ``1 − level`` (Bonferroni, valid whatever the dependence between the comparisons).

    Parameters
    ----------
    runs : iterable of dict
        The campaign's records.
    claim : Claim
        One of :data:`CLAIMS`, or any other.
    level : float, optional
        Family-wise error level (default 0.05).
    n_resamples, seed : int, optional
        As in :func:`paired_comparison`.

    Returns
    -------
    ClaimResult
        :data:`SURVIVES` if every tested comparison holds, :data:`FAILS` if any is reversed,
        :data:`NOT_TESTED` if none can be tested, :data:`TOO_FEW` if none has 2 pairs,
        :data:`UNDECIDED` otherwise; and the share of samples in which the whole claim holds
        (every tested ordering at once, in that sample).
    """
    index = _unique(runs)
    laws = {law for _, law, _ in index}
    disturbances = {d for _, _, d in index}
    tested: list[tuple[str, str, str]] = []  # (a, b, disturbance)
    untested: list[tuple[str, str, str]] = []
    for disturbance in claim.disturbances:
        for a, b in claim.comparisons:
            ok = disturbance in disturbances and a in laws and b in laws
            (tested if ok else untested).append((a, b, disturbance))
    m = len(tested)
    nan = float("nan")
    if m == 0:
        return ClaimResult(claim, NOT_TESTED, 0, nan, (), tuple(untested), 0, nan)
    confidence = 1.0 - level / m
    comparisons = tuple(_comparison(index, claim.metric, d, a, b, confidence, n_resamples, seed)
                        for a, b, d in tested)
    verdicts = [c.verdict for c in comparisons]
    if REVERSED in verdicts:
        verdict = FAILS
    elif all(v == HOLDS for v in verdicts):
        verdict = SURVIVES
    elif all(v == TOO_FEW for v in verdicts):
        verdict = TOO_FEW
    else:
        verdict = UNDECIDED
    # the whole claim, sample by sample, where every comparison is scored
    holds: dict[int, bool] = {}
    common: set[int] | None = None
    for a, b, d in tested:
        samples, sa, sb = _paired(index, claim.metric, d, a, b)
        common = set(samples.tolist()) if common is None else common & set(samples.tolist())
        for s, x, y in zip(samples.tolist(), sa, sb):
            holds[s] = holds.get(s, True) and bool(x < y)
    common = common or set()
    share = sum(holds[s] for s in common) / len(common) if common else nan
    return ClaimResult(claim, verdict, m, confidence, comparisons, tuple(untested), len(common), share)


def evaluate_claims(runs: Iterable[Mapping[str, Any]], claims: Sequence[Claim] = CLAIMS, *,
                    level: float = 0.05, n_resamples: int = N_RESAMPLES,
                    seed: int = BOOTSTRAP_SEED) -> list[ClaimResult]:
    """:func:`evaluate_claim` of every claim (default :data:`CLAIMS`), in order."""
    index = _unique(runs)
    return [evaluate_claim(index.values(), claim, level=level, n_resamples=n_resamples, seed=seed)
            for claim in claims]


# -- sensitivity ------------------------------------------------------------------------------------------------------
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
    for record in _unique(runs).values():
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
    index = _unique(runs)
    candidates = features(index.values())
    out: list[dict[str, Any]] = []
    for (law, disturbance), records in _cells(index).items():
        for metric in metrics:
            pairs = [(_flatten(r.get("params") or {}), _score(r, metric)) for r in records]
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

