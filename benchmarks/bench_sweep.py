#!/usr/bin/env python3
"""The sweep's figures: wall time per run in this process and on a Dask LocalCluster, and the
campaign's throughput with 1 and 2 (or ``--workers``) workers. Prints one JSON object; asserts nothing.

    python3 run.py exec python benchmarks/bench_sweep.py                 # ~3 min on 2 cores
    python3 run.py exec python benchmarks/bench_sweep.py --samples 4 --no-profiler

``direct``: ``run_sweep_task`` called here (no Dask), median wall per run. ``cluster``: a whole
``run_sweep`` of SAMPLES × (ct, hinf) × td1 per worker count, from the first task submitted to the
last result saved (``runs_wall_s``: cluster start and the report excluded), its runs per second and
the speed-up over one worker. ``--no-profiler`` turns off the Dask workers' statistical profiler
(``distributed.worker.profile.enabled``) to show its cost.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--samples", type=int, default=6, help="samples per cluster sweep (x 2 laws)")
    p.add_argument("--direct-runs", type=int, default=4)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--no-profiler", action="store_true")
    args = p.parse_args()

    import dask
    from bench import machine

    from uarm_control.campaign.sweep import SweepOptions, make_design_text, nominal_nodes, run_sweep, sweep_run
    from uarm_control.campaign.task import run_sweep_task

    if args.no_profiler:
        dask.config.set({"distributed.worker.profile.enabled": False})
    out: dict = {"machine": machine(), "profiler": not args.no_profiler}
    nodes = nominal_nodes()
    walls = [run_sweep_task(sweep_run(0, i, "ct", "td1", nodes))["wall_s"] for i in range(args.direct_runs)]
    out["direct"] = {"runs": len(walls), "median_wall_s": statistics.median(walls), "walls_s": walls}

    with tempfile.TemporaryDirectory() as tmp:
        design = Path(tmp) / "design.json"
        design.write_text(make_design_text())
        cluster = {}
        for workers in args.workers:
            outcome = run_sweep(SweepOptions(output=Path(tmp) / f"w{workers}", samples=args.samples,
                                             laws=("ct", "hinf"), disturbances=("td1",), workers=workers,
                                             design_file=str(design), progress=False, report=False,
                                             dashboard_address=":0"), log=lambda message: None)
            per_run = [r["wall_s"] for r in outcome.runs]
            cluster[str(workers)] = {"runs": outcome.ran, "cluster_start_s": round(outcome.cluster_start_s, 3),
                                     "runs_wall_s": round(outcome.runs_wall_s, 3),
                                     "runs_per_s": round(outcome.ran / outcome.runs_wall_s, 4),
                                     "median_wall_per_run_s": statistics.median(per_run)}
        first = cluster[str(args.workers[0])]["runs_per_s"]
        for entry in cluster.values():
            entry["speedup"] = round(entry["runs_per_s"] / first, 3)
        out["cluster"] = cluster
    out["unix_time"] = round(time.time())
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
