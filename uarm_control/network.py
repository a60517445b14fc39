"""Where the nodes talk: this host only by default, the user's own settings respected (no rclpy).

Every entry point that creates DDS participants (the node executables, the in-process and
process harnesses behind ``study`` and ``pd_demo``, the benchmarks, the tests) calls
:func:`localhost_only` (or :func:`configure`) first. It decides from the environment, in this
order:

0. The environment is already configured (it names the shipped profile this order would pick,
   e.g. set by the parent process that started this one): left as it is.
1. ``FASTRTPS_DEFAULT_PROFILES_FILE`` (or ``FASTDDS_DEFAULT_PROFILES_FILE``) names a Fast DDS
   profile of the user's: it is kept. The discovery range is the user's
   (``ROS_AUTOMATIC_DISCOVERY_RANGE`` or ``ROS_LOCALHOST_ONLY=1``); if neither is given,
   ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (with ``UARM_NETWORK=open``: nothing is set).
2. ``UARM_NETWORK=open`` (a rig on another machine): the shipped ``fastdds_open.xml``, Fast DDS's
   default transports with the short lease below; the discovery range is the user's.
3. The user set ``ROS_AUTOMATIC_DISCOVERY_RANGE`` or ``ROS_LOCALHOST_ONLY=1``: kept as set.
   ``LOCALHOST`` (or ``ROS_LOCALHOST_ONLY=1``) takes the shipped ``fastdds_localhost.xml``;
   ``SUBNET``, ``SYSTEM_DEFAULT`` and ``OFF`` ask for more than this host, so they take
   ``fastdds_open.xml`` (the transports that range needs, the same lease).
4. Nothing set: ``fastdds_localhost.xml`` (UDPv4 on 127.0.0.1 and shared memory only) and
   ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``: discovery on those transports' subnet, i.e. this host.

Why 4 and not ``LOCALHOST``: measured here (``ss -uanp``), with ``LOCALHOST`` alone a participant
binds UDP sockets on 0.0.0.0 and on the machine's external address; with the profile and
``LOCALHOST`` it still opens one on 0.0.0.0 and one on the external address (rmw's localhost mode
adds them); with the profile and ``SUBNET`` every socket is on 127.0.0.1 (or the multicast group,
joined on loopback), and discovery between processes works. A user who sets ``LOCALHOST`` gets
ROS's own meaning of it, those sockets included.

Both shipped profiles give every participant a 2-s lease (Fast DDS's default is 20 s): a killed
peer leaves the ROS graph within 2 s, which is how a controller tells a dead plant from a slow one
(:mod:`uarm_control.laws.supervision`). With a profile of your own, your lease applies.

:func:`describe` says what was chosen and why, in one line; every node logs it at start-up.
"""
from __future__ import annotations

import os
from collections.abc import Mapping, MutableMapping
from dataclasses import dataclass
from pathlib import Path

__all__ = ["NETWORK_SWITCH", "FASTDDS_PROFILE", "FASTDDS_OPEN_PROFILE", "LOOPBACK", "NetworkSetup", "configure",
           "describe", "network_open", "localhost_only"]

#: Set to ``open`` to let DDS use the network.
NETWORK_SWITCH = "UARM_NETWORK"
#: The Fast DDS profile with localhost-only transports.
FASTDDS_PROFILE = Path(__file__).resolve().parent / "fastdds_localhost.xml"
#: The Fast DDS profile of ``UARM_NETWORK=open``: default transports, the same lease.
FASTDDS_OPEN_PROFILE = Path(__file__).resolve().parent / "fastdds_open.xml"
_SHIPPED = (FASTDDS_PROFILE, FASTDDS_OPEN_PROFILE)
#: The environment variables Fast DDS reads its profile file from (the first is what we set).
PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
RANGE_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
LOCALHOST_ONLY_VARIABLE = "ROS_LOCALHOST_ONLY"
LOCALHOST, SUBNET = "LOCALHOST", "SUBNET"

#: Where every non-DDS server of the package listens unless the network is open (Dask's scheduler,
#: workers and dashboard of ``sweep``).
LOOPBACK = "127.0.0.1"


@dataclass(frozen=True)
class NetworkSetup:
    """What :func:`configure` chose.

    Attributes
    ----------
    localhost
        DDS stays on this host (as far as the chosen settings say).
    profile
        The Fast DDS profile file in effect (``""``: Fast DDS's built-in defaults).
    discovery_range
        ``ROS_AUTOMATIC_DISCOVERY_RANGE`` in effect (``""``: unset; rmw's default, or
        ``ROS_LOCALHOST_ONLY``, applies).
    reason
        Who chose it: the user's settings or this package's defaults.
    """

    localhost: bool
    profile: str
    discovery_range: str
    reason: str


def network_open(environ: Mapping[str, str] | None = None) -> bool:
    """``UARM_NETWORK=open``: the user lets the package use the network."""
    environ = os.environ if environ is None else environ
    return environ.get(NETWORK_SWITCH, "").strip().lower() == "open"


def _own_profile(environ: Mapping[str, str]) -> str:
    for variable in PROFILE_VARIABLES:
        value = environ.get(variable, "")
        if value and Path(value).resolve() not in _SHIPPED:
            return value
    return ""


def _users_range(environ: Mapping[str, str]) -> str:
    """The discovery range the user asked for: theirs, ``LOCALHOST`` for ``ROS_LOCALHOST_ONLY=1``, or ``""``."""
    value = environ.get(RANGE_VARIABLE, "").strip().upper()
    if value:
        return value
    return LOCALHOST if environ.get(LOCALHOST_ONLY_VARIABLE, "").strip() == "1" else ""


def configure(environ: MutableMapping[str, str] | None = None) -> NetworkSetup:
    """Set the DDS environment as the module docstring says (before any rclpy context); what it chose."""
    environ = os.environ if environ is None else environ
    own, users, opened = _own_profile(environ), _users_range(environ), network_open(environ)
    shipped = environ.get(PROFILE_VARIABLES[0], "")
    if not own and shipped and Path(shipped).resolve() == (FASTDDS_OPEN_PROFILE if opened else FASTDDS_PROFILE):
        # configured already (this process before, or the parent that started it): as it is
        return NetworkSetup(not opened, shipped, environ.get(RANGE_VARIABLE, ""),
                            "set by uarm_control before (this process or its parent)")
    if own:
        if opened:
            return NetworkSetup(False, own, environ.get(RANGE_VARIABLE, ""), "your Fast DDS profile, UARM_NETWORK=open")
        if not users:
            environ[RANGE_VARIABLE] = LOCALHOST
            return NetworkSetup(True, own, LOCALHOST, "your Fast DDS profile; discovery range LOCALHOST by default")
        return NetworkSetup(users == LOCALHOST, own, environ.get(RANGE_VARIABLE, ""),
                            "your Fast DDS profile and discovery range")
    if opened:
        environ[PROFILE_VARIABLES[0]] = str(FASTDDS_OPEN_PROFILE)
        return NetworkSetup(False, str(FASTDDS_OPEN_PROFILE), environ.get(RANGE_VARIABLE, ""), "UARM_NETWORK=open")
    if users:
        profile = FASTDDS_PROFILE if users == LOCALHOST else FASTDDS_OPEN_PROFILE
        environ[PROFILE_VARIABLES[0]] = str(profile)
        return NetworkSetup(users == LOCALHOST, str(profile), environ.get(RANGE_VARIABLE, ""),
                            f"your {RANGE_VARIABLE if environ.get(RANGE_VARIABLE) else LOCALHOST_ONLY_VARIABLE}")
    environ[PROFILE_VARIABLES[0]] = str(FASTDDS_PROFILE)
    environ[RANGE_VARIABLE] = SUBNET
    return NetworkSetup(True, str(FASTDDS_PROFILE), SUBNET, "uarm_control's default: this host only")


def localhost_only(environ: MutableMapping[str, str] | None = None) -> bool:
    """:func:`configure`; whether DDS stays on this host."""
    return configure(environ).localhost


def describe(setup: NetworkSetup, environ: Mapping[str, str] | None = None) -> str:
    """One line for a log: ``network: this host only (Fast DDS profile fastdds_localhost.xml, ...)``."""
    environ = os.environ if environ is None else environ
    where = "this host only" if setup.localhost else "the network"
    profile = Path(setup.profile).name if Path(setup.profile).resolve() in _SHIPPED else setup.profile
    scope = setup.discovery_range or (f"{LOCALHOST_ONLY_VARIABLE}={environ.get(LOCALHOST_ONLY_VARIABLE)}"
                                      if environ.get(LOCALHOST_ONLY_VARIABLE) else "rmw default")
    domain = environ.get("ROS_DOMAIN_ID", "0") or "0"
    return (f"network: {where} (Fast DDS profile {profile or 'built-in'}, discovery range {scope}, "
            f"ROS_DOMAIN_ID {domain}: {setup.reason}; UARM_NETWORK=open or your own settings change it)")
