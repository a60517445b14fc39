"""The realtime plant under a command flood: ``python benchmarks/bench_realtime_flood.py [--rate 20000]
[--seconds 10] [--repeats 3] [--quiet-seconds 5]``.

A realtime ``plant_sim`` process (config/plant.yaml, 1 kHz) and a flooder process publishing valid
``/effort_controller/commands`` (serialized, ``--rate`` per second in bursts every millisecond) for
``--seconds``. Read from the plant's own ``/diagnostics`` (steps and missed periods, 1 Hz) and from
a subscriber counting ``/joint_states``: the share of the periods the plant kept, and the states it
published per second, quiet (before the flood) and flooded. Prints one JSON object; asserts nothing.
Target (issue 19): ≥ 95 % of the periods kept under 20 000 commands/s; ≥ 80 % of 1 kHz published.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from uarm_control.contract import DIAGNOSTICS, JOINT_STATES, PLANT_NODE
from uarm_control.harness.domain import private_domain
from uarm_control.harness.processes import NodeProcesses
from uarm_control.network import localhost_only
from uarm_control.nodes.common import LATEST_QOS, RELIABLE_QOS

ROOT = Path(__file__).resolve().parents[1]

FLOODER = r'''
import sys, time, rclpy
from std_msgs.msg import Float64MultiArray
from uarm_control.network import localhost_only
from uarm_control.nodes.common import RELIABLE_QOS
from uarm_control.wire import ArrayWriter
localhost_only()
rate, seconds = float(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node("flooder")
pub = node.create_publisher(Float64MultiArray, "/effort_controller/commands", RELIABLE_QOS)
data = ArrayWriter(3).pack([0.05, 0.0, 0.02], None)
while pub.get_subscription_count() == 0:
    time.sleep(0.05)
burst = max(1, round(rate / 1000.0))
sent, start = 0, time.perf_counter()
while time.perf_counter() - start < seconds:
    for _ in range(burst):
        pub.publish(data)
    sent += burst
    ahead = start + sent / rate - time.perf_counter()
    if ahead > 0:
        time.sleep(ahead)
print(sent / (time.perf_counter() - start), flush=True)
'''


class Watch(Node):
    def __init__(self, context: Context) -> None:
        super().__init__("flood_watch", context=context)
        self.states = 0
        self.health: dict[str, str] = {}
        self.create_subscription(JointState, JOINT_STATES, self._state, LATEST_QOS)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS, self._diagnostics, RELIABLE_QOS)

    def _state(self, msg) -> None:
        self.states += 1

    def _diagnostics(self, msg) -> None:
        for status in msg.status:
            if status.name == PLANT_NODE:
                self.health = {v.key: v.value for v in status.values}


def _window(executor, watch: Watch, seconds: float) -> dict[str, float]:
    """States/s and the share of periods kept over ``seconds`` (diagnostics at both ends)."""
    def health():
        before = dict(watch.health)
        deadline = time.monotonic() + 3.0
        while watch.health == before and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        return int(watch.health["steps"]), int(watch.health["overruns (missed periods)"])
    steps0, missed0 = health()
    states0, t0 = watch.states, time.monotonic()
    while time.monotonic() - t0 < seconds:
        executor.spin_once(timeout_sec=0.05)
    states1, t1 = watch.states, time.monotonic()
    steps1, missed1 = health()
    periods, missed = steps1 - steps0, missed1 - missed0
    return {"states_per_s": round((states1 - states0) / (t1 - t0), 1),
            "periods_kept_share": round(1.0 - missed / max(1, periods), 4), "missed_periods": missed}


def run_once(rate: float, seconds: float, quiet_seconds: float) -> dict:
    with private_domain() as domain, NodeProcesses(domain) as nodes:
        localhost_only()
        context = Context()
        context.init(domain_id=domain)
        executor = SingleThreadedExecutor(context=context)
        watch = Watch(context)
        executor.add_node(watch)
        try:
            nodes.start("plant_sim", "--params-file", str(ROOT / "config" / "plant.yaml"), "-p", "mode:=realtime",
                        "-p", "watchdog_timeout:=1000.0")
            deadline = time.monotonic() + 60
            while (watch.states < 100 or not watch.health) and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            quiet = _window(executor, watch, quiet_seconds)
            env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
            flooder = subprocess.Popen([sys.executable, "-c", FLOODER, str(rate), str(seconds + 4.0)], env=env,
                                       stdout=subprocess.PIPE, text=True)
            t0 = time.monotonic()
            while time.monotonic() - t0 < 2.0:  # the flood under way
                executor.spin_once(timeout_sec=0.05)
            flooded = _window(executor, watch, seconds)
            sent_rate = float(flooder.communicate(timeout=60)[0].strip() or "nan")
        finally:
            watch.destroy_node()
            executor.shutdown()
            context.try_shutdown()
    return {"quiet": quiet, "flooded": flooded, "commands_per_s_sent": round(sent_rate, 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rate", type=float, default=20_000.0, help="commands per second")
    parser.add_argument("--seconds", type=float, default=10.0, help="length of the measured flood")
    parser.add_argument("--quiet-seconds", type=float, default=5.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    runs = [run_once(args.rate, args.seconds, args.quiet_seconds) for _ in range(args.repeats)]
    summary = {key: {field: statistics.median(r[key][field] for r in runs) for field in runs[0][key]}
               for key in ("quiet", "flooded")}
    print(json.dumps({"benchmark": "realtime plant under a command flood", "rate": args.rate,
                      "seconds": args.seconds, "median": summary, "runs": runs,
                      "load_average": os.getloadavg()}, indent=2))


if __name__ == "__main__":
    main()
