"""Promises of README, docs and INTERFACES.md that no other test exercised (issue 25.6).

Each test names the promise it checks. Wall-clock waits are upper bounds (however long a loaded
machine takes, up to the timeout); what is asserted is in plant time or in counts.
"""
from __future__ import annotations

import configparser
import json
import subprocess
import sys
import time
from pathlib import Path
from xml.etree import ElementTree

import pytest
from rclpy.node import Node
from ros_helpers import LockstepProbe
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from uarm_control import network
from uarm_control.contract import COMMANDS, DISTURBANCE, JOINT_STATES, START_SERVICE, Phase
from uarm_control.harness.inprocess import overrides
from uarm_control.laws.disturbances import GatedDisturbance
from uarm_control.nodes.common import RELIABLE_QOS, ns_from_stamp, stamped_array
from uarm_control.nodes.controller import ControllerNode
from uarm_control.nodes.plant import PlantNode

ROOT = Path(__file__).resolve().parents[1]
JOINTS = ("joint1", "joint2", "joint3")


def _plant(harness, **parameters) -> PlantNode:
    return harness.add(PlantNode(context=harness.context, parameter_overrides=overrides(parameters)))


# -- controller --------------------------------------------------------------------------------------
def test_autostart_false_waits_for_the_start_service_then_runs(harness):
    """README: ``autostart:=false`` holds the controller idle (no command, the plant does not step in
    lockstep) until ``/uarm/controller/start`` is called."""
    plant = _plant(harness, brakes_engaged="joint3")
    controller = harness.add(ControllerNode(context=harness.context, parameter_overrides=overrides(
        {"autostart": False})))
    caller = harness.add(Node("caller", context=harness.context))
    start = caller.create_client(Trigger, START_SERVICE)
    assert start.wait_for_service(timeout_sec=10)
    harness.spin_for(0.5)
    assert controller.program.phase == Phase.IDLE and plant.steps_taken == 0
    answer = harness.call(start, Trigger.Request())
    assert answer.success, answer.message
    assert harness.spin_until(lambda: plant.steps_taken >= 100, 30), plant.steps_taken
    assert controller.program.phase == Phase.PHASE1


def test_hold_after_done_false_ends_a_lockstep_run_at_the_final_time(harness):
    """``hold_after_done:=false``: from T_f on the controller stops answering, so a lockstep plant stops
    at the final time, its state there unanswered (a shorter schedule than the seed's)."""
    plant = _plant(harness, brakes_engaged="joint3")
    schedule = {"switch_time": 0.6, "phase1_duration": 0.5, "phase2_end": 1.5, "final_time": 1.6}
    controller = harness.add(ControllerNode(context=harness.context, parameter_overrides=overrides(
        {**schedule, "hold_after_done": False})))
    assert harness.spin_until(lambda: controller.program.phase == Phase.DONE, 60)
    harness.spin_for(0.5)
    steps = plant.steps_taken
    harness.spin_for(0.5)
    assert plant.steps_taken == steps  # nothing answers the state after T_f
    assert plant.sim.time == pytest.approx(1.6, abs=1e-9)


# -- plant ------------------------------------------------------------------------------------------
def test_max_command_ratio_rejects_commands_beyond_it(harness):
    """``max_command_ratio`` (default 10): a command beyond ratio × torque limit is rejected and
    counted; one within it is applied (saturated by the drive at the limit)."""
    plant = _plant(harness, configuration="AAA", max_command_ratio=2.0)
    limit = float(plant.sim.torque_limit[0])
    node = harness.add(Node("sender", context=harness.context))
    pub = node.create_publisher(Float64MultiArray, COMMANDS, RELIABLE_QOS)
    assert harness.spin_until(lambda: pub.get_subscription_count() > 0, 10)
    pub.publish(Float64MultiArray(data=[2.5 * limit, 0.0, 0.0]))
    assert harness.spin_until(lambda: plant.rejected[COMMANDS] == 1, 10)
    assert plant.steps_taken == 0
    pub.publish(Float64MultiArray(data=[1.5 * limit, 0.0, 0.0]))
    assert harness.spin_until(lambda: plant.steps_taken == 1, 10)
    assert plant.sim.measurement().effort[0] == pytest.approx(limit)
    assert plant.rejected[COMMANDS] == 1


def test_wait_for_disturbance_false_steps_on_the_command_alone(harness):
    """``wait_for_disturbance:=false``: once a stamped disturbance was seen the plant does not wait for
    the next one; it steps on each command with the disturbance it holds."""
    plant = _plant(harness, configuration="AAA", wait_for_disturbance=False)
    node = harness.add(Node("disturber", context=harness.context))
    dist = node.create_publisher(Float64MultiArray, DISTURBANCE, RELIABLE_QOS)
    probe = harness.add(LockstepProbe(harness.context, lambda s: [0.1, 0.0, 0.0]))
    assert harness.spin_until(lambda: dist.get_subscription_count() > 0 and probe.states, 10)
    dist.publish(stamped_array([0.2, 0.0, 0.0], 0))  # the answer to state 0 only
    assert harness.spin_until(lambda: plant.steps_taken >= 50, 30), plant.steps_taken
    stamps = [ns_from_stamp(s.header.stamp) for s in probe.states]
    assert stamps[:50] == [k * 1_000_000 for k in range(50)]


def test_republish_period_sets_how_often_a_waiting_state_is_sent_again(harness):
    """``republish_period`` (s of wall time): a lockstep plant nobody answers sends its state again
    at most once per period, each time with the same stamp."""
    _plant(harness, republish_period=0.2)
    listener = harness.add(Node("listener", context=harness.context))
    states: list[JointState] = []
    listener.create_subscription(JointState, JOINT_STATES, states.append, RELIABLE_QOS)
    assert harness.spin_until(lambda: states, 10)
    first, start = len(states), time.monotonic()
    assert harness.spin_until(lambda: len(states) >= first + 3, 30)
    elapsed = time.monotonic() - start
    assert {ns_from_stamp(s.header.stamp) for s in states} == {0}
    assert len(states) - first <= elapsed / 0.2 + 1  # never faster than the period


# -- disturbance ---------------------------------------------------------------------------------------
def test_the_square_profile_on_several_joints():
    """Seed 001's square wave (amplitude A, positive half first) on ``joint:=joint1,joint3``, zero on
    the others and once the gate closes."""
    d = GatedDisturbance("square", "joint1, joint3", JOINTS, active_until=10.0, square_amplitude=3.0,
                         square_period=2.0)
    for t, value in ((0.0, 3.0), (0.5, 3.0), (0.999, 3.0), (1.0, -3.0), (1.5, -3.0), (2.25, 3.0), (9.5, -3.0)):
        assert d.at(t) == [value, 0.0, value], t
    assert d.at(10.0) == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="joint4"):
        GatedDisturbance("square", "joint1,joint4", JOINTS)


# -- network -------------------------------------------------------------------------------------------
def test_uarm_network_open_and_a_users_own_fast_dds_profile():
    """README, *Network*: by default the shipped localhost profile; ``UARM_NETWORK=open`` the shipped
    open profile and the user's discovery range; a user's own profile is kept, with the discovery
    range left to the user if set (else LOCALHOST), and with ``UARM_NETWORK=open`` nothing is set."""
    env: dict[str, str] = {}
    assert network.localhost_only(env) is True
    assert Path(env["FASTRTPS_DEFAULT_PROFILES_FILE"]).name == "fastdds_localhost.xml"
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    child = dict(env)  # a process this one starts inherits it, and keeps it as it is
    assert network.localhost_only(child) is True and child == env
    env = {"UARM_NETWORK": "open", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    assert network.localhost_only(env) is False
    assert Path(env["FASTRTPS_DEFAULT_PROFILES_FILE"]).name == "fastdds_open.xml"
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    own = str(ROOT / "README.md")  # any path that is not a shipped profile
    env = {"FASTRTPS_DEFAULT_PROFILES_FILE": own}
    assert network.localhost_only(env) is True
    assert env == {"FASTRTPS_DEFAULT_PROFILES_FILE": own, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    env = {"FASTDDS_DEFAULT_PROFILES_FILE": own}  # Fast DDS's newer name for it
    assert network.localhost_only(env) is True and "FASTRTPS_DEFAULT_PROFILES_FILE" not in env
    env = {"FASTRTPS_DEFAULT_PROFILES_FILE": own, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}
    network.localhost_only(env)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    env = {"FASTRTPS_DEFAULT_PROFILES_FILE": own, "UARM_NETWORK": "open"}
    assert network.localhost_only(env) is False and env == {"FASTRTPS_DEFAULT_PROFILES_FILE": own,
                                                            "UARM_NETWORK": "open"}


@pytest.mark.parametrize("users, localhost, profile", [
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}, True, "fastdds_localhost.xml"),
    ({"ROS_LOCALHOST_ONLY": "1"}, True, "fastdds_localhost.xml"),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, False, "fastdds_open.xml"),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}, False, "fastdds_open.xml"),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}, False, "fastdds_open.xml"),
], ids=lambda v: "-".join(f"{k}={x}" for k, x in v.items()) if isinstance(v, dict) else str(v))
def test_a_users_discovery_range_is_kept_and_reported(users, localhost, profile):
    """issue 22: a user's ROS_AUTOMATIC_DISCOVERY_RANGE / ROS_LOCALHOST_ONLY is never overridden
    (LOCALHOST used to become SUBNET); the shipped profile that suits it gives the short lease;
    the one-line report names the range and who chose it."""
    env = dict(users)
    setup = network.configure(env)
    assert setup.localhost is localhost
    assert {k: env[k] for k in users} == users  # as the user set it
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE" not in env or env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == users.get(
        "ROS_AUTOMATIC_DISCOVERY_RANGE")
    assert Path(env["FASTRTPS_DEFAULT_PROFILES_FILE"]).name == profile
    line = network.describe(setup, env)
    assert line.startswith("network: this host only" if localhost else "network: the network")
    assert profile in line and "your ROS_" in line
    assert (users.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "ROS_LOCALHOST_ONLY=1") in line
    default = network.describe(network.configure({}), {})
    assert "discovery range SUBNET" in default and "uarm_control's default" in default


def test_the_shipped_profiles_lease():
    # both shipped profiles: the 2-s participant lease, announced every 0.5 s, that lets the
    # supervision call a killed plant dead soon after (assumptions C10); localhost: 127.0.0.1 only
    ns = {"dds": "http://www.eprosima.com"}
    for name in ("fastdds_localhost.xml", "fastdds_open.xml"):
        root = ElementTree.parse(ROOT / "uarm_control" / name).getroot()
        discovery = root.find(".//dds:participant/dds:rtps/dds:builtin/dds:discovery_config", ns)

        def seconds(tag, discovery=discovery):
            element = discovery.find(f"dds:{tag}", ns)
            return (int(element.findtext("dds:sec", namespaces=ns))
                    + int(element.findtext("dds:nanosec", namespaces=ns)) * 1e-9)
        assert (seconds("leaseDuration"), seconds("leaseAnnouncement")) == (2.0, 0.5), name
        assert root.find(".//dds:participant", ns).get("is_default_profile") == "true", name
    local = ElementTree.parse(ROOT / "uarm_control" / "fastdds_localhost.xml").getroot()
    assert [a.text for a in local.iter("{http://www.eprosima.com}address")] == ["127.0.0.1"]


# -- package layout (INTERFACES.md, *Package*) ------------------------------------------------------------
def test_the_package_layout_of_the_contract():
    assert (ROOT / "resource" / "uarm_control").is_file()
    for path in ("setup.py", "setup.cfg", "package.xml", "uarm_control/__init__.py", "test", "config"):
        assert (ROOT / path).exists(), path
    package = ElementTree.parse(ROOT / "package.xml").getroot()
    assert package.get("format") == "3" and package.findtext("name") == "uarm_control"
    assert package.find("export").findtext("build_type") == "ament_python"
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    assert cfg["develop"]["script_dir"] == "$base/lib/uarm_control"
    assert cfg["install"]["install_scripts"] == "$base/lib/uarm_control"
    setup = (ROOT / "setup.py").read_text()
    assert 'PACKAGE = "uarm_control"' in setup
    for entry in ('("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"])',
                  '(f"share/{PACKAGE}", ["package.xml"])'):
        assert entry in setup, entry


# -- pd_demo -----------------------------------------------------------------------------------------
def test_pd_demo_holds_joint_2_by_its_brake_and_reaches_the_targets(domain_id):
    """README: ``pd_demo`` (``python3 run.py demo``) runs the plant and a PD client in lockstep with
    joint 2 braked: joints 1 and 3 reach seed 000's targets within 1°, joint 2 does not move, and
    the plant takes exactly ``duration × rate`` steps of PD control."""
    done = subprocess.run([str(Path(sys.executable).parent / "pd_demo"), "--duration", "2", "--ideal",
                           "--domain-id", str(domain_id)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout[: done.stdout.rindex("}") + 1])
    assert summary["lockstep_steps"] == 2000
    assert summary["joint2_held_deg"] == 0.0
    assert max(abs(v) for v in summary["errors_deg"].values()) < 1.0
    assert "demo ok: joints 1 and 3 reached their targets within 1 deg" in done.stdout
