"""One run of a sweep: a perturbed rig × law × disturbance, through the nodes in lockstep exactly as
the study runs them (plant, disturbance, controller and recorder nodes in one process on a ROS
domain of its own), recorded to a bag, scored from it, and judged.

Nothing here knows about Dask: :func:`run_sweep_task` is a plain function of picklable inputs
(``execution`` submits it as one task per run). Runs of one process take turns (a lock): each
owns its process's CPU and its ROS context while it runs.
"""
from __future__ import annotations

import hashlib
import shutil
import tempfile
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import seed000
from ..atomic import atomic_write_text
from ..contract import COMPUTED_TORQUE, Phase
from ..experiment import ExperimentParameters
from ..harness.domain import private_domain
from ..harness.inprocess import RunSpec, recorder_factory, run_experiment
from ..scoring import load_run, score_run
from ..scoring.bagdata import BagError, experiment_window
from .records import FAULT, TARGET, TARGET_TOLERANCE_DEG, TORQUE_LIMIT

__all__ = ["SweepRun", "run_sweep_task", "design_path", "judge"]

#: One run at a time per process (a Dask worker with several threads still runs them in turn).
_RUN_LOCK = threading.Lock()
#: Hang detector of one run (wall s without plant-time progress); not a speed limit.
RUN_STALL_TIMEOUT = 120.0


@dataclass(frozen=True)
class SweepRun:
    """What one run needs (picklable; built on the client, run on any worker)."""

    sample: int
    law: str
    disturbance: str
    params: Mapping[str, Any]
    """The sample's perturbed parameters (the record's ``params``)."""
    plant: Mapping[str, Any]
    """Every plant parameter of the true rig (the nominal rig with :attr:`params`)."""
    controller: Mapping[str, Any]
    """The controller node's parameters (``law`` set; ``design_file`` is filled in by the worker)."""
    disturbance_node: Mapping[str, Any]
    """The disturbance node's parameters (``profile`` set)."""
    bag: str = ""
    """Where to keep the bag; ``""``: a temporary bag, deleted once scored."""
    stall_timeout: float = RUN_STALL_TIMEOUT

    @property
    def label(self) -> str:
        return f"sample {self.sample} {self.law}/{self.disturbance}"


def design_path(design_text: str) -> Path:
    """The design file of ``design_text`` on this machine (written once per content, atomically):
    the client ships the design's text, so workers on other machines need no shared folder."""
    digest = hashlib.sha256(design_text.encode()).hexdigest()[:16]
    path = Path(tempfile.gettempdir()) / "uarm_control_designs" / f"design_{digest}.json"
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, design_text, fsync=False)
    return path


def judge(final_error_deg: list[float], effort: np.ndarray | None, torque_limit: list[float],
          active: list[bool], fault_reason: str) -> list[str]:
    """The run's failure reasons (``records``' kinds): a joint ending more than its
    :data:`TARGET_TOLERANCE_DEG` off its target; an active joint's applied torque reaching its
    limit (``effort`` is saturated at the limit by the amplifier, so reaching it is hitting it);
    a fault."""
    reasons = []
    if fault_reason:
        reasons.append(f"{FAULT}: {fault_reason}")
    missed = [(j, e) for j, e in enumerate(final_error_deg) if not abs(e) <= TARGET_TOLERANCE_DEG[j]]
    if missed:
        reasons.append(f"{TARGET}: " + ", ".join(f"joint {j + 1} off by {e:+.3f} deg" for j, e in missed))
    if effort is not None and effort.size:
        limit = np.asarray(torque_limit, dtype=float)
        at_limit = (np.abs(effort) >= limit * (1.0 - 1e-9)) & np.asarray(active, dtype=bool)
        hit = np.flatnonzero(at_limit.any(axis=0))
        if hit.size:
            reasons.append(f"{TORQUE_LIMIT}: " + ", ".join(
                f"joint {j + 1} in {int(at_limit[:, j].sum())} samples" for j in hit))
    return reasons


#: The scores of a run that faulted: it ended early, its integrals are over another duration.
_NO_SCORES = {"E_tau": None, "L2_deg": None, "L2_sq_deg": None}


def _score(bag: Path, faulted: bool) -> tuple[dict[str, float | None], np.ndarray | None, np.ndarray | None]:
    """Scores (:data:`_NO_SCORES` for a faulted run), the window's efforts and last position."""
    try:
        data = experiment_window(load_run(bag, need_phase=not faulted))
    except BagError:
        if not faulted:
            raise
        return dict(_NO_SCORES), None, None
    if faulted:
        return dict(_NO_SCORES), data.effort, data.position[-1]
    score = score_run(data)
    return {"E_tau": score.E_tau, "L2_deg": score.L2_deg, "L2_sq_deg": score.L2_sq_deg}, data.effort, data.position[-1]


def run_sweep_task(run: SweepRun, design_text: str = "") -> dict[str, Any]:
    """Run, record, score and judge one run; returns its record (all fields but ``worker``).

    ``design_text`` is the design file's content (``""`` for ``ct``, which needs none).

    Raises
    ------
    RuntimeError
        The run timed out or could not start (not a finding about the controller: the
        sweep does not keep it, so running the sweep again retries it).
    """
    with _RUN_LOCK:
        t0 = time.perf_counter()
        controller = dict(run.controller)
        if run.law != COMPUTED_TORQUE:
            if not design_text:
                raise ValueError(f"{run.label}: law {run.law!r} needs the design file's text")
            controller["design_file"] = str(design_path(design_text))
        temporary = None
        if run.bag:
            bag = Path(run.bag)
            if bag.exists():  # a bag of a run killed before its record was kept
                shutil.rmtree(bag)
            bag.parent.mkdir(parents=True, exist_ok=True)
        else:
            temporary = Path(tempfile.mkdtemp(prefix="uarm_sweep_"))
            bag = temporary / "bag"
        try:
            parameters = ExperimentParameters(plant=dict(run.plant), controller=controller,
                                              disturbance=dict(run.disturbance_node))
            recorder = recorder_factory(bag, controller=run.law, disturbance=run.disturbance,
                                        design_file=controller.get("design_file", ""))
            with private_domain() as domain:
                outcome = run_experiment(RunSpec(parameters, stall_timeout=run.stall_timeout), domain_id=domain,
                                         extra_nodes=[recorder], quiet=True, raise_on_fault=False)
            faulted = outcome.final_phase == Phase.FAULT
            fault_reason = (outcome.fault_reason or "fault") if faulted else ""
            scores, effort, last_position = _score(bag, faulted)
            if last_position is None:
                last_position = np.asarray(outcome.final_positions, dtype=float)
            targets = [float(t) for t in controller["targets_deg"]]
            final_error = seed000.final_error_deg(targets, last_position)
            active = [c == "A" for c in str(run.plant["configuration"]).upper()]
            reasons = judge(final_error, effort, list(run.plant["torque_limit"]), active, fault_reason)
        finally:
            if temporary is not None:
                shutil.rmtree(temporary, ignore_errors=True)
        return {"sample": run.sample, "law": run.law, "disturbance": run.disturbance, "params": dict(run.params),
                **scores, "final_error_deg": final_error, "failed": bool(reasons), "failure": "; ".join(reasons),
                "worker": "", "wall_s": round(time.perf_counter() - t0, 3), "domain": domain}
