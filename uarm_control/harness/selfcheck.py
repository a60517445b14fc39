"""The direct path and its self-check: many runs by the ROS-free experiment, a seeded sample of them
again through the nodes in lockstep, which must agree bit for bit.

``sweep`` and ``calibrate`` run the ROS-free experiment (:func:`uarm_control.experiment.run_loop`)
by default (``--through direct``). The loop is the nodes' own program without the messaging, and
its states equal a lockstep run's to the bit (``test/test_nodes_experiment.py``); the self-check
keeps that true of the runs a campaign actually makes: :func:`checked_keys` picks, from the
campaign's seed alone, one run in ``every`` (and at least one per law), :func:`through_nodes` runs
it through the plant, disturbance, controller and recorder nodes on a ROS domain of its own and
reads what the recorder kept (in memory, read as a bag is read), and :func:`differences` lists every
array that is not the same to the bit. A
difference raises :class:`SelfCheckError`: the campaign stops (a direct path that disagrees with
the nodes is a defect, not a finding about a controller).
"""
from __future__ import annotations

import hashlib
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from ..contract import DISTURBANCE, JOINT_STATES, PHASE, REFERENCE, Phase
from ..experiment import ExperimentParameters, ExperimentRun, SelfCheckError
from ..recording.memory import MemoryBag
from ..scoring.bagdata import RunData, experiment_window, load_run
from .domain import private_domain

if TYPE_CHECKING:
    from .inprocess import RunOutcome

__all__ = ["DIRECT", "NODES", "THROUGH", "CHECK_EVERY", "SelfCheckError", "NodesRun", "checked_keys",
           "through_nodes", "differences", "check_agreement"]

#: ``--through``: the ROS-free experiment (with the self-check), or every run through the nodes.
DIRECT, NODES = "direct", "nodes"
THROUGH = (DIRECT, NODES)
K = TypeVar("K", bound=Hashable)
#: Default share of the direct runs re-run through the nodes: one in this many.
CHECK_EVERY = 20


def _uniform(seed: int, key: Hashable) -> float:
    """A number in [0, 1) from ``(seed, key)`` alone (the same on every machine and Python)."""
    digest = hashlib.sha256(repr((int(seed), key)).encode()).digest()
    return int.from_bytes(digest[:8], "big") / 2.0 ** 64


def checked_keys(keys: Sequence[K], every: int, seed: int, law: Callable[[K], str]) -> set[K]:
    """The keys whose run is re-run through the nodes: each with probability ``1/every`` (drawn from
    ``seed`` and the key alone, so a resumed campaign checks the same runs), and for each law the key
    of smallest draw, so every law is checked at least once. ``every`` = 1 checks all."""
    if every < 1:
        raise ValueError(f"the self-check needs every >= 1 (1 checks every run), got {every}")
    draws = {key: _uniform(seed, key) for key in keys}
    chosen = {key for key, u in draws.items() if u < 1.0 / every}
    first: dict[str, K] = {}
    for key, u in draws.items():
        name = law(key)
        if name not in first or u < draws[first[name]]:
            first[name] = key
    return chosen | set(first.values())


@dataclass
class NodesRun:
    """A run through the nodes: what the harness saw and the bag's samples (``None`` when the bag
    holds no experiment window, e.g. a fault before the first reference)."""

    outcome: RunOutcome
    data: RunData | None
    domain: int
    """The ROS domain the run had to itself."""

    @property
    def faulted(self) -> bool:
        return self.outcome.final_phase == Phase.FAULT


#: What a run through the nodes without a bag to keep records: what :func:`differences` compares
#: (states, references, disturbance answers) and the phase that marks the experiment's window. A bag
#: kept (``--bags``) has every contract topic.
COMPARED_TOPICS = (JOINT_STATES, REFERENCE, DISTURBANCE, PHASE)


def through_nodes(parameters: ExperimentParameters, *, controller: str = "", disturbance: str = "",
                  bag: Path | str | None = None, stall_timeout: float = 120.0) -> NodesRun:
    """Run ``parameters`` through the nodes in lockstep on a private domain, recorded to ``bag``
    (default: :data:`COMPARED_TOPICS` kept in memory by the recorder node, as a bag holds them: no
    file; with a bag, every topic and a copy kept beside it) and read back from memory (the
    recording's labels: ``controller``, ``disturbance``)."""
    from .inprocess import RunSpec, recorder_factory, run_experiment  # rclpy: only when a run goes through the nodes
    recorder = recorder_factory(bag, controller=controller, disturbance=disturbance,
                                design_file=str(parameters.controller.get("design_file", "")), keep_in_memory=True,
                                topics=() if bag is not None else COMPARED_TOPICS)
    with private_domain() as domain:
        outcome = run_experiment(RunSpec(parameters, stall_timeout=stall_timeout), domain_id=domain,
                                 extra_nodes=[recorder], quiet=True, raise_on_fault=False)
    assert recorder.node is not None  # run_experiment made it
    summary = recorder.node.close()  # closed already with the run's nodes: the same summary
    source = _memory(summary.memory)
    faulted = outcome.final_phase == Phase.FAULT
    try:
        data: RunData | None = experiment_window(load_run(source, need_phase=not faulted))
    except ValueError:
        if not faulted:
            raise
        data = None
    return NodesRun(outcome, data, domain)


def _memory(bag: MemoryBag | None) -> MemoryBag:
    assert bag is not None  # a recorder made with in_memory keeps its recording
    return bag


def _same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=True))


def differences(direct: RunData, nodes: RunData) -> list[str]:
    """What differs between the experiment windows of a direct run and of its bag: the grid, the
    positions, velocities, efforts, references and (where the bag recorded them) the disturbance
    answers, each to the bit (NaN equal to NaN); ``[]`` if nothing does."""
    out = []
    if list(direct.joint_names) != list(nodes.joint_names):
        out.append(f"joint names {direct.joint_names} vs {nodes.joint_names}")
    if not _same(direct.stamps_ns, nodes.stamps_ns):
        out.append(f"time grid: {direct.stamps_ns.size} samples vs {nodes.stamps_ns.size}")
        return out
    for name in ("position", "velocity", "effort", "reference"):
        a, b = getattr(direct, name), getattr(nodes, name)
        if not _same(a, b):
            first = _first_difference(a, b)
            out.append(f"{name} differs" + (f" first at t = {direct.time_s[first]:.3f} s" if first is not None else ""))
    if nodes.disturbance_torque is not None:
        recorded = ~np.isnan(nodes.disturbance_torque).all(axis=1)
        if direct.disturbance_torque is None or not _same(direct.disturbance_torque[recorded],
                                                          nodes.disturbance_torque[recorded]):
            out.append("disturbance answers differ")
    return out


def _first_difference(a: np.ndarray | None, b: np.ndarray | None) -> int | None:
    if a is None or b is None or a.shape != b.shape:
        return None
    rows = np.flatnonzero(~((a == b) | (np.isnan(a) & np.isnan(b))).all(axis=tuple(range(1, a.ndim))))
    return int(rows[0]) if rows.size else None


def check_agreement(label: str, direct: ExperimentRun, nodes: NodesRun) -> None:
    """Raise :class:`SelfCheckError` unless the run ``label`` through the nodes is its direct run:
    both faulted (for the same reason), or neither and their windows equal to the bit."""
    if direct.faulted or nodes.faulted:
        if direct.faulted != nodes.faulted or direct.fault_reason != nodes.outcome.fault_reason:
            raise SelfCheckError(f"{label}: the direct run {_fault(direct.faulted, direct.fault_reason)}, through "
                                 f"the nodes it {_fault(nodes.faulted, nodes.outcome.fault_reason)}")
        return
    assert nodes.data is not None  # a run that did not fault has its window
    found = differences(experiment_window(direct.run_data()), nodes.data)
    if found:
        raise SelfCheckError(f"{label}: the direct run and the same run through the nodes differ ({'; '.join(found)}); "
                             "the ROS-free loop no longer computes what the nodes compute: run with --through nodes "
                             "and report it")


def _fault(faulted: bool, reason: str) -> str:
    return f"faulted ({reason or 'no reason given'})" if faulted else "did not fault"
