"""The seed's claims (``seed000.CLAIMS``) as verdicts: every ordering of a claim under every disturbance,
at a Bonferroni-corrected level, and the share of samples in which the whole claim holds."""
from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ...seed000 import CLAIMS, Claim
from .cells import unique
from .comparison import BOOTSTRAP_SEED, HOLDS, N_RESAMPLES, REVERSED, TOO_FEW, UNDECIDED, Comparison, comparison, paired

__all__ = ["SURVIVES", "FAILS", "NOT_TESTED", "ClaimResult", "evaluate_claim", "evaluate_claims"]

#: Verdicts of a claim (besides :data:`UNDECIDED` and :data:`TOO_FEW`).
SURVIVES, FAILS, NOT_TESTED = "survives", "fails", "not tested"


@dataclass(frozen=True)
class ClaimResult:
    """A claim's verdict from its pairwise comparisons.

    Attributes
    ----------
    claim : Claim
    verdict : str
        :data:`SURVIVES` (every comparison holds at the corrected level), :data:`FAILS` (one is
        reversed), :data:`UNDECIDED`, :data:`TOO_FEW` (no comparison has 2 pairs) or
        :data:`NOT_TESTED` (none of its comparisons has its laws and disturbance in the data).
    m : int
        Comparisons tested.
    confidence : float
        The Bonferroni-corrected level of every interval, ``1 − 0.05 / m``.
    comparisons : tuple of Comparison
        The tested comparisons, disturbance by disturbance.
    untested : tuple of (str, str, str)
        ``(A, B, disturbance)`` of the comparisons whose laws or disturbance are absent.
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


def evaluate_claim(runs: Iterable[Mapping[str, Any]], claim: Claim, *, level: float = 0.05,
                   n_resamples: int = N_RESAMPLES, seed: int = BOOTSTRAP_SEED) -> ClaimResult:
    """A claim's verdict: every comparison, under every disturbance, at a Bonferroni-corrected level.

    Only comparisons whose two laws and disturbance are in the data are tested; their number is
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
    index = unique(runs)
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
    comparisons = tuple(comparison(index, claim.metric, d, a, b, confidence, n_resamples, seed)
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
        samples, sa, sb = paired(index, claim.metric, d, a, b)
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
    index = unique(runs)
    return [evaluate_claim(index.values(), claim, level=level, n_resamples=n_resamples, seed=seed)
            for claim in claims]
