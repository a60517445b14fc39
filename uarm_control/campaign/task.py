"""One run of a sweep: a perturbed rig × law × disturbance, run, scored and judged. Direct (the
default): the ROS-free experiment, scored from its arrays; through the nodes (``--through nodes``,
a checked run, or a bag to keep): the plant, disturbance, controller and recorder nodes in lockstep
in one process on a ROS domain of its own, exactly as the study runs them, scored from the bag.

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
from ..contract import COMPUTED_TORQUE
from ..experiment import ExperimentParameters, ExperimentRun, run_without_ros
from ..harness.selfcheck import DIRECT, THROUGH, NodesRun, check_agreement, through_nodes
from ..scoring import score_run
from ..scoring.bagdata import BagError, RunData, experiment_window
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
    """Where to keep the bag (the run then goes through the nodes, recorded); ``""``: no bag kept."""
    through: str = DIRECT
    """:data:`~uarm_control.harness.selfcheck.DIRECT` (the ROS-free experiment) or ``NODES``."""
    check: bool = False
    """A direct run: run it through the nodes as well; the two must agree bit for bit."""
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


@dataclass
class _Scored:
    """What the record needs of a run, by either path."""

    scores: dict[str, float | None]
    effort: np.ndarray | None
    last_position: np.ndarray
    faulted: bool
    fault_reason: str


def _scored(window: RunData | None, faulted: bool, fault_reason: str, last_position: np.ndarray) -> _Scored:
    """Scores of the experiment window (:data:`_NO_SCORES` for a faulted run), its efforts and last position."""
    if window is None:
        return _Scored(dict(_NO_SCORES), None, last_position, faulted, fault_reason)
    if faulted:
        return _Scored(dict(_NO_SCORES), window.effort, window.position[-1], faulted, fault_reason)
    score = score_run(window)
    return _Scored({"E_tau": score.E_tau, "L2_deg": score.L2_deg, "L2_sq_deg": score.L2_sq_deg}, window.effort,
                   window.position[-1], faulted, fault_reason)


def _nodes_scored(nodes: NodesRun) -> _Scored:
    return _scored(nodes.data, nodes.faulted, (nodes.outcome.fault_reason or "fault") if nodes.faulted else "",
                   np.asarray(nodes.outcome.final_positions, dtype=float))


def _direct_scored(bare: ExperimentRun, run: SweepRun) -> _Scored:
    """The direct run scored as its bag would be: :func:`experiment_window` and :func:`score_run`
    of its samples (a faulted run: its rows up to the fault)."""
    data = bare.run_data(f"<ROS-free {run.label}>", {"controller": run.law, "disturbance": run.disturbance})
    try:
        window: RunData | None = experiment_window(data)
    except BagError:
        if not bare.faulted:
            raise
        window = None
    return _scored(window, bare.faulted, (bare.fault_reason or "fault") if bare.faulted else "", bare.position[-1])


def run_sweep_task(run: SweepRun, design_text: str = "") -> dict[str, Any]:
    """Run, score and judge one run; returns its record (all fields but ``worker``).

    ``design_text`` is the design file's content (``""`` for ``ct``, which needs none). A direct
    run (``run.through``) is the ROS-free experiment; with ``run.check`` (or a bag to keep) it runs
    through the nodes as well, recorded, and the two must agree bit for bit.

    Raises
    ------
    RuntimeError
        The run timed out or could not start (not a finding about the controller: the
        sweep does not keep it, so running the sweep again retries it).
    SelfCheckError
        The direct run and the same run through the nodes differ.
    """
    if run.through not in THROUGH:
        raise ValueError(f"{run.label}: through must be one of {THROUGH}, got {run.through!r}")
    with _RUN_LOCK:
        t0 = time.perf_counter()
        controller = dict(run.controller)
        if run.law != COMPUTED_TORQUE:
            if not design_text:
                raise ValueError(f"{run.label}: law {run.law!r} needs the design file's text")
            controller["design_file"] = str(design_path(design_text))
        parameters = ExperimentParameters(plant=dict(run.plant), controller=controller,
                                          disturbance=dict(run.disturbance_node))
        bag = None
        if run.bag:
            bag = Path(run.bag)
            if bag.exists():  # a bag of a run killed before its record was kept
                shutil.rmtree(bag)
            bag.parent.mkdir(parents=True, exist_ok=True)
        direct = run.through == DIRECT
        through_the_nodes = not direct or run.check or bag is not None
        nodes = (through_nodes(parameters, controller=run.law, disturbance=run.disturbance, bag=bag,
                               stall_timeout=run.stall_timeout) if through_the_nodes else None)
        if direct:
            bare = run_without_ros(parameters, stop_on_fault=True)
            if nodes is not None:
                check_agreement(run.label, bare, nodes)
            result = _direct_scored(bare, run)
        else:
            assert nodes is not None
            result = _nodes_scored(nodes)
        targets = [float(t) for t in controller["targets_deg"]]
        final_error = seed000.final_error_deg(targets, result.last_position)
        active = [c == "A" for c in str(run.plant["configuration"]).upper()]
        reasons = judge(final_error, result.effort, list(run.plant["torque_limit"]), active, result.fault_reason)
        return {"sample": run.sample, "law": run.law, "disturbance": run.disturbance, "params": dict(run.params),
                **result.scores, "final_error_deg": final_error, "failed": bool(reasons), "failure": "; ".join(reasons),
                "worker": "", "wall_s": round(time.perf_counter() - t0, 3), "through": run.through,
                "checked": direct and nodes is not None, "domain": None if nodes is None else nodes.domain}
