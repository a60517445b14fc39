"""The cross-process lockstep floor, and the nodes against it: ``python benchmarks/bench_floors.py``.

The least a lockstep period can cost when the plant and its answering nodes are separate
processes: a "plant" process publishes a serialized ``JointState``, each "answering" process
replies with a serialized ``Float64MultiArray``, and the plant publishes the next state once every
answer is in — the pattern of the plant with its controller and disturbance, with no work done.
Measured for one answering process (a ping-pong between two processes) and two (a star of three),
with rclpy's EventsExecutor and SingleThreadedExecutor, ``--trips`` round trips each, on a private
ROS domain on this host. Then the experiment's own separate-process lockstep (plant, disturbance
and controller executables, μ law, τd1: ``bench.bench_processes``; again with the recorder as a fourth
process), reported as steps per second, as a fraction of the star-of-three floor with the executor
the nodes use (events), and as CPU time per step of each process (the benchmark's own monitor
included): on a machine where the processes outnumber the cores, the CPU a step costs in all of
them, over the cores, bounds the rate before any wake-up latency does.

Prints one JSON object (medians over ``--repeats``). Figures, not assertions (docs/performance.md).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

EXECUTORS = ("events", "single")


def _executor(kind: str, context: Any) -> Any:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context) if kind == "events" else SingleThreadedExecutor(context=context)


def answerer(index: int, kind: str) -> None:
    """One answering process: each state it receives is answered at once (serialized, no work)."""
    from rclpy import create_node
    from rclpy.context import Context
    from rclpy.qos import QoSProfile
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    context = Context()
    context.init()  # the domain of ROS_DOMAIN_ID, set by the plant side
    node = create_node(f"floor_answer{index}", context=context)
    command = Float64MultiArray()
    command.data = [0.0, 0.0, 0.0]
    answer = serialize_message(command)
    publisher = node.create_publisher(Float64MultiArray, f"floor_answer{index}", QoSProfile(depth=10))
    node.create_subscription(JointState, "floor_states", lambda _m: publisher.publish(answer), QoSProfile(depth=10),
                             raw=True)
    executor = _executor(kind, context)
    executor.add_node(node)
    try:
        while context.ok():
            executor.spin_once(timeout_sec=0.5)
    except (KeyboardInterrupt, Exception):  # noqa: BLE001 - a benchmark child ends quietly when stopped
        pass


def round_trips_per_s(answering: int, kind: str, trips: int) -> float:
    """The plant side: ``trips`` lockstep periods against ``answering`` processes."""
    from rclpy import create_node
    from rclpy.context import Context
    from rclpy.qos import QoSProfile
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    children = [subprocess.Popen([sys.executable, __file__, "--answer", str(i), kind]) for i in range(answering)]
    context = Context()
    context.init()
    try:
        node = create_node("floor_plant", context=context)
        state = JointState()
        state.name = ["joint1", "joint2", "joint3"]
        state.position, state.velocity, state.effort = [0.0] * 3, [0.0] * 3, [0.0] * 3
        message = serialize_message(state)
        publisher = node.create_publisher(JointState, "floor_states", QoSProfile(depth=10))
        progress = {"answers": 0, "trips": 0}

        def on_answer(_message: bytes) -> None:
            progress["answers"] += 1
            if progress["answers"] == answering:
                progress["answers"] = 0
                progress["trips"] += 1
                if progress["trips"] < trips:
                    publisher.publish(message)

        for i in range(answering):
            node.create_subscription(Float64MultiArray, f"floor_answer{i}", on_answer, QoSProfile(depth=10), raw=True)
        executor = _executor(kind, context)
        executor.add_node(node)
        deadline = time.monotonic() + 60.0  # discovery of a child on this host (not a speed limit)
        while (publisher.get_subscription_count() < answering
               or any(node.count_publishers(f"floor_answer{i}") < 1 for i in range(answering))):
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise SystemExit("the answering processes were not discovered within 60 s")
        time.sleep(0.5)
        start = time.perf_counter()
        publisher.publish(message)
        while progress["trips"] < trips:
            executor.spin_once(timeout_sec=0.5)
        return trips / (time.perf_counter() - start)
    finally:
        context.try_shutdown()
        for child in children:
            child.terminate()
        for child in children:
            try:
                child.wait(timeout=5)
            except subprocess.TimeoutExpired:
                child.kill()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="benchmarks/bench_floors.py", description=__doc__.split("\n")[0])
    p.add_argument("--trips", type=int, default=5000)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--no-nodes", action="store_true", help="only the floors, not the experiment's nodes")
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _emit import emit

    from uarm_control.harness.domain import private_domain
    from uarm_control.network import localhost_only

    localhost_only()
    result: dict[str, Any] = {"trips": args.trips, "repeats": args.repeats, "floors_round_trips_per_s": {}}
    with private_domain() as domain:
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        for answering, name in ((1, "ping_pong_two_processes"), (2, "star_of_three_processes")):
            for kind in EXECUTORS:
                runs = [round_trips_per_s(answering, kind, args.trips) for _ in range(args.repeats)]
                result["floors_round_trips_per_s"][f"{name}_{kind}"] = {
                    "median": round(statistics.median(runs)), "runs": [round(x) for x in runs],
                    "us_per_round_trip": round(1e6 / statistics.median(runs), 1)}
                sys.stderr.write(f"floor {name} {kind}: {statistics.median(runs):.0f} round trips/s\n")
        if not args.no_nodes:
            from bench import bench_processes, ensure_design

            design = ensure_design(Path(tempfile.mkdtemp(prefix="uarm_floors_")))
            floor = result["floors_round_trips_per_s"]["star_of_three_processes_events"]["median"]
            for recorder, name in ((False, "separate_processes"), (True, "separate_processes_with_recorder")):
                runs, usage = [], []
                for _ in range(args.repeats):
                    cpu: dict[str, float] = {}
                    runs.append(bench_processes(design, domain, cpu, recorder=recorder))
                    usage.append(cpu)
                steps = statistics.median(runs)
                per_process = {k: round(statistics.median(u[k] for u in usage)) for k in usage[0]}
                total = sum(per_process.values())
                result[name] = {"steps_per_s": round(steps), "runs": [round(x) for x in runs],
                                "real_time_factor": round(steps / 1000.0, 2),
                                "fraction_of_floor": round(steps / floor, 2), "target_real_time": 3.0,
                                "cpu_us_per_step": per_process, "cpu_us_per_step_total": total,
                                "cpu_bound_steps_per_s_on_this_machine": round((os.cpu_count() or 1) * 1e6 / total)}
                sys.stderr.write(f"{name}: {steps:.0f} steps/s, CPU per step {per_process} (µs)\n")
    emit(result, args.json)
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--answer":
        answerer(int(sys.argv[2]), sys.argv[3])
    else:
        sys.exit(main())
