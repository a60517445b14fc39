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

import hashlib
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .. import seed000
from ..atomic import atomic_write_text
from ..errors import UarmError

__all__ = ["RUN_FIELDS", "FAILURE_KINDS", "TARGET", "TORQUE_LIMIT", "FAULT", "TARGET_TOLERANCE_DEG",
           "RESULTS_FILE", "SweepMismatch", "run_key", "failure_kinds", "digest", "load_results", "save_results"]

#: The sweep's results file in its output folder.
RESULTS_FILE = "results.json"

RUN_FIELDS = ("sample", "law", "disturbance", "params", "E_tau", "L2_deg", "L2_sq_deg", "final_error_deg",
              "failed", "failure", "worker", "wall_s", "through")
TARGET, TORQUE_LIMIT, FAULT = "target", "torque_limit", "fault"
FAILURE_KINDS = (TARGET, TORQUE_LIMIT, FAULT)
#: A run misses its target when a joint ends further than this from it (°), per joint: the seed's
#: text read as targets (:data:`uarm_control.seed000.SETPOINT_TOLERANCE_DEG`, assumptions C2e).
TARGET_TOLERANCE_DEG: tuple[float, ...] = seed000.SETPOINT_TOLERANCE_DEG


def run_key(record: Mapping[str, Any]) -> tuple[int, str, str]:
    """``(sample, law, disturbance)``: what identifies a run within a sweep."""
    return int(record["sample"]), str(record["law"]), str(record["disturbance"])


def failure_kinds(record: Mapping[str, Any]) -> list[str]:
    """The kinds (:data:`FAILURE_KINDS`) of the reasons in ``record["failure"]``."""
    text = str(record.get("failure") or "")
    return [part.split(":", 1)[0].strip() for part in text.split(";") if part.strip()]


def digest(value: Any) -> str:
    """SHA-256 of ``value``'s canonical JSON (what a sweep's identity compares)."""
    return hashlib.sha256(json.dumps(value, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


class SweepMismatch(UarmError, ValueError):
    """The output folder holds another sweep's results (other seed, rig, model or nodes' settings)."""


def load_results(path: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``(sweep header, runs)`` of a results file; ``({}, [])`` if there is none.

    Raises
    ------
    ValueError
        The file is not a sweep's results file (it is left as it is).
    """
    if not path.is_file():
        return {}, []
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        header, runs = data["sweep"], data["runs"]
        for record in runs:
            run_key(record)
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as error:
        raise ValueError(f"{path} is not a sweep's results file ({type(error).__name__}: {error}); "
                         "choose another --output") from None
    return dict(header), list(runs)


def save_results(path: Path, header: Mapping[str, Any], runs: Sequence[Mapping[str, Any]],
                 order: Sequence[tuple[int, str, str]] | None = None) -> None:
    """Write the results file atomically (a reader, or a sweep killed meanwhile, sees the old file
    or the new one, never a part): ``{"sweep": header, "runs": runs}``, runs sorted by ``order``'s
    rank of their key (else by key)."""
    rank = {key: i for i, key in enumerate(order)} if order is not None else {}
    ordered = sorted(runs, key=lambda r: (rank.get(run_key(r), len(rank)), run_key(r)))
    text = json.dumps({"sweep": dict(header), "runs": ordered}, indent=1, allow_nan=False)
    atomic_write_text(path, text + "\n")
