"""Test isolation: every test that touches ROS gets its own ROS_DOMAIN_ID on localhost only.

Domain ids are claimed with an advisory file lock (released when the test ends or its process
dies), so concurrent test runs on this machine never share a domain.
"""
from __future__ import annotations

import os

import pytest

from uarm_control import kernels
from uarm_control.harness.domain import private_domain
from uarm_control.network import localhost_only

# Must be set before any rclpy context is initialised: DDS stays on this host (uarm_control.network).
os.environ.pop("ROS_STATIC_PEERS", None)
os.environ.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
localhost_only()


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    """Load the numba kernels once before any test (compiling them into numba's on-disk cache on a
    fresh clone, 8–10 s here), so node processes started by tests load them instead of each compiling."""
    kernels.warm_up()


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
