"""One APA experiment with the plant, disturbance and controller nodes in this process (lockstep).

Used by the ``study``, the benchmarks and the tests. The nodes are the real ones (``uarm_plant``,
``uarm_disturbance``, ``uarm_controller``) spun by one executor on their own ROS context and
domain; extra nodes (a recorder, test probes) can be added. Start-up order makes the run exact:
plant and disturbance first; the controller only once the disturbance node has answered the
plant's first state (so the plant waits for the disturbance of every step, including step 0).
The controller stops answering at ``final_time`` (``hold_after_done:=false``), so the plant's
last state is exactly ``t = T_f``.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy.logging
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..contract import (
    CONTROLLER_NODE,
    DISTURBANCE_NODE,
    LOCKSTEP,
    PLANT_NODE,
    PLANT_SERVICES_NODE,
    RECORDER_NODE,
    Phase,
)
from ..experiment import ExperimentParameters
from ..network import localhost_only
from ..nodes.common import make_executor
from ..nodes.controller import ControllerNode
from ..nodes.disturbance import DisturbanceNode
from ..nodes.plant import PlantNode
from ..nodes.recorder import RecorderNode

__all__ = ["RunSpec", "RunOutcome", "run_experiment", "RecorderFactory", "recorder_factory", "overrides"]

#: Wall-clock re-publish period of the waiting plant state in these runs (s): short, so a
#: start-up race costs little.
REPUBLISH_PERIOD = 0.02


@dataclass
class RunSpec:
    """What to run: the nodes' parameters (law and disturbance profile included) and a time limit."""

    parameters: ExperimentParameters = field(default_factory=ExperimentParameters)
    stall_timeout: float = 120.0
    """Hang detector (wall s): the run fails when the plant's time has not advanced for this long.
    Not a speed limit: a live lockstep run advances a period per answer, however slow the machine."""
    namespace: str = "/"
    """The rig's namespace (``/rig2``): every node of the run is started in it, as by ``-r __ns:=``."""

    @property
    def label(self) -> str:
        """``law/profile``, for messages."""
        return f"{self.parameters.controller.get('law', '?')}/{self.parameters.disturbance.get('profile', '?')}"


@dataclass
class RunOutcome:
    """What happened (the recorded data is whatever the extra nodes kept)."""

    spec: RunSpec
    final_phase: int
    plant_time: float
    steps: int
    wall_time: float
    final_positions: list[float]
    fault_reason: str = ""


class _StallDetector:
    """True once a value (a counter, what is still missing) has not changed for ``limit`` wall seconds."""

    def __init__(self, limit: float) -> None:
        self.limit = float(limit)
        self._value: object = None
        self._since = time.monotonic()

    def stalled(self, value: object) -> bool:
        now = time.monotonic()
        if value != self._value:
            self._value, self._since = value, now
            return False
        return now - self._since > self.limit


def overrides(values: dict[str, Any]) -> list[Parameter]:
    """ROS parameter overrides of a ``{name: value}`` mapping."""
    return [Parameter(name, value=value) for name, value in values.items()]


def namespace_arguments(namespace: str) -> list[str] | None:
    """The node arguments that put a node in ``namespace`` (``None`` for the root namespace)."""
    return None if namespace.rstrip("/") == "" else ["--ros-args", "-r", f"__ns:={namespace}"]


class RecorderFactory:
    """An ``extra_nodes`` factory: a recorder writing ``topics`` (default: every contract topic) to
    ``bag`` (``None``: kept in memory; ``keep_in_memory``: a copy kept beside the bag), labelled (with
    ``design_file``, the run's design file in ``custom_data``, which ``calibrate --bags`` reads).
    :attr:`node` is the recorder it made: its :meth:`~uarm_control.nodes.recorder.RecorderNode.close`
    returns the summary, with the recording itself when kept in memory."""

    def __init__(self, bag: Path | str | None, *, storage: str = "sqlite3", controller: str = "",
                 disturbance: str = "", design_file: str = "", keep_in_memory: bool = False,
                 topics: Sequence[str] = (), namespace: str = "/") -> None:
        values: dict[str, Any] = {"output": str(bag) if bag is not None else "<in memory>", "storage": storage,
                                  "controller": controller, "disturbance": disturbance}
        if topics:
            values["topics"] = list(topics)
        if design_file:
            values["metadata"] = [f"design_file={Path(design_file).resolve()}"]
        self.values = values
        self.in_memory = bag is None
        self.keep_in_memory = keep_in_memory
        self.namespace = namespace
        self.node: RecorderNode | None = None

    def __call__(self, context: Context) -> Node:
        self.node = RecorderNode(context=context, parameter_overrides=overrides(self.values),
                                 cli_args=namespace_arguments(self.namespace),
                                 in_memory=self.in_memory, keep_in_memory=self.keep_in_memory)
        return self.node


#: The factory's name as a function (the harnesses' and tests' spelling).
recorder_factory = RecorderFactory


#: Spinning after a run for extra nodes that cannot say what they received (test probes), wall s.
SETTLE_OTHERS = 0.2
#: One spin of the wait for the recorders (s): how often their condition is looked at.
SETTLE_SPIN = 0.01


def _settle(executor: Any, core: Sequence[Node], extra: Sequence[Node], stall_timeout: float) -> None:
    """Let the extra nodes take what is still on its way to them: the last state, command,
    disturbance answer, reference and phase.

    A recorder (it says ``latest``, the :func:`~uarm_control.recording.cdr.message_mark` of the last
    message it took per topic) is settled when, on every topic it records, it has taken the last
    message the plant, disturbance and controller published (their ``last_marks``): a condition on
    what arrived, not on how long it took (delivery within one process is not immediate: a fixed
    15-ms wait lost the final phase of a run beside a parallel one). Nodes that cannot say what
    they received get :data:`SETTLE_OTHERS` s of spinning. Raises ``RuntimeError`` when what is
    missing has not changed for ``stall_timeout`` s (the hang detector; not the recorder's message
    count, which the plant's re-published last state keeps moving).
    """
    recorders = [node for node in extra if hasattr(node, "latest") and hasattr(node, "recorded")]
    if len(recorders) < len(extra):
        deadline = time.monotonic() + SETTLE_OTHERS
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)

    def missing() -> list[str]:
        sent: dict[str, int] = {}  # read anew each time: a node may still be taking its last input
        for node in core:
            sent.update(getattr(node, "last_marks", {}))
        out: set[str] = set()
        for node in recorders:
            latest = node.latest
            out.update(topic for topic, mark in sent.items() if topic in node.recorded and latest.get(topic) != mark)
        return sorted(out)

    stall = _StallDetector(stall_timeout)
    lacking = missing()
    while lacking:
        if stall.stalled(lacking):
            raise RuntimeError(f"the recorder never received the last message on {', '.join(lacking)} "
                               f"({stall_timeout:g} s without progress)")
        executor.spin_once(timeout_sec=SETTLE_SPIN)
        lacking = missing()


def run_experiment(spec: RunSpec, *, domain_id: int,
                   extra_nodes: Sequence[Callable[[Context], Node]] = (),
                   on_progress: Callable[[float], None] | None = None, quiet: bool = False,
                   raise_on_fault: bool = True) -> RunOutcome:
    """Run one lockstep APA experiment to its end and return the outcome.

    ``extra_nodes`` are factories called with the run's context before the controller starts
    (e.g. :func:`recorder_factory`), so they see every message. ``on_progress(plant_time)`` is
    called now and then. ``quiet`` keeps the nodes' informational log lines out of the terminal
    (warnings and errors still show). Raises ``RuntimeError`` on a timeout, and on a fault unless
    ``raise_on_fault`` is false (then the outcome's ``final_phase`` is ``Phase.FAULT`` and
    ``fault_reason`` says why). No wall-clock limit applies to the run as a whole: only a hang
    (no plant-time progress for ``spec.stall_timeout``) ends it early.
    """
    if quiet:
        for name in (PLANT_NODE, PLANT_SERVICES_NODE, CONTROLLER_NODE, DISTURBANCE_NODE, RECORDER_NODE):
            rclpy.logging.set_logger_level(name, rclpy.logging.LoggingSeverity.WARN)
    localhost_only()
    context = Context()
    context.init(domain_id=domain_id)
    nodes: list[Node] = []
    executor = make_executor(context)
    p = spec.parameters
    args = namespace_arguments(spec.namespace)
    try:
        plant_parameters = {**p.plant, "mode": LOCKSTEP,
                            "republish_period": min(REPUBLISH_PERIOD, float(p.plant.get("republish_period", 0.02)))}
        plant = PlantNode(context=context, parameter_overrides=overrides(plant_parameters), cli_args=args)
        # answered ahead (lockstep): the plant waits for the controller only
        disturbance = DisturbanceNode(context=context, parameter_overrides=overrides(
            {"answer_ahead": True, **p.disturbance}), cli_args=args)
        nodes += [plant, disturbance]
        extras = [factory(context) for factory in extra_nodes]
        nodes += extras
        for node in nodes:
            executor.add_node(node)
        wall0 = time.monotonic()
        stall = _StallDetector(spec.stall_timeout)
        while not plant.rules.stamped_disturbance_seen:  # the disturbance node answered state 0
            if stall.stalled(plant.rules.steps_taken):
                raise RuntimeError(f"the disturbance node never answered the plant ({spec.stall_timeout:g} s)")
            executor.spin_once(timeout_sec=0.02)
        controller = ControllerNode(context=context, parameter_overrides=overrides(
            {**p.controller, "hold_after_done": False}), cli_args=args)
        nodes.append(controller)
        executor.add_node(controller)
        while not controller.finished.done():
            if stall.stalled(plant.rules.steps_taken):
                raise RuntimeError(f"run {spec.label} hung at plant time {plant.sim.time:.3f} s: no progress "
                                   f"for {spec.stall_timeout:g} s")
            executor.spin_until_future_complete(controller.finished, timeout_sec=0.25)
            if on_progress is not None:
                on_progress(plant.sim.time)
        _settle(executor, [plant, disturbance, controller], extras, spec.stall_timeout)
        outcome = RunOutcome(spec, int(controller.program.phase), plant.sim.time, plant.steps_taken,
                             time.monotonic() - wall0, plant.sim.q.tolist(), controller.program.fault_reason)
        if outcome.final_phase == Phase.FAULT and raise_on_fault:
            raise RuntimeError(f"run {spec.label} faulted: {outcome.fault_reason}")
        return outcome
    finally:
        for node in reversed(nodes):
            node.destroy_node()
        executor.shutdown()
        context.try_shutdown()
