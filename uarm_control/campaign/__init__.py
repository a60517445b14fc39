"""The Monte-Carlo robustness campaign (``sweep``): every law on perturbed rigs, in parallel on
Dask distributed, and its report.

perturbation  the seeded distribution of the true rig around the calibrated one (sample i of seed s)
records       one run's record (the contract's fields), failure kinds, the results file (resumable)
task          one run: a perturbed rig x law x disturbance through the nodes in lockstep, scored
execution     the Dask side: cluster or scheduler, one task per run, progress, results as they arrive
statistics    one module a question: summary, paired comparisons with their verdicts, the seed's claims
              (seed000.CLAIMS), sensitivity
report        ``report.md`` and its figures
sweep         the whole campaign (what ``sweep`` runs)
"""
