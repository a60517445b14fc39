"""Test isolation and shared fixtures.

- Every test that touches ROS gets its own ROS_DOMAIN_ID on localhost only. Domain ids are claimed
  with an advisory file lock (released when the test ends or its process dies), so concurrent test
  runs on this machine never share a domain.
- ``design_file``: seed 000's robust controllers, designed once per session.
- ``busy_load``: busy-loop processes that a test starts and stops itself (a machine under load);
  ``pytest --busy N`` runs the whole suite beside N of them.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from contextlib import contextmanager
from typing import Iterator

import pytest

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


@pytest.fixture(scope="session", autouse=True)
def suite_under_load(request):
    """``--busy N``: N busy-loop processes for the whole session."""
    count = request.config.getoption("--busy")
    if not count:
        yield []
        return
    with busy_processes(count, seconds=4 * 3600) as pids:
        yield pids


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
def design_file(tmp_path_factory):
    """Seed 000's eight robust controllers (``design --no-lmi``), designed once per session."""
    from uarm_control.cli.design import main

    path = tmp_path_factory.mktemp("design") / "design.json"
    assert main(["--json", str(path), "--no-lmi", "-q"]) == 0
    return path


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
