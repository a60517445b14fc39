"""``plant_sim`` as its own process, answered by a separate rclpy client; the shipped config files."""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from ros_helpers import LockstepProbe
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from uarm_control.contract import (
    CLOCK,
    DISTURBANCE,
    PLANT_NODE,
    RESET_SERVICE,
    brake_service,
    motor_service,
    params_for,
)
from uarm_control.harness.processes import stop_process
from uarm_control.nodes.common import RELIABLE_QOS, ns_from_stamp, stamped_array
from uarm_control.sim.parameters import plant_parameter_specs

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"


def console_script(name: str) -> Path:
    """The installed console script (``pip install`` puts it next to the interpreter)."""
    path = Path(sys.executable).parent / name
    assert path.exists(), f"{name} is not installed next to {sys.executable}; run 'python3 run.py test'"
    return path


def start_plant(domain_id: int, *ros_args: str) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    return subprocess.Popen([str(console_script("plant_sim")), "--ros-args", *ros_args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop(process: subprocess.Popen) -> tuple[int, str]:
    return stop_process(process, timeout=15), process.stdout.read()


def test_plant_sim_process_answers_every_topic_and_service(domain_id, harness):
    plant = start_plant(domain_id, "--params-file", str(CONFIG / "plant.yaml"))
    try:
        probe = harness.add(LockstepProbe(harness.context, lambda s: [0.2, 5.0, -0.1]))
        clocks: list[Clock] = []
        probe.create_subscription(Clock, CLOCK, clocks.append, RELIABLE_QOS)
        disturbance = probe.create_publisher(Float64MultiArray, DISTURBANCE, RELIABLE_QOS)
        assert harness.spin_until(lambda: len(probe.states) > 100 and clocks, 30), "no lockstep progress"
        first, last = probe.states[0], probe.states[-1]
        assert list(first.name) == ["joint1", "joint2", "joint3"]
        assert (ns_from_stamp(last.header.stamp) - ns_from_stamp(first.header.stamp)
                == 1_000_000 * (len(probe.states) - 1))
        assert last.effort[1] == 0.0 and last.effort[0] == 0.2  # APA: joint 2 passive
        assert last.position[2] == 0.0  # joint 3 braked by the config file
        assert {ns_from_stamp(c.clock) for c in clocks} <= {ns_from_stamp(s.header.stamp) for s in probe.states}

        # an unstamped disturbance on joint 2 is applied and held: the passive joint starts to move
        q2 = last.position[1]
        disturbance.publish(stamped_array([0.0, 0.3, 0.0]))
        n = len(probe.states)
        assert harness.spin_until(lambda: len(probe.states) > n + 200, 30)
        assert abs(probe.states[-1].position[1] - q2) > 1e-3

        for joint in ("joint1", "joint2", "joint3"):
            brake = probe.create_client(SetBool, brake_service(joint))
            motor = probe.create_client(SetBool, motor_service(joint))
            for data in (True, False):
                response = harness.call(brake, SetBool.Request(data=data), timeout=20)
                assert response.success, response.message
                assert joint in response.message and ("engaged" if data else "released") in response.message
            for data in (False, True):
                response = harness.call(motor, SetBool.Request(data=data), timeout=20)
                assert response.success, response.message
        reset = harness.call(probe.create_client(Trigger, RESET_SERVICE), Trigger.Request(), timeout=20)
        assert reset.success
        probe.gate.forget()
        probe.policy = lambda s: None
        assert harness.spin_until(lambda: ns_from_stamp(probe.states[-1].header.stamp) == 0, 20)
        assert probe.states[-1].position[2] == 0.0
    finally:
        code, output = stop(plant)
    assert code == 0, output
    assert "uarm2 rig, configuration APA, mode lockstep" in output


def test_plant_sim_rejects_bad_parameters_clearly(domain_id):
    plant = start_plant(domain_id, "-p", "configuration:=APX")
    code, output = stop(plant) if plant.wait(timeout=30) is None else (plant.returncode, plant.stdout.read())
    assert code != 0
    assert "configuration 'APX' must have 3 letters" in output


@pytest.mark.parametrize("config_file, model", [("plant.yaml", "uarm2"), ("plant_chen2link.yaml", "chen2link"),
                                                ("plant_flexible_joint.yaml", "flexible_joint")])
def test_config_files_use_declared_parameters(config_file, model):
    """Every key in the shipped params files is a parameter of uarm_plant with the same type;
    config/plant.yaml equals the code defaults except the experiment's joint 3 brake."""
    params = params_for(yaml.safe_load((CONFIG / config_file).read_text()), PLANT_NODE)
    specs = {spec.name: spec.default for spec in plant_parameter_specs(model)}
    specs["model"] = "uarm2"
    for name, value in params.items():
        assert name in specs, f"{config_file}: {name} is not a parameter of uarm_plant"
        assert type(value) is type(specs[name]) or (isinstance(value, list) and isinstance(specs[name], list)), name
    assert params["model"] == model
    if model == "uarm2":
        differing = {k for k, v in params.items() if k != "model" and v != specs[k]
                     and not (isinstance(v, float) and math.isclose(v, specs[k]))}
        assert differing == {"brakes_engaged"}, differing
