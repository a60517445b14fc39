"""``pd_demo``: a short lockstep run of the emulated UArm II with a simple PD client.

Starts ``uarm_plant`` (default parameters: APA, lockstep, 1 kHz, every non-ideality on) and
a PD client node in one process, engages joint 2's brake through ``/uarm/joint2/brake``, drives
the active joints 1 and 3 to the seed's targets (30°, 10°) and prints what happened and how
fast the lockstep loop ran. Usage: ``pd_demo [--duration S] [--ideal] [--domain-id N]``.
"""
from __future__ import annotations

import argparse
import json
import os

from ..harness.demo import run_demo
from ..network import localhost_only
from .common import command

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``pd_demo`` (no list, no ``--rig``: the default rig, ``--ideal`` without its
    non-idealities; one run, no ``--jobs``)."""
    parser = argparse.ArgumentParser(prog="pd_demo", description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds of PD control (default: 2)")
    parser.add_argument("--ideal", action="store_true", help="turn every non-ideality off")
    parser.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")),
                        help="ROS domain (default: $ROS_DOMAIN_ID, else 0)")
    return parser


@command
def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    localhost_only()
    summary = run_demo(args.duration, args.ideal, args.domain_id)
    print(json.dumps(summary, indent=2))
    ok = max(abs(v) for v in summary["errors_deg"].values()) < 1.0
    print("demo " + ("ok: joints 1 and 3 reached their targets within 1 deg, joint 2 held by its brake"
                     if ok else "finished, but the PD client did not reach the targets within 1 deg"))


if __name__ == "__main__":
    main()
