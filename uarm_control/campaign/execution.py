"""The sweep on Dask distributed: a cluster (a ``LocalCluster`` or an existing scheduler), one task
per run, results handed back as they finish.

Every worker runs its tasks with one thread, in its own process: a ``LocalCluster``'s worker
processes are started by their nannies with ``multiprocessing``'s *spawn* method (Dask's default,
``distributed.worker.multiprocessing-method``), so no process that holds DDS threads is ever
forked, and a run needs no child process of its own (Dask's worker processes are daemonic and
could not start one without ``distributed.worker.daemon: false``). Each task claims a ROS domain
of its own for its nodes (``harness.domain``: a lock file per domain id on each machine), so
concurrent runs on one machine never see each other's topics. On an existing cluster start the
workers with ``dask worker ADDRESS --nthreads 1`` (several threads would only take turns:
``task`` holds a lock per process).
"""
from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import dask
from distributed import Client, LocalCluster, as_completed, get_worker

from ..errors import UarmError
from ..network import LOOPBACK, network_open
from .task import SweepRun, run_sweep_task

__all__ = ["Cluster", "open_cluster", "run_on_cluster", "RunError"]

#: Port of the local cluster's dashboard (Dask's default).
DASHBOARD_PORT = 8787
#: Dask priority of a checked run (higher runs first; every other run has 0).
CHECKED_PRIORITY = 1
#: Dask's setting of the workers' statistical profiler, as an environment variable: the local
#: workers run without the profiler unless it is set (to ``True``). The profiler keeps its samples
#: of the last ``distributed.admin.low-level-log-length`` (1 000) one-second cycles, which grew a
#: worker by ≈ 0.16 MB a run through the nodes (+9.7 MB over 60 runs; without it +0.6 MB), up to
#: ~100 MB. (A nanny hands its own configuration to its worker: it is set here, not in the worker's
#: environment.)
PROFILER_VARIABLE = "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED"
#: Environment of the local workers: one BLAS thread each (the cores are the workers').
WORKER_ENVIRONMENT = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                      "NUMBA_NUM_THREADS": "1"}


@dataclass
class Cluster:
    """A connected client and, for a local cluster, the cluster it started."""

    client: Client
    local: LocalCluster | None
    workers: int

    @property
    def dashboard(self) -> str:
        """The Dask dashboard's address (``""`` if the scheduler serves none)."""
        try:
            return str(self.client.dashboard_link or "")
        except (KeyError, AttributeError):
            return ""

    def close(self) -> None:
        self.client.close()
        if self.local is not None:
            self.local.close()


def open_cluster(scheduler: str | None = None, workers: int | None = None,
                 dashboard_address: str | None = None) -> Cluster:
    """Connect to ``scheduler`` (``tcp://host:8786``) or start a ``LocalCluster`` of ``workers``
    single-threaded worker processes (default: one per core), without Dask's statistical profiler
    unless :data:`PROFILER_VARIABLE` is set (its history grows a worker by ≈ 0.16 MB a run). The
    local cluster's scheduler, workers and dashboard (``dashboard_address``, default port 8787)
    listen on loopback only unless ``UARM_NETWORK=open`` (:mod:`uarm_control.network`).

    Raises
    ------
    OSError
        The scheduler cannot be reached (Dask's own timeout).
    """
    if scheduler:
        client = Client(scheduler, timeout="20s")
        count = len(client.scheduler_info(n_workers=-1)["workers"]) if workers is None else workers
        return Cluster(client, None, count)
    count = workers or os.cpu_count() or 1
    # spawn, whatever the user's Dask configuration says: a worker process starts clean
    dask.config.set({"distributed.worker.multiprocessing-method": "spawn"})
    if PROFILER_VARIABLE not in os.environ:
        dask.config.set({"distributed.worker.profile.enabled": False})
    host = None if network_open() else LOOPBACK
    if dashboard_address is None:
        dashboard_address = f"{host or ''}:{DASHBOARD_PORT}"
    local = LocalCluster(n_workers=count, threads_per_worker=1, processes=True, host=host,
                         dashboard_address=dashboard_address, silence_logs=logging.WARNING, env=WORKER_ENVIRONMENT)
    return Cluster(Client(local), local, count)


class RunError(UarmError, RuntimeError):
    """A run that produced no record (it timed out, its worker died, ...): the sweep keeps nothing
    of it, so the same command again retries it."""

    def __init__(self, run: SweepRun, cause: BaseException) -> None:
        super().__init__(f"{run.label}: {type(cause).__name__}: {cause}")
        self.run, self.cause = run, cause


def _task(run: SweepRun, design_text: str) -> dict[str, Any]:
    """The task Dask runs: the run, and the address of the worker that ran it."""
    record = run_sweep_task(run, design_text)
    record["worker"] = get_worker().address
    return record


def run_on_cluster(cluster: Cluster, runs: Iterable[SweepRun], design_text: str,
                   needs_design: Callable[[SweepRun], bool]) -> Iterator[dict[str, Any] | RunError]:
    """Submit one task per run and yield each record as it arrives (a :class:`RunError` for a run
    that failed to produce one), in completion order.

    ``design_text`` (the design file's content) is scattered to the workers once and handed to
    the runs that need it (``needs_design``: every law but ``ct``). Checked runs (``run.check``: also
    through the nodes, about 50 times longer than a direct run) are scheduled first, so the short
    runs fill in behind them instead of a long one running alone at the end.
    """
    client = cluster.client
    runs = list(runs)
    futures: dict[Any, SweepRun] = {}
    design = client.scatter(design_text, broadcast=True, hash=False) if any(map(needs_design, runs)) else ""
    for run in runs:  # the long runs first (a checked run goes through the nodes too): no idle worker at the end
        futures[client.submit(_task, run, design if needs_design(run) else "", pure=False,
                              priority=CHECKED_PRIORITY if run.check else 0)] = run
    for future in as_completed(list(futures)):
        run = futures.pop(future)
        try:
            yield future.result()
        except Exception as error:  # noqa: BLE001 - any failure of one run is reported, the sweep goes on
            yield RunError(run, error)
        finally:
            future.release()
