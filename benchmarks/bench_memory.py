"""A sweep worker's memory over many runs: ``python benchmarks/bench_memory.py [--runs N] [--through P]``.

Runs ``--runs`` sweep runs one after the other in this process, exactly as a Dask worker runs
them (:func:`uarm_control.campaign.task.run_sweep_task`: samples of the calibrated rig around the
nominal design, every law and disturbance in turn), and prints the process's resident set size
(RSS, from ``/proc/self/status``) every ``--every`` runs, then one JSON object: the RSS after the
first ``--settle`` runs (caches, numba, imports loaded) and at the end, the growth between them,
and the runs per second. Issue 24's target: growth ≤ 10 MB over 1 000 runs, on both paths.

``--dask``: the runs go to the one worker of a Dask ``LocalCluster`` (``campaign.execution``, as
``sweep`` submits them: ``--every`` runs at a time), and the RSS is the worker process's, read in the
worker (``Client.run``) between batches.
"""
from __future__ import annotations

import argparse
import gc
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _emit import emit  # noqa: E402  (benchmarks/ is not a package)

from uarm_control.campaign.sweep import make_design_text, nominal_nodes, sweep_run
from uarm_control.campaign.task import run_sweep_task
from uarm_control.contract import APA_LAWS, DISTURBANCE_PROFILES
from uarm_control.harness.selfcheck import DIRECT, THROUGH
from uarm_control.network import localhost_only

SEED000_DISTURBANCES = ("none", "td1", "td2")


def rss_mb() -> float:
    """This process's resident set size (MB)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def _collected_rss_mb() -> float:
    """The RSS after a garbage collection (in whichever process calls it)."""
    gc.collect()
    return rss_mb()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="benchmarks/bench_memory.py", description=__doc__.split("\n")[0])
    p.add_argument("--runs", type=int, default=1000)
    p.add_argument("--through", choices=THROUGH, default=DIRECT)
    p.add_argument("--every", type=int, default=50, help="print the RSS every N runs")
    p.add_argument("--settle", type=int, default=50, help="runs before the baseline RSS")
    p.add_argument("--design-file", type=Path, help="the nominal design (default: designed now)")
    p.add_argument("--json", type=Path, help="also write the JSON object to this file")
    p.add_argument("--dask", action="store_true", help="run in the worker of a one-worker Dask LocalCluster")
    args = p.parse_args(argv)
    if args.settle % args.every:
        p.error("--settle must be a multiple of --every (the RSS is read between batches)")
    localhost_only()
    assert set(SEED000_DISTURBANCES) <= set(DISTURBANCE_PROFILES)
    design_text = args.design_file.read_text() if args.design_file else make_design_text()
    nodes = nominal_nodes()
    combos = [(law, d) for law in APA_LAWS for d in SEED000_DISTURBANCES]
    runs = [sweep_run(0, i // len(combos), law, disturbance, nodes, through=args.through)
            for i, (law, disturbance) in ((i, combos[i % len(combos)]) for i in range(args.runs))]
    batches = [runs[k:k + args.every] for k in range(0, len(runs), args.every)]
    cluster = None
    if args.dask:
        from uarm_control.campaign.execution import open_cluster, run_on_cluster
        cluster = open_cluster(workers=1)

        def run_batch(batch: list) -> list:
            return list(run_on_cluster(cluster, batch, design_text, lambda run: True))

        def rss() -> float:
            return float(next(iter(cluster.client.run(_collected_rss_mb).values())))
    else:
        def run_batch(batch: list) -> list:
            return [run_sweep_task(run, design_text) for run in batch]

        rss = _collected_rss_mb
    samples: list[tuple[int, float]] = [(0, rss())]
    baseline = None
    start = time.perf_counter()
    done = 0
    try:
        for batch in batches:
            for record in run_batch(batch):
                if not isinstance(record, dict):
                    sys.stderr.write(f"{record}\n")  # a RunError: the run produced no record
            done += len(batch)
            samples.append((done, rss()))
            if done == args.settle:
                baseline = samples[-1][1]
            sys.stderr.write(f"{done:5d} runs  RSS {samples[-1][1]:7.1f} MB  {time.perf_counter() - start:7.1f} s\n")
    finally:
        if cluster is not None:
            cluster.close()
    seconds = time.perf_counter() - start
    end = samples[-1][1]
    result = {"through": args.through, "in": "a Dask worker" if args.dask else "this process", "runs": args.runs,
              "rss_mb": [[n, round(m, 1)] for n, m in samples],
              "baseline_after_runs": args.settle, "baseline_mb": None if baseline is None else round(baseline, 1),
              "end_mb": round(end, 1),
              "growth_mb": None if baseline is None else round(end - baseline, 1),
              "growth_per_1000_runs_mb": None if baseline is None or args.runs <= args.settle
              else round((end - baseline) * 1000.0 / (args.runs - args.settle), 1),
              "runs_per_s": round(args.runs / seconds, 2), "target_growth_mb_per_1000": 10.0}
    emit(result, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
