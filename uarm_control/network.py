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
and discovery between processes works. ``UARM_NETWORK=open`` leaves the environment alone (a rig
on another machine); a user's own profile file is respected.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import MutableMapping

__all__ = ["NETWORK_SWITCH", "FASTDDS_PROFILE", "localhost_only"]

#: Set to ``open`` to let DDS use the network.
NETWORK_SWITCH = "UARM_NETWORK"
#: The Fast DDS profile with localhost-only transports.
FASTDDS_PROFILE = Path(__file__).resolve().parent / "fastdds_localhost.xml"


def localhost_only(environ: MutableMapping[str, str] | None = None) -> bool:
    """Restrict DDS to this host (see the module docstring); returns whether it did."""
    environ = os.environ if environ is None else environ
    if environ.get(NETWORK_SWITCH, "").strip().lower() == "open":
        return False
    own = environ.get("FASTRTPS_DEFAULT_PROFILES_FILE")
    if own and Path(own).resolve() != FASTDDS_PROFILE:
        environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # the user's transports
        return True
    environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(FASTDDS_PROFILE)
    environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    return True
