"""One APA experiment with every node as its own process (``study --realtime``; lockstep for tests).

The way the rig is used with hardware: ``recorder``, ``plant_sim``, ``disturbance`` and
``controller`` are started as separate processes (console scripts, shipped params files), in that
order, each once the previous one is visible to a small monitor node in this process; the run
ends when the controller reports phase 3 (done), then every process gets SIGINT, the recorder last
(it drains its queue and closes the bag).

``mode="realtime"``: the plant steps on the wall clock; such runs are not reproducible (their
timing follows the machine's load). ``mode="lockstep"``: the plant steps on each answer; the
controller starts only once the plant reports (on ``/diagnostics``) that it has seen the
disturbance node's stamped answer, so it waits for the disturbance of every step from step 0 on,
and the run is bit for bit the ROS-free experiment, however loaded the machine.

No wall-clock timeout judges the nodes: the harness waits as long as every process lives and the
plant's time advances (``stall_timeout``: wall seconds without progress of the plant's stamps
while it should be running, a hang detector, not a speed limit).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, TypedDict

import rclpy.executors
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8

from ..contract import (
    COMPUTED_TORQUE,
    CONTROLLER_NODE,
    DIAGNOSTICS,
    DISTURBANCE_NODE,
    EXECUTABLES,
    JOINT_STATES,
    LOCKSTEP,
    PHASE,
    PLANT_MODES,
    PLANT_NODE,
    REALTIME,
    RECORDER_NODE,
    Phase,
)
from ..network import localhost_only
from ..nodes.common import LATCHED_QOS, LATEST_QOS, RELIABLE_QOS, ns_from_stamp
from ..nodes.plant import STAMPED_DISTURBANCE_KEY
from .config import NODE_FILES, config_dir, rig_params_arguments

__all__ = ["executable", "stop_process", "NodeProcesses", "run_in_processes"]


def executable(name: str) -> str:
    """Path of the console script ``name`` installed beside this Python."""
    path = Path(sys.executable).parent / name
    if not path.exists():
        raise FileNotFoundError(f"console script {name} is not installed next to {sys.executable}")
    return str(path)


def stop_process(process: subprocess.Popen, timeout: float = 20.0) -> int:
    """Stop a node process as Ctrl-C would (SIGINT: it shuts down cleanly), kill it if it has not
    exited after ``timeout`` s; returns its exit code."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    try:
        process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
    return process.returncode


class NodeProcesses:
    """Node executables started as processes on one ROS domain, stopped together.

    ``with NodeProcesses(domain_id, logs=DIR) as nodes: nodes.start("plant_sim", "-p", "mode:=realtime")``
    — each process's output goes to ``DIR/<name>.log`` (or nowhere without ``logs``); on exit every
    process still running gets SIGINT in the reverse order of starting, and the log files are closed.
    """

    def __init__(self, domain_id: int, *, logs: Path | None = None, stop_timeout: float = 20.0) -> None:
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
        localhost_only(self.env)
        self.logs = Path(logs) if logs is not None else None
        self.stop_timeout = stop_timeout
        self.processes: dict[str, subprocess.Popen] = {}
        self._files: list[IO[str]] = []
        self.exit_codes: dict[str, int] = {}

    def start(self, name: str, *ros_args: str) -> subprocess.Popen:
        """Start console script ``name`` with ``--ros-args ros_args``."""
        output: IO[str] | int = subprocess.DEVNULL
        if self.logs is not None:
            self.logs.mkdir(parents=True, exist_ok=True)
            output = open(self.logs / f"{name}.log", "w")
            self._files.append(output)
        process = subprocess.Popen([executable(name), "--ros-args", *ros_args], env=self.env,
                                   stdout=output, stderr=subprocess.STDOUT)
        self.processes[name] = process
        return process

    def check_alive(self, what: str) -> None:
        """``RuntimeError`` naming the process that exited while waiting for ``what``."""
        for name, process in self.processes.items():
            if process.poll() is not None:
                where = f"; see {self.logs / (name + '.log')}" if self.logs is not None else ""
                raise RuntimeError(f"{name} exited with {process.returncode} while waiting for {what}{where}")

    def stop(self, order: Sequence[str] | None = None) -> dict[str, int]:
        """Stop every process (``order`` first, then the rest newest first); returns the exit codes."""
        names = list(order or []) + [n for n in reversed(list(self.processes)) if n not in (order or [])]
        for name in names:
            if name in self.processes and name not in self.exit_codes:
                self.exit_codes[name] = stop_process(self.processes[name], self.stop_timeout)
        for file in self._files:
            file.close()
        self._files.clear()
        return dict(self.exit_codes)

    def __enter__(self) -> NodeProcesses:
        return self

    def __exit__(self, *exc_info) -> None:
        self.stop()


class _Progress(TypedDict):
    stamp: int | None  # the plant stamp last seen
    since: float  # when it was first seen (time.monotonic())


class _Monitor(Node):
    def __init__(self, context: Context) -> None:
        super().__init__("uarm_study_monitor", context=context)
        self.phases: list[int] = []
        self.states = 0
        self.last_stamp: int | None = None
        self.plant_health: dict[str, str] = {}
        self.create_subscription(UInt8, PHASE, self._on_phase, LATCHED_QOS)
        self.create_subscription(JointState, JOINT_STATES, self._on_state, LATEST_QOS)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics, RELIABLE_QOS)

    def _on_phase(self, msg: UInt8) -> None:
        self.phases.append(msg.data)

    def _on_state(self, msg: JointState) -> None:
        self.states += 1
        self.last_stamp = ns_from_stamp(msg.header.stamp)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == PLANT_NODE:
                self.plant_health = {value.key: value.value for value in status.values}


def run_in_processes(law: str, disturbance: str, design_file: Path | str, bag: Path, *, domain_id: int,
                     storage: str = "sqlite3", config: Path | None = None, mode: str = REALTIME,
                     stall_timeout: float = 120.0, on_progress: Callable[[float], None] | None = None,
                     rig: str = "default") -> dict:
    """Run one experiment with separate processes; returns a summary record.

    ``config`` is the folder of the params files (default: the shipped ``config/``); ``rig`` the
    plant's (:func:`~uarm_control.harness.config.rig_params_arguments`); ``mode`` the plant's.
    Raises ``RuntimeError`` when a process dies, the controller faults, or nothing advances for
    ``stall_timeout`` wall seconds.
    """
    if mode not in PLANT_MODES:
        raise ValueError(f"mode must be one of {PLANT_MODES}, got {mode!r}")
    config = Path(config) if config is not None else config_dir()
    logs = bag.parent / f"{bag.name}.logs"
    nodes = NodeProcesses(domain_id, logs=logs)
    localhost_only()
    context = Context()
    context.init(domain_id=domain_id)
    monitor = _Monitor(context)
    # the monitor needs no speed; rclpy's plain executor (seen here: with the EventsExecutor the
    # monitor of a loaded machine now and then missed the controller's latched phase messages)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(monitor)
    progress: _Progress = {"stamp": None, "since": time.monotonic()}

    def wait(what: str, predicate: Callable[[], bool]) -> None:
        while not predicate():
            nodes.check_alive(what)
            if monitor.last_stamp != progress["stamp"]:
                progress["stamp"], progress["since"] = monitor.last_stamp, time.monotonic()
            elif time.monotonic() - progress["since"] > stall_timeout:
                raise RuntimeError(f"nothing advanced for {stall_timeout:g} s waiting for {what}; logs in {logs}")
            executor.spin_once(timeout_sec=0.05)

    def params_file(node: str) -> list[str]:
        return ["--params-file", str(config / NODE_FILES[node])]

    wall0 = time.monotonic()
    lockstep = mode == LOCKSTEP
    try:
        nodes.start(EXECUTABLES[RECORDER_NODE], "-p", f"output:={bag}", "-p", f"storage:={storage}",
                    "-p", f"controller:={law}", "-p", f"disturbance:={disturbance}")
        wait("the recorder", lambda: RECORDER_NODE in monitor.get_node_names())
        nodes.start(EXECUTABLES[PLANT_NODE], *rig_params_arguments(rig, config), "-p", f"mode:={mode}")
        wait("the plant and the recorder's subscription",
             lambda: monitor.states > (0 if lockstep else 10) and monitor.count_subscribers(JOINT_STATES) >= 2)
        # lockstep: the next state answered ahead, so the plant waits a round trip for the controller only
        disturbance_args = ["-p", "answer_ahead:=true"] if lockstep else ["-p", "time_origin:=experiment"]
        nodes.start(EXECUTABLES[DISTURBANCE_NODE], *params_file(DISTURBANCE_NODE), "-p", f"profile:={disturbance}",
                    *disturbance_args)
        if lockstep:  # the plant must wait for the disturbance of step 0 already
            wait("the plant to see the disturbance node's answer",
                 lambda: monitor.plant_health.get(STAMPED_DISTURBANCE_KEY) == "True")
        else:
            wait("the disturbance node", lambda: DISTURBANCE_NODE in monitor.get_node_names())
        # the controller starts the experiment once its listeners are there: the recorder, and in
        # realtime the disturbance node (which times the disturbance from the first reference)
        controller_args = [*params_file(CONTROLLER_NODE), "-p", f"law:={law}",
                           "-p", f"start_after_subscribers:={1 if lockstep else 2}"]
        if lockstep:  # stop answering at T_f: the plant's last state is exactly t = T_f
            controller_args += ["-p", "hold_after_done:=false"]
        if law != COMPUTED_TORQUE:
            controller_args += ["-p", f"design_file:={design_file}"]
        nodes.start(EXECUTABLES[CONTROLLER_NODE], *controller_args)
        wait("phase 1", lambda: bool({Phase.PHASE1, Phase.PHASE2, Phase.DONE, Phase.FAULT} & set(monitor.phases)))
        start_stamp = 0 if lockstep else monitor.last_stamp

        def done() -> bool:
            if on_progress is not None and monitor.last_stamp is not None and start_stamp is not None:
                on_progress((monitor.last_stamp - start_stamp) * 1e-9)
            if Phase.FAULT in monitor.phases:
                raise RuntimeError(f"{law}/{disturbance}: the controller faulted; see {logs / 'controller.log'}")
            return Phase.DONE in monitor.phases
        wait("phase 3 (done)", done)
        if lockstep:  # the last state (t = T_f) reaches the monitor and the recorder
            settle = time.monotonic() + 0.3
            while time.monotonic() < settle:
                executor.spin_once(timeout_sec=0.05)
        # the plant wait ended on states seen: last_stamp (and so a realtime start_stamp) is set
        assert monitor.last_stamp is not None and start_stamp is not None
        plant_time = (monitor.last_stamp - start_stamp) * 1e-9
    finally:
        # the recorder last: it drains its queue and closes the bag
        codes = nodes.stop([EXECUTABLES[n] for n in (CONTROLLER_NODE, DISTURBANCE_NODE, PLANT_NODE, RECORDER_NODE)])
        monitor.destroy_node()
        executor.shutdown()
        context.try_shutdown()
    bad = {name: code for name, code in codes.items() if code != 0}
    if bad:
        raise RuntimeError(f"{law}/{disturbance}: processes exited with {bad}; logs in {logs}")
    return {"mode": f"{mode}, separate processes", "plant_time_s": plant_time, "steps": None,
            "wall_time_in_processes_s": round(time.monotonic() - wall0, 3), "logs": str(logs)}
