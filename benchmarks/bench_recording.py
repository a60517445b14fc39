"""Throughput figures for docs/recording.md (not a test: prints measurements, asserts nothing).

    python3 run.py exec python benchmarks/bench_recording.py [--skip-e2e]

1. core: BagRecorder.record of a lockstep-like message mix (clock, state, command, reference,
   stamped disturbance per step), real clock, 1-s splits, fsync on: msgs/s per storage;
2. read: rosbags Reader (raw) msgs/s, and load_run + score_run of a 5-s, 1-kHz run;
3. end to end: pd_demo (plant + PD client in one process, lockstep) recorded by the
   ``recorder`` process: plant steps/s with and without it, and whether any state was lost.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import JointState

from uarm_control.contract import (
    CLOCK,
    COMMANDS,
    DISTURBANCE,
    EXECUTABLES,
    JOINT_STATES,
    PHASE,
    RECORDER_NODE,
    REFERENCE,
    UARM_JOINTS,
    array_stamp_label,
)
from uarm_control.harness.demo import TARGETS_DEG
from uarm_control.harness.domain import private_domain
from uarm_control.harness.inprocess import overrides
from uarm_control.harness.processes import executable
from uarm_control.nodes.common import make_executor, stamp_from_ns
from uarm_control.nodes.pd_client import PdClient
from uarm_control.nodes.plant import PlantNode
from uarm_control.nodes.recorder import RecorderNode
from uarm_control.recording import BagRecorder
from uarm_control.recording.cdr import leading_time_ns
from uarm_control.recording.synthetic import clock, float_array, joint_state, phase
from uarm_control.scoring import load_run, score_run

NAMES = list(UARM_JOINTS)


def lockstep_mix(steps: int) -> list[tuple[str, bytes]]:
    out = [(PHASE, phase(1))]
    for k in range(steps):
        stamp = k * 1_000_000
        out += [(CLOCK, clock(stamp)),
                (JOINT_STATES, joint_state(stamp, NAMES, [k * 1e-4, 0.1, 0.0], [0.0] * 3, [0.1, 0.0, 0.2])),
                (COMMANDS, float_array([0.1, 0.0, 0.2])),
                (REFERENCE, joint_state(stamp, NAMES[1:2], [0.3], [0.0])),
                (DISTURBANCE, float_array([0.2, 0.0, 0.0], array_stamp_label(stamp)))]
        if k == 2500:
            out.append((PHASE, phase(2)))
    return out


def bench_core(directory: Path, steps: int = 5000) -> dict:
    messages = lockstep_mix(steps)
    result = {}
    for storage in ("sqlite3", "mcap"):
        recorder = BagRecorder(directory / f"core_{storage}", storage=storage,
                               custom_data={"controller": "mu", "disturbance": "td1"})
        start = time.perf_counter()
        for topic, data in messages:
            recorder.record(topic, data)
            # a split closes on record() once 1 s of wall time has passed
        summary = recorder.close()
        elapsed = time.perf_counter() - start
        result[storage] = {"messages": summary.message_count, "files": len(summary.files),
                           "write_msgs_per_s": round(summary.message_count / elapsed)}
        start = time.perf_counter()
        with Reader(recorder.path) as reader:
            count = sum(1 for _ in reader.messages())
        result[storage]["read_raw_msgs_per_s"] = round(count / (time.perf_counter() - start))
        start = time.perf_counter()
        score = score_run(load_run(recorder.path, need_phase=True))
        result[storage]["score_5s_run_s"] = round(time.perf_counter() - start, 3)
        result[storage]["E_tau"] = round(score.E_tau, 6)
    return result


def _env(domain: int) -> dict:
    return dict(os.environ, ROS_DOMAIN_ID=str(domain))


def _pd_demo(domain: int, duration: float) -> dict:
    out = subprocess.run([executable("pd_demo"), "--duration", str(duration),
                          "--domain-id", str(domain)], env=_env(domain), capture_output=True, text=True, check=True)
    text = out.stdout
    return json.loads(text[text.index("{"):text.rindex("}") + 1])


def bench_end_to_end(directory: Path, storage: str, domain: int, duration: float = 5.0) -> dict:
    alone = _pd_demo(domain, duration)["steps_per_second"]
    bag = directory / f"e2e_{storage}"
    recorder = subprocess.Popen([executable(EXECUTABLES[RECORDER_NODE]), "--ros-args",
                                 "-p", f"output:={bag}", "-p", f"storage:={storage}", "-p",
                                 f"topics:=['{JOINT_STATES}','{CLOCK}','{COMMANDS}']"],
                                env=_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    time.sleep(2.0)
    recorded = _pd_demo(domain, duration)["steps_per_second"]
    time.sleep(0.5)
    recorder.send_signal(signal.SIGTERM)
    log = recorder.communicate(timeout=30)[0]
    with Reader(bag) as reader:
        stamps = sorted({leading_time_ns(d) for c, _, d in reader.messages() if c.topic == JOINT_STATES})
        total = reader.message_count
    steps = np.diff(np.array(stamps)) if len(stamps) > 1 else np.array([])
    return {"plant_steps_per_s_alone": alone, "plant_steps_per_s_recorded": recorded,
            "recorded_messages": total, "recorded_states": len(stamps),
            "first_state_s": stamps[0] * 1e-9 if stamps else None,
            "missing_states_after_first": int(np.sum(steps // 1_000_000 - 1)) if steps.size else None,
            "recorder_msgs_per_s": round(total / (len(stamps) / recorded)) if stamps else None,
            "recorder_exit": recorder.returncode, "log_tail": log.strip().splitlines()[-1][:160]}


def bench_in_process(directory: Path, storage: str, domain: int, duration: float = 5.0) -> dict:
    """Plant, PD client and RecorderNode on one executor (how an in-process study runs them)."""


    result = {}
    for with_recorder in (False, True):
        context = Context()
        context.init(domain_id=domain)
        nodes = []
        try:
            plant = PlantNode(context=context)
            client = PdClient(context, np.radians(TARGETS_DEG))
            nodes = [plant, client]
            bag = directory / f"inproc_{storage}"
            if with_recorder:
                nodes.append(RecorderNode(context=context, parameter_overrides=overrides(
                    {"output": str(bag), "storage": storage})))
            executor = make_executor(context)
            for node in nodes:
                executor.add_node(node)
            subscribers = 2 if with_recorder else 1
            deadline = time.monotonic() + 20
            while plant.count_subscribers(JOINT_STATES) < subscribers and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            client.enabled = True
            start_steps, wall0 = plant.steps_taken, time.perf_counter()
            end = start_steps + round(duration * 1000)
            while plant.steps_taken < end and time.perf_counter() - wall0 < 60:
                executor.spin_once(timeout_sec=0.05)
            rate = (plant.steps_taken - start_steps) / (time.perf_counter() - wall0)
            result["with_recorder" if with_recorder else "alone"] = round(rate, 1)
            if with_recorder:
                summary = nodes[-1].close()
                with Reader(bag) as reader:
                    stamps = sorted({leading_time_ns(d) for c, _, d in reader.messages()
                                     if c.topic == JOINT_STATES})
                result["recorded_messages"] = summary.message_count
                result["missing_states"] = int(np.sum(np.diff(stamps) // 1_000_000 - 1))
                result["first_state_s"] = stamps[0] * 1e-9
        finally:
            for node in reversed(nodes):
                node.destroy_node()
            context.try_shutdown()
    return result


def bench_node_drain(directory: Path, storage: str, domain: int, count: int = 4500, queue: int = 10000) -> dict:
    """RecorderNode's own rate: ``count`` states queued first, then the time to take and write them.

    ``count`` stays below Fast DDS's default ``max_samples`` (5000) of the publisher's history.
    """


    context = Context()
    context.init(domain_id=domain)
    recorder = None
    try:
        recorder = RecorderNode(context=context, parameter_overrides=overrides(
            {"output": str(directory / f"drain_{storage}"), "storage": storage, "queue_depth": queue}))
        source = rclpy_node(context)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=count, reliability=ReliabilityPolicy.RELIABLE)
        publisher = source.create_publisher(JointState, JOINT_STATES, qos)
        executor = make_executor(context)
        executor.add_node(recorder)
        while publisher.get_subscription_count() < 1:
            executor.spin_once(timeout_sec=0.05)
        msg = JointState(name=NAMES, position=[0.0] * 3, velocity=[0.0] * 3, effort=[0.0] * 3)
        for k in range(count):
            msg.header.stamp = stamp_from_ns(k * 1_000_000)
            publisher.publish(msg)
        start = time.perf_counter()
        while recorder.received < count and time.perf_counter() - start < 20:
            executor.spin_once(timeout_sec=0.05)
        elapsed = time.perf_counter() - start
        received = recorder.received
        summary = recorder.close()
        return {"queued": count, "received": received, "written": summary.message_count,
                "node_msgs_per_s": round(received / elapsed)}
    finally:
        if recorder is not None:
            recorder.destroy_node()
        context.try_shutdown()


def rclpy_node(context: Context) -> Node:
    return Node("bench_source", context=context)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--skip-e2e", action="store_true")
    parser.add_argument("--domain-id", type=int, default=0, help="first of three ROS domain ids (default: free ones)")
    args = parser.parse_args()
    with contextlib.ExitStack() as stack:
        domains = ([args.domain_id + k for k in (0, 10, 20)] if args.domain_id
                   else [stack.enter_context(private_domain()) for _ in range(3)])
        run(args, domains)


def run(args: argparse.Namespace, domains: list[int]) -> None:
    """The benchmarks on the ROS domains ``domains`` (end to end, in process, node drain)."""
    with tempfile.TemporaryDirectory(dir=os.environ.get("BENCH_DIR")) as tmp:
        results = {"core": bench_core(Path(tmp)),
                   "node_drain": {storage: bench_node_drain(Path(tmp), storage, domains[2])
                                  for storage in ("sqlite3", "mcap")},
                   "in_process": {storage: bench_in_process(Path(tmp), storage, domains[1])
                                  for storage in ("sqlite3", "mcap")}}
        if not args.skip_e2e:
            results["end_to_end"] = {storage: bench_end_to_end(Path(tmp), storage, domains[0])
                                     for storage in ("sqlite3", "mcap")}
        print(json.dumps(results, indent=2))
        if os.environ.get("BENCH_KEEP"):  # keep the bags for a look
            for bag in Path(tmp).iterdir():
                shutil.copytree(bag, Path(os.environ["BENCH_KEEP"]) / bag.name)


if __name__ == "__main__":
    main()
