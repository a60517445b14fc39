"""Where the nodes talk: this host only, unless the user opens it (no rclpy).

Every entry point that creates DDS participants (the node executables, the in-process and
process harnesses behind ``study`` and ``pd_demo``, the benchmarks, the tests) calls
:func:`localhost_only` first. Unless ``FASTRTPS_DEFAULT_PROFILES_FILE`` is already set to another
file it sets

- ``FASTRTPS_DEFAULT_PROFILES_FILE`` to the shipped ``fastdds_localhost.xml``: Fast DDS's only
  transports are UDPv4 restricted to 127.0.0.1 and shared memory;
- ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``: discovery on those transports' subnet, i.e. this host.

Measured here (``ss -uanp``): with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` alone a participant
binds UDP sockets on 0.0.0.0 and on the machine's external address; with the profile and LOCALHOST
it still opens one on 0.0.0.0 and one on the external address (rmw's localhost mode adds them); with
the profile and SUBNET every socket is on 127.0.0.1 (or the multicast group, joined on loopback),
and discovery between processes works. ``UARM_NETWORK=open`` (a rig on another machine) sets only the
profile ``fastdds_open.xml``: Fast DDS's default transports with the same short participant lease.
A user's own profile file is respected either way.

Both shipped profiles give every participant a 2-s lease (Fast DDS's default is 20 s): a killed
peer leaves the ROS graph within 2 s, which is how a controller tells a dead plant from a slow one
(:mod:`uarm_control.laws.supervision`). With a profile of your own, your lease applies.
"""
from __future__ import annotations

import os
from collections.abc import Mapping, MutableMapping
from pathlib import Path

__all__ = ["NETWORK_SWITCH", "FASTDDS_PROFILE", "FASTDDS_OPEN_PROFILE", "LOOPBACK", "network_open", "localhost_only"]

#: Set to ``open`` to let DDS use the network.
NETWORK_SWITCH = "UARM_NETWORK"
#: The Fast DDS profile with localhost-only transports.
FASTDDS_PROFILE = Path(__file__).resolve().parent / "fastdds_localhost.xml"
#: The Fast DDS profile of ``UARM_NETWORK=open``: default transports, the same lease.
FASTDDS_OPEN_PROFILE = Path(__file__).resolve().parent / "fastdds_open.xml"
_SHIPPED = (FASTDDS_PROFILE, FASTDDS_OPEN_PROFILE)


#: Where every non-DDS server of the package listens unless the network is open (Dask's scheduler,
#: workers and dashboard of ``sweep``).
LOOPBACK = "127.0.0.1"


def network_open(environ: Mapping[str, str] | None = None) -> bool:
    """``UARM_NETWORK=open``: the user lets the package use the network."""
    environ = os.environ if environ is None else environ
    return environ.get(NETWORK_SWITCH, "").strip().lower() == "open"


def localhost_only(environ: MutableMapping[str, str] | None = None) -> bool:
    """Restrict DDS to this host (see the module docstring); returns whether it did."""
    environ = os.environ if environ is None else environ
    own = environ.get("FASTRTPS_DEFAULT_PROFILES_FILE")
    if own and Path(own).resolve() not in _SHIPPED:
        if network_open(environ):
            return False
        environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # the user's transports
        return True
    if network_open(environ):
        environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(FASTDDS_OPEN_PROFILE)
        return False
    environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(FASTDDS_PROFILE)
    environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    return True
