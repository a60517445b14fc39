"""One run's record of a sweep and the sweep's results file (``DIR/results.json``).

A record has the contract's fields ``{sample, law, disturbance, params, E_tau, L2_deg, L2_sq_deg,
final_error_deg, failed, failure, worker, wall_s}``:

- ``params``: the perturbed plant parameters of the sample (name -> number or one per joint);
- ``final_error_deg``: target − final position per joint (°, model order);
- ``failed`` / ``failure``: whether the run failed and why, ``""`` if it did not; ``failure`` joins
  one reason per kind with ``"; "``, each starting with its kind (:data:`FAILURE_KINDS`):
  ``target: ...`` (a joint ended more than :data:`TARGET_TOLERANCE_DEG` off its target),
  ``torque_limit: ...`` (an active joint's applied torque reached its limit),
  ``fault: ...`` (the controller or plant faulted; the run ended early and its scores are ``None``).
"""
from __future__ import annotations

from typing import Any, Mapping

__all__ = ["RUN_FIELDS", "FAILURE_KINDS", "TARGET", "TORQUE_LIMIT", "FAULT", "TARGET_TOLERANCE_DEG",
           "run_key", "failure_kinds"]

RUN_FIELDS = ("sample", "law", "disturbance", "params", "E_tau", "L2_deg", "L2_sq_deg", "final_error_deg",
              "failed", "failure", "worker", "wall_s")
TARGET, TORQUE_LIMIT, FAULT = "target", "torque_limit", "fault"
FAILURE_KINDS = (TARGET, TORQUE_LIMIT, FAULT)
#: A run misses its target when a joint ends further than this from it (°).
TARGET_TOLERANCE_DEG = 0.5


def run_key(record: Mapping[str, Any]) -> tuple[int, str, str]:
    """``(sample, law, disturbance)``: what identifies a run within a sweep."""
    return int(record["sample"]), str(record["law"]), str(record["disturbance"])


def failure_kinds(record: Mapping[str, Any]) -> list[str]:
    """The kinds (:data:`FAILURE_KINDS`) of the reasons in ``record["failure"]``."""
    text = str(record.get("failure") or "")
    return [part.split(":", 1)[0].strip() for part in text.split(";") if part.strip()]
