"""Statistics of a campaign's records: summaries, the seed's orderings with paired bootstrap
confidence, and a sensitivity ranking of the perturbed parameters.

A campaign runs every law under every disturbance on the same ``N`` perturbed rigs: the
sample index ``i`` is the same rig for every law, so two laws are compared *paired* over the
samples (the rig-to-rig spread, which is common to both, cancels in the per-sample ratio).

One module a question:

cells        the records per (law, disturbance) and their scores (a repeated run counts once)
summary      summary_table: per (law, disturbance) counts, mean / sd / percentiles, failure rates
comparison   paired_comparison: "A < B" on a metric in a disturbance, mean paired log ratio, bootstrap
             interval, sign test, verdict
claims       evaluate_claims: the seed's claims (``seed000.CLAIMS``) as verdicts, Bonferroni-corrected
sensitivity  sensitivity_ranking: |Spearman ρ| of every perturbed feature against a metric

Pure numpy / scipy; every result is a deterministic function of the records (the bootstrap is
seeded). A ``run_key`` that occurs more than once counts once: its last record.
"""
from __future__ import annotations

from ...seed000 import CLAIMS, Claim
from .cells import cell_scores, disturbance_order, law_order
from .claims import FAILS, NOT_TESTED, SURVIVES, ClaimResult, evaluate_claim, evaluate_claims
from .comparison import (
                         BOOTSTRAP_SEED,
                         HOLDS,
                         LOG_FLOOR,
                         N_RESAMPLES,
                         REVERSED,
                         TOO_FEW,
                         UNDECIDED,
                         Comparison,
                         paired_comparison,
                         paired_scores,
)
from .sensitivity import EXCLUDED_FEATURES, SENSITIVITY_METRICS, features, noise_threshold, sensitivity_ranking
from .summary import METRICS, summary_table

__all__ = ["METRICS", "SENSITIVITY_METRICS", "EXCLUDED_FEATURES", "LOG_FLOOR", "N_RESAMPLES",
           "BOOTSTRAP_SEED", "HOLDS", "REVERSED", "UNDECIDED", "TOO_FEW", "SURVIVES", "FAILS",
           "NOT_TESTED", "Claim", "Comparison", "ClaimResult", "CLAIMS", "summary_table",
           "paired_scores", "paired_comparison", "evaluate_claim", "evaluate_claims", "features",
           "sensitivity_ranking", "noise_threshold", "law_order", "disturbance_order", "cell_scores"]
