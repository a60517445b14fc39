#!/usr/bin/env python3
"""The sweep's figures by path (``--through direct`` and ``nodes``): wall time per run in this process,
and the campaign's throughput on a Dask LocalCluster with 1 and 2 (or ``--workers``) workers,
as runs/s and as a real-time factor (plant seconds per wall second). Prints one JSON object;
asserts nothing.

    python3 run.py exec python benchmarks/bench_sweep.py                 # ~4 min on 2 cores
    python3 run.py exec python benchmarks/bench_sweep.py --through direct --samples 20

``in_process``: ``run_sweep_task`` called here (no Dask), median wall per run (direct: not
checked). ``cluster``: a whole ``run_sweep`` of SAMPLES × (ct, hinf) × td1 per path and worker
count, from the first task submitted to the last result saved (``runs_wall_s``: cluster start and
the report excluded; a direct sweep includes its self-check runs through the nodes, at least one
per law), its runs per second and the speed-up over one worker. ``--no-profiler`` turns off the
Dask workers' statistical profiler (``distributed.worker.profile.enabled``) to show its cost.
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

#: Plant time of one seed-000 run (s).
RUN_SECONDS = 5.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--samples", type=int, default=6, help="samples per cluster sweep (x 2 laws)")
    p.add_argument("--in-process-runs", type=int, default=4)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--through", nargs="+", default=["direct", "nodes"], choices=("direct", "nodes"))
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
    with tempfile.TemporaryDirectory() as tmp:
        design = Path(tmp) / "design.json"
        design.write_text(make_design_text())
        for through in args.through:
            walls = [run_sweep_task(sweep_run(0, i, "ct", "td1", nodes, through=through))["wall_s"]
                     for i in range(args.in_process_runs)]
            entry: dict = {"in_process": {"runs": len(walls), "median_wall_s": statistics.median(walls),
                                          "walls_s": walls}}
            cluster = {}
            for workers in args.workers:
                outcome = run_sweep(SweepOptions(output=Path(tmp) / f"{through}_w{workers}", samples=args.samples,
                                                 laws=("ct", "hinf"), disturbances=("td1",), workers=workers,
                                                 through=through, design_file=str(design), progress=False,
                                                 report=False, dashboard_address=":0"), log=lambda message: None)
                per_run = [r["wall_s"] for r in outcome.runs]
                checked = sum(bool(r.get("checked")) for r in outcome.runs)
                cluster[str(workers)] = {"runs": outcome.ran, "checked": checked,
                                         "cluster_start_s": round(outcome.cluster_start_s, 3),
                                         "runs_wall_s": round(outcome.runs_wall_s, 3),
                                         "runs_per_s": round(outcome.ran / outcome.runs_wall_s, 4),
                                         "real_time_factor": round(outcome.ran * RUN_SECONDS / outcome.runs_wall_s, 2),
                                         "median_wall_per_run_s": statistics.median(per_run)}
            first = cluster[str(args.workers[0])]["runs_per_s"]
            for value in cluster.values():
                value["speedup"] = round(value["runs_per_s"] / first, 3)
            entry["cluster"] = cluster
            out[through] = entry
    out["unix_time"] = round(time.time())
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
