"""Test isolation and shared fixtures.

- Every test that touches ROS gets its own ROS_DOMAIN_ID on localhost only. Domain ids are claimed
  with an advisory file lock (released when the test ends or its process dies), so concurrent test
  runs on this machine never share a domain.
- ``design_file``: seed 000's robust controllers, designed once per test run and shared by the
  pytest-xdist workers (``_shared``).
- ``busy_load``: busy-loop processes that a test starts and stops itself (a machine under load);
  ``pytest --busy N`` runs the whole suite beside N of them.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from _shared import CACHE_ENV

from uarm_control import kernels
from uarm_control.harness.domain import private_domain
from uarm_control.network import localhost_only

# Must be set before any rclpy context is initialised: DDS stays on this host (uarm_control.network).
os.environ.pop("ROS_STATIC_PEERS", None)
os.environ.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
localhost_only()

#: A busy loop that ends by itself at an absolute time (a process the test forgets cannot outlive it long).
_BUSY = "import sys, time\nend = float(sys.argv[1])\nwhile time.time() < end:\n    pass\n"


@contextmanager
def busy_processes(count: int, seconds: float = 900.0) -> Iterator[list[int]]:
    """``count`` processes that each keep a core busy, for at most ``seconds``; killed by pid on exit."""
    end = time.time() + seconds
    processes = [subprocess.Popen([sys.executable, "-c", _BUSY, repr(end)]) for _ in range(count)]
    try:
        yield [p.pid for p in processes]
    finally:
        for process in processes:
            process.kill()
        for process in processes:
            process.wait()


def pytest_addoption(parser):
    parser.addoption("--busy", type=int, default=0, metavar="N",
                     help="run the suite beside N busy-loop processes (a loaded machine)")


def _is_worker(config) -> bool:
    return hasattr(config, "workerinput")


def pytest_configure(config):
    """In the controlling process (not in xdist workers, which inherit both): the shared directory
    of ``_shared`` and, with ``--busy N``, the N busy processes for the whole run."""
    if _is_worker(config):
        return
    kernels.warm_up()  # compiled into numba's on-disk cache once, before the workers start and load it
    shared = tempfile.mkdtemp(prefix="uarm_test_shared_")
    os.environ[CACHE_ENV] = shared
    config._uarm_shared = shared
    count = config.getoption("--busy")
    if count:
        config._uarm_busy = busy_processes(count, seconds=4 * 3600)
        config._uarm_busy.__enter__()


def pytest_unconfigure(config):
    if _is_worker(config):
        return
    busy = getattr(config, "_uarm_busy", None)
    if busy is not None:
        busy.__exit__(None, None, None)
    shared = getattr(config, "_uarm_shared", None)
    if shared:
        shutil.rmtree(shared, ignore_errors=True)


@pytest.fixture
def busy_load():
    """Six busy-loop processes for the test (2 cores here: a load of about 6–8)."""
    with busy_processes(6) as pids:
        yield pids


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    """Load the numba kernels once before any test (compiling them into numba's on-disk cache on a
    fresh clone, 8–10 s here), so node processes started by tests load them instead of each compiling."""
    kernels.warm_up()


@pytest.fixture(scope="session")
def design_file():
    """Seed 000's eight robust controllers (``design --json``, LMI cross-check included), designed
    once per test run whatever the number of workers (``_synthesis_common.design_path``)."""
    from _synthesis_common import design_path

    return design_path()


@pytest.fixture
def domain_id():
    """A ROS_DOMAIN_ID no other test on this machine is using right now."""
    with private_domain() as domain:
        yield domain


@pytest.fixture
def ros_context(domain_id):
    """An initialised rclpy Context on the test's own domain, shut down afterwards."""
    from rclpy.context import Context

    context = Context()
    context.init(domain_id=domain_id)
    try:
        yield context
    finally:
        context.try_shutdown()


@pytest.fixture
def harness(ros_context):
    """Nodes on one executor of the test's own context (``ros_helpers.Harness``), closed afterwards."""
    from ros_helpers import Harness

    h = Harness(ros_context)
    yield h
    h.close()
