"""Benchmarks: ``python benchmarks/bench.py [--quick] [--sections ...] [--json PATH]``.

Prints one JSON object (medians over ``--repeats`` runs, and the machine it ran on):

loop
    steps per second of the ROS-free loop alone, fused (``kernel: auto``) and the Python
    reference, on the default and the calibrated rig.
lockstep
    simulated steps per second of the APA experiment (full physics and control, μ law, τd1):
    the plant, disturbance and controller nodes in one process (with and without the recorder,
    as the study runs them), as separate processes, and the same loop with no ROS at all
    (``uarm_control.experiment``: the physical limit of this design); real-time factor at 1 kHz, the ratio
    ROS / bare, and the rclpy floor (a two-message ping-pong, the least a lockstep step costs),
    with message objects and serialized as the nodes exchange them.
realtime
    the plant stepping on the wall clock at 1 kHz and 500 Hz with the controller answering, for
    ``--realtime-seconds`` (≥ 20 s): |period − T| p50 / p99 / max and the share of missed periods.
synthesis
    wall time of each method and phase, and of each μ D-K iteration.
study
    wall time of the whole comparative study and of each run against simulated time.
bags
    recorder-core write and rosbags read throughput (messages per second), scoring time per run.

Speed targets are figures to read against (docs/performance.md), not assertions.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.context import Context
from rclpy.node import Node
from rclpy.task import Future
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt8

from uarm_control import kernels
from uarm_control.cli.design import main as design
from uarm_control.cli.study import main as study
from uarm_control.contract import (
    COMPUTED_TORQUE,
    CONTROLLER_NODE,
    DISTURBANCE_NODE,
    EXECUTABLES,
    JOINT_STATES,
    PHASE,
    PLANT_NODE,
    REALTIME,
    RECORDER_NODE,
    UARM_JOINTS,
    Phase,
)
from uarm_control.experiment import build_experiment, run_loop
from uarm_control.harness.config import NODE_FILES, config_dir, experiment_parameters
from uarm_control.harness.domain import private_domain
from uarm_control.harness.inprocess import (
    RunSpec,
    overrides,
    recorder_factory,
    run_experiment,
)
from uarm_control.harness.processes import NodeProcesses
from uarm_control.network import localhost_only
from uarm_control.nodes.common import (
    LATCHED_QOS,
    RELIABLE_QOS,
    make_executor,
)
from uarm_control.nodes.controller import ControllerNode
from uarm_control.nodes.plant import PlantNode
from uarm_control.recording import BagRecorder
from uarm_control.scoring import load_run, score_run
from uarm_control.synthesis.design_file import design_to_dict, write_design_file
from uarm_control.synthesis.pipeline import DesignOptions, design_all
from uarm_control.wire import ArrayWriter, JointStateWriter, leading_time_ns, read_float64_array, read_joint_state

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _emit import emit  # noqa: E402  (benchmarks/ is not a package)
from bench_recording import lockstep_mix  # noqa: E402  (the same message mix as the recording benchmark)

SECTIONS = ("loop", "lockstep", "realtime", "synthesis", "study", "bags")


def _median(values: list[float]) -> float:
    return float(statistics.median(values))


def _summary(values: list[float], digits: int = 1) -> dict[str, Any]:
    return {"median": round(_median(values), digits), "runs": [round(v, digits) for v in values]}


def machine() -> dict[str, Any]:
    info = {"python": platform.python_version(), "platform": platform.platform(),
            "machine": platform.machine(), "cpus": os.cpu_count()}
    try:
        model = [line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                 if line.startswith("model name")]
        info["cpu"] = model[0] if model else platform.processor()
    except OSError:
        info["cpu"] = platform.processor()
    info["numpy"] = np.__version__
    return info


# -- design file used by several sections ---------------------------------------------------------
def ensure_design(workdir: Path) -> Path:
    path = workdir / "design.json"
    if not path.exists() and design(["--json", str(path), "--no-lmi", "-q"]) != 0:
        raise RuntimeError("design failed")
    return path


# -- lockstep --------------------------------------------------------------------------------------
LAW, PROFILE = "mu", "td1"
#: The disturbance node answers the next state ahead in the separate-process runs (what the harness does).
ANSWER_AHEAD = True


def bench_bare(design_file: Path, kernel: str = kernels.AUTO, rig: str = "default") -> float:
    """Steps per second of the ROS-free loop (physics + control + disturbance): ``auto`` is the
    fused loop, ``python`` the reference path the nodes run."""
    parts = build_experiment(experiment_parameters(LAW, PROFILE, str(design_file), rig=rig))
    start = time.perf_counter()
    run = run_loop(parts.sim, parts.program, parts.disturbance, kernel=kernel)
    return (len(run.time) - 1) / (time.perf_counter() - start)


def section_loop(workdir: Path, repeats: int) -> dict[str, Any]:
    """The ROS-free loop alone: the fused loop and the Python reference, on both shipped rigs."""
    design = ensure_design(workdir)
    kernels.warm_up()
    result: dict[str, Any] = {"experiment": f"APA, law {LAW}, disturbance {PROFILE}, 1 kHz, 5 s", "target": 50000}
    for rig in ("default", "calibrated"):
        fused = [bench_bare(design, kernels.AUTO, rig) for _ in range(max(repeats, 5))]
        reference = [bench_bare(design, kernels.PYTHON, rig) for _ in range(repeats)]
        result[rig] = {"fused_steps_per_s": _summary(fused, 0), "reference_steps_per_s": _summary(reference, 0),
                       "speed_up": round(_median(fused) / _median(reference), 1)}
    return result


def bench_in_process(design_file: Path, domain: int, recorder: bool, workdir: Path) -> float:
    extra = [recorder_factory(Path(tempfile.mkdtemp(dir=workdir)) / "bag")] if recorder else []
    spec = RunSpec(experiment_parameters(LAW, PROFILE, str(design_file)))
    marks: list[tuple[float, float]] = []
    outcome = run_experiment(spec, domain_id=domain, extra_nodes=extra, quiet=True,
                             on_progress=lambda t: marks.append((time.perf_counter(), t)))
    # rate over the experiment itself (first to last progress mark), without node start-up
    (w0, t0), (w1, t1) = marks[0], marks[-1]
    return (t1 - t0) * 1000.0 / (w1 - w0) if w1 > w0 else outcome.steps / outcome.wall_time


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` so far (s), from ``/proc/<pid>/stat``."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


#: The plant-time window (s) over which bench_processes measures rate and CPU (start-up excluded).
CPU_WINDOW = (1.0, 4.0)


def bench_processes(design_file: Path, domain: int, cpu: dict[str, float] | None = None,
                    recorder: bool = False) -> float:
    """Steps per second with plant, disturbance and controller (and with ``recorder`` the recorder)
    as separate lockstep processes, over the plant times :data:`CPU_WINDOW`; ``cpu`` is filled with
    each process's CPU time per step (µs) over the same window (``monitor``: this process)."""
    config = config_dir()
    context = Context()
    context.init(domain_id=domain)
    node = Node("uarm_bench_monitor", context=context)
    processes: dict[str, subprocess.Popen] = {}
    marks: list[tuple[float, int, dict[str, float]]] = []
    phases: list[int] = []
    seen = [0]
    edges = [int(t * 1e9) for t in CPU_WINDOW]

    def on_state(data: bytes) -> None:
        # serialized, the stamp alone read: a monitor that converted every state to a message object
        # took ≈ 150 µs of CPU a step on this 2-core machine, where the nodes' lockstep is CPU-bound
        stamp = seen[0] = leading_time_ns(data)
        if len(marks) < len(edges) and stamp >= edges[len(marks)]:
            usage = {name: _cpu_seconds(p.pid) for name, p in processes.items()}
            usage["monitor"] = time.process_time()
            marks.append((time.perf_counter(), stamp, usage))

    node.create_subscription(JointState, JOINT_STATES, on_state, RELIABLE_QOS, raw=True)
    node.create_subscription(UInt8, PHASE, lambda m: phases.append(m.data), LATCHED_QOS)
    executor = make_executor(context)
    executor.add_node(node)
    workdir = Path(tempfile.mkdtemp(prefix="uarm_bench_processes_"))
    try:
        with NodeProcesses(domain, stop_timeout=10) as nodes:
            if recorder:
                processes["recorder"] = nodes.start(EXECUTABLES[RECORDER_NODE], "-p", f"output:={workdir / 'bag'}")
            processes["plant"] = nodes.start(EXECUTABLES[PLANT_NODE], "--params-file",
                                             str(config / NODE_FILES[PLANT_NODE]))
            processes["disturbance"] = nodes.start(
                EXECUTABLES[DISTURBANCE_NODE], "--params-file", str(config / NODE_FILES[DISTURBANCE_NODE]),
                "-p", f"profile:={PROFILE}", "-p", f"answer_ahead:={'true' if ANSWER_AHEAD else 'false'}")
            deadline = time.monotonic() + 60
            while not seen[0] and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            time.sleep(1.0)  # let the disturbance node answer the plant first (and the recorder subscribe)
            processes["controller"] = nodes.start(
                EXECUTABLES[CONTROLLER_NODE], "--params-file", str(config / NODE_FILES[CONTROLLER_NODE]),
                "-p", f"law:={LAW}", "-p", f"design_file:={design_file}", "-p", "hold_after_done:=false")
            while Phase.DONE not in phases and time.monotonic() < deadline + 60:
                executor.spin_once(timeout_sec=0.05)
        if len(marks) < len(edges):
            raise RuntimeError(f"the run did not reach plant time {CPU_WINDOW[1]:g} s")
        (w0, s0, c0), (w1, s1, c1) = marks
        steps = (s1 - s0) * 1e-6
        if cpu is not None:
            cpu.update({name: round((c1[name] - c0[name]) / steps * 1e6, 1) for name in c0})
        return steps / (w1 - w0)
    finally:
        node.destroy_node()
        executor.shutdown()
        context.try_shutdown()
        shutil.rmtree(workdir, ignore_errors=True)


def bench_floor(domain: int, trips: int = 3000, raw: bool = False) -> float:
    """Round trips per second of the smallest lockstep exchange: a JointState out, a command back;
    ``raw``: as the nodes exchange them, serialized (uarm_control.wire) both ways."""
    context = Context()
    context.init(domain_id=domain)
    a, b = Node("floor_a", context=context), Node("floor_b", context=context)
    state_pub = a.create_publisher(JointState, "/bench/state", RELIABLE_QOS)
    command_pub = b.create_publisher(Float64MultiArray, "/bench/command", RELIABLE_QOS)
    done, count = Future(), [0]
    state = JointState(name=list(UARM_JOINTS))
    command = Float64MultiArray()
    state_writer, command_writer = JointStateWriter(UARM_JOINTS), ArrayWriter(len(UARM_JOINTS))

    def on_command(data):
        count[0] += 1
        if count[0] >= trips:
            done.set_result(True)
            return
        if raw:
            command_data = read_float64_array(data).data
            state_pub.publish(state_writer.pack(count[0], command_data, [0.0] * 3, [0.0] * 3))
            return
        state.header.stamp.nanosec = count[0]
        state.position = [0.1, 0.2, 0.3]
        state.velocity = [0.0, 0.0, 0.0]
        state.effort = [0.0, 0.0, 0.0]
        state_pub.publish(state)

    def on_state(data):
        if raw:
            stamp = read_joint_state(data).stamp_ns
            command_pub.publish(command_writer.pack([0.1, 0.2, 0.3], stamp))
            return
        command.data = [0.1, 0.2, 0.3]
        command_pub.publish(command)

    a.create_subscription(Float64MultiArray, "/bench/command", on_command, RELIABLE_QOS, raw=raw)
    b.create_subscription(JointState, "/bench/state", on_state, RELIABLE_QOS, raw=raw)
    executor = make_executor(context)
    executor.add_node(a)
    executor.add_node(b)
    try:
        while state_pub.get_subscription_count() == 0 or command_pub.get_subscription_count() == 0:
            executor.spin_once(timeout_sec=0.01)
        start = time.perf_counter()
        state_pub.publish(state_writer.pack(0, [0.0] * 3, [0.0] * 3, [0.0] * 3) if raw else state)
        executor.spin_until_future_complete(done, timeout_sec=60)
        return trips / (time.perf_counter() - start)
    finally:
        a.destroy_node()
        b.destroy_node()
        executor.shutdown()
        context.try_shutdown()


def section_lockstep(workdir: Path, repeats: int, domain: int) -> dict[str, Any]:
    design = ensure_design(workdir)
    bare = [bench_bare(design) for _ in range(repeats)]
    alone = [bench_in_process(design, domain, False, workdir) for _ in range(repeats)]
    recorded = [bench_in_process(design, domain, True, workdir) for _ in range(repeats)]
    processes = [bench_processes(design, domain) for _ in range(repeats)]
    floor = [bench_floor(domain) for _ in range(repeats)]
    floor_raw = [bench_floor(domain, raw=True) for _ in range(repeats)]
    b, a, r, p = (_median(x) for x in (bare, alone, recorded, processes))
    return {
        "experiment": f"APA, law {LAW}, disturbance {PROFILE}, default rig, 1 kHz",
        "bare_steps_per_s": _summary(bare), "in_process_steps_per_s": _summary(alone),
        "in_process_with_recorder_steps_per_s": _summary(recorded),
        "separate_processes_steps_per_s": _summary(processes),
        "real_time_factor": {"bare": round(b / 1000, 2), "in_process": round(a / 1000, 2),
                             "in_process_with_recorder": round(r / 1000, 2), "separate_processes": round(p / 1000, 2)},
        "ros_over_bare": {"in_process": round(b / a, 2), "in_process_with_recorder": round(b / r, 2),
                          "separate_processes": round(b / p, 2)},
        "rclpy_floor_round_trips_per_s": _summary(floor),
        "rclpy_floor_serialized_round_trips_per_s": _summary(floor_raw),
    }


# -- realtime ---------------------------------------------------------------------------------------
def bench_realtime(design_file: Path, domain: int, rate_hz: float, seconds: float) -> dict[str, Any]:
    context = Context()
    context.init(domain_id=domain)
    parameters = experiment_parameters("hinf" if rate_hz == 1000.0 else COMPUTED_TORQUE, PROFILE, str(design_file))
    plant = PlantNode(context=context, parameter_overrides=overrides(
        {**parameters.plant, "mode": REALTIME, "rate_hz": rate_hz}))
    controller = ControllerNode(context=context, parameter_overrides=overrides(
        {"law": parameters.controller["law"], "design_file": parameters.controller["design_file"],
         "rate_hz": rate_hz}))
    executor = make_executor(context)
    executor.add_node(plant)
    executor.add_node(controller)
    try:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        stats = plant.realtime_stats.summary(1.0 / rate_hz)
        return {"rate_hz": rate_hz, "seconds": seconds, "ticks": stats["ticks"],
                "period_error_ms": {k: round(stats[k] * 1e3, 4) for k in ("p50", "p99", "max")},
                "missed_share": round(stats["missed_share"], 6), "controller_answers": controller.answered}
    finally:
        controller.destroy_node()
        plant.destroy_node()
        executor.shutdown()
        context.try_shutdown()


def section_realtime(workdir: Path, repeats: int, domain: int, seconds: float) -> dict[str, Any]:
    design = ensure_design(workdir)
    return {f"{int(rate)}_hz": bench_realtime(design, domain, rate, seconds) for rate in (1000.0, 500.0)}


# -- synthesis --------------------------------------------------------------------------------------
def section_synthesis(workdir: Path, repeats: int) -> dict[str, Any]:
    totals, per_method, mu_iterations = [], {}, {}
    for _ in range(repeats):
        start = time.perf_counter()
        designs = design_all(DesignOptions(lmi_crosscheck=False), log=lambda m: None)
        totals.append(time.perf_counter() - start)
        path = workdir / "bench_design.json"
        data = design_to_dict(designs, DesignOptions(lmi_crosscheck=False), total_seconds=totals[-1])
        write_design_file(path, data)
        for phase, methods in data["timings_s"]["per_method"].items():
            for method, t in methods.items():
                per_method.setdefault(f"phase{phase}/{method}", []).append(t["synthesis"] + t["digital"])
        for phase in ("1", "2"):
            its = data["phases"][phase]["methods"]["mu"]["details"]["iterations"]
            for it in its:
                mu_iterations.setdefault(f"phase{phase}/iteration{it['index']}", []).append(it["seconds"])
    return {"all_syntheses_s": _summary(totals, 2),
            "per_method_s": {k: round(_median(v), 3) for k, v in per_method.items()},
            "mu_per_iteration_s": {k: round(_median(v), 3) for k, v in mu_iterations.items()},
            "note": "synthesis + digital controller (reduction, discretization, sampled-data checks); "
                    "LMI cross-check off"}


# -- study ------------------------------------------------------------------------------------------
def section_study(workdir: Path, jobs: int | None = None) -> dict[str, Any]:
    out = workdir / "study"
    args = ["--output", str(out), "--no-progress"] + (["--jobs", str(jobs)] if jobs else [])
    start = time.perf_counter()
    with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink):
        study(args)
    wall = time.perf_counter() - start
    results = json.loads((out / "results.json").read_text())
    s = results["study"]
    runs = results["runs"]
    return {"wall_time_s": round(wall, 1), "design_s": s["design_time_s"], "runs_s": s["runs_time_s"],
            "scoring_s": s["scoring_time_s"], "simulated_s": round(sum(r["plant_time_s"] for r in runs), 1),
            "per_run_wall_s": {f"{r['law']}/{r['disturbance']}": r["wall_time_s"] for r in runs},
            "jobs": s.get("jobs", 1)}


# -- bags -------------------------------------------------------------------------------------------
def section_bags(workdir: Path, repeats: int, steps: int = 5000) -> dict[str, Any]:
    """A 5-s lockstep run's message mix (clock, state, command, reference, disturbance per step)."""
    messages = lockstep_mix(steps + 1)
    result: dict[str, Any] = {"messages_per_run": len(messages)}
    for storage in ("sqlite3", "mcap"):
        writes, reads, scores = [], [], []
        for _ in range(repeats):
            path = Path(tempfile.mkdtemp(dir=workdir)) / f"bag_{storage}"
            recorder = BagRecorder(path, storage=storage, custom_data={"controller": "mu", "disturbance": "td1"})
            start = time.perf_counter()
            for topic, data in messages:
                recorder.record(topic, data)
            summary = recorder.close()
            writes.append(summary.message_count / (time.perf_counter() - start))
            start = time.perf_counter()
            with Reader(path) as reader:
                count = sum(1 for _ in reader.messages())
            reads.append(count / (time.perf_counter() - start))
            start = time.perf_counter()
            score_run(load_run(path, need_phase=True))
            scores.append(time.perf_counter() - start)
        result[storage] = {"write_msgs_per_s": round(_median(writes)), "read_msgs_per_s": round(_median(reads)),
                           "score_one_5s_run_s": round(_median(scores), 3)}
    return result


# -- main -------------------------------------------------------------------------------------------
def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="benchmarks/bench.py", description=__doc__.split("\n")[0])
    p.add_argument("--sections", nargs="+", default=list(SECTIONS), choices=SECTIONS)
    p.add_argument("--repeats", type=int, default=3, help="runs per figure (medians are reported)")
    p.add_argument("--realtime-seconds", type=float, default=20.0)
    p.add_argument("--quick", action="store_true", help="1 repeat, 5 s of realtime (a smoke run, not figures)")
    p.add_argument("--json", type=Path, help="also write the JSON object to this file")
    args = p.parse_args(argv)
    repeats = 1 if args.quick else args.repeats
    rt_seconds = 5.0 if args.quick else args.realtime_seconds
    localhost_only()

    result: dict[str, Any] = {"machine": machine(), "repeats": repeats,
                              "date": time.strftime("%Y-%m-%d %H:%M:%S %Z")}
    workdir = Path(tempfile.mkdtemp(prefix="uarm_bench_"))
    try:
        with private_domain() as domain:
            for section in args.sections:
                start = time.perf_counter()
                sys.stderr.write(f"bench: {section} ...\n")
                if section == "loop":
                    result[section] = section_loop(workdir, repeats)
                elif section == "lockstep":
                    result[section] = section_lockstep(workdir, repeats, domain)
                elif section == "realtime":
                    result[section] = section_realtime(workdir, repeats, domain, rt_seconds)
                elif section == "synthesis":
                    result[section] = section_synthesis(workdir, repeats)
                elif section == "study":
                    result[section] = section_study(workdir)
                elif section == "bags":
                    result[section] = section_bags(workdir, repeats)
                result[section]["bench_seconds"] = round(time.perf_counter() - start, 1)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    emit(result, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
