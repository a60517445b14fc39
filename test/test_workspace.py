"""The package in a ROS 2 workspace (issue 22): ``colcon build`` (colcon from the registry) of the
source tree in a scratch workspace installs the executables, launch files, URDF, RViz config and
params files under ``install/uarm_control``; the installed plant, disturbance and controller run a
lockstep experiment under ``-r __ns:=/rig2`` with the installed params files (brakes engaged:
joint3), with their topics and services under ``/rig2``, and Ctrl-C (SIGINT to their process
groups) stops each with status 0 and no traceback."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ros_helpers import Harness, stamp_seconds
from sensor_msgs.msg import JointState

from uarm_control import contract
from uarm_control.nodes.common import LATEST_QOS

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "uarm_control"
#: Every console script of setup.py (the nodes' and the tools').
EXECUTABLES = (*contract.EXECUTABLES.values(), "design", "score", "study", "calibrate", "sweep", "pd_demo")
SHARED = ("package.xml", "launch/experiment.launch.py", "launch/rig.launch.py", "urdf/uarm2.urdf", "rviz/uarm2.rviz",
          "config/plant.yaml", "config/plant_calibrated.yaml", "config/controller.yaml", "config/disturbance.yaml")


def _source_files() -> list[str]:
    """The files of the source tree a clone would have (tracked, or new and not ignored)."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, check=True,
                            capture_output=True, text=True).stdout.split()
    return [name for name in listed if (ROOT / name).is_file()]


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    """``~/ws`` with the package in ``src/``, built by ``colcon build`` as README says."""
    ws = tmp_path_factory.mktemp("ws")
    for name in _source_files():
        target = ws / "src" / PACKAGE / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, target)
    colcon = Path(sys.executable).parent / "colcon"
    listed = subprocess.run([str(colcon), "list"], cwd=ws, capture_output=True, text=True, check=True).stdout
    assert listed.split() == [PACKAGE, f"src/{PACKAGE}", "(ros.ament_python)"], listed
    build = subprocess.run([str(colcon), "build"], cwd=ws, capture_output=True, text=True)
    assert build.returncode == 0, build.stdout + build.stderr
    return ws


def test_colcon_installs_the_executables_and_the_ros_files(workspace):
    prefix = workspace / "install" / PACKAGE
    for name in EXECUTABLES:
        assert (prefix / "lib" / PACKAGE / name).is_file(), name  # where ros2 run looks
    for name in SHARED:
        installed = prefix / "share" / PACKAGE / name
        assert installed.read_bytes() == (ROOT / name).read_bytes(), name
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE).is_file()
    assert (workspace / "install" / "setup.bash").is_file()
    # with the workspace sourced, Python imports the installed package, not the source tree
    where = _in_workspace(workspace, "python3 -c 'import uarm_control; print(uarm_control.__file__)'")
    assert where.stdout.strip().startswith(str(prefix)), where.stdout + where.stderr


def _in_workspace(ws: Path, command: str, **kwargs) -> subprocess.CompletedProcess:
    # the venv's python3 first on PATH, as an activated venv (or a ROS install's python3) has it
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ.get('PATH', '')}")
    return subprocess.run(["bash", "-c", f"source install/setup.bash && {command}"], cwd=ws, env=env,
                          capture_output=True, text=True, **kwargs)


def _start(ws: Path, domain_id: int, executable: str, *arguments: str) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               PATH=f"{Path(sys.executable).parent}:{os.environ.get('PATH', '')}")
    command = f"source install/setup.bash && exec install/{PACKAGE}/lib/{PACKAGE}/{executable} " + " ".join(arguments)
    return subprocess.Popen(["bash", "-c", command], cwd=ws, env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _ctrl_c(process: subprocess.Popen) -> tuple[int, str]:
    """SIGINT to the process's group, as a terminal's Ctrl-C; its status and output."""
    os.killpg(process.pid, signal.SIGINT)
    try:
        out, _ = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        out, _ = process.communicate()
        return -9, out
    return process.returncode, out


@pytest.mark.timeout(600)
def test_installed_nodes_run_under_a_namespace_with_the_shipped_params_and_stop_cleanly(workspace, domain_id,
                                                                                         ros_context):
    share = workspace / "install" / PACKAGE / "share" / PACKAGE / "config"
    namespace = ["--ros-args", "-r", "__ns:=/rig2"]
    processes = {
        "plant_sim": _start(workspace, domain_id, "plant_sim", *namespace, "--params-file", str(share / "plant.yaml")),
        "disturbance": _start(workspace, domain_id, "disturbance", *namespace, "--params-file",
                              str(share / "disturbance.yaml"), "-p", "profile:=td1"),
        "controller": _start(workspace, domain_id, "controller", *namespace, "--params-file",
                             str(share / "controller.yaml"), "-p", "hold_after_done:=false"),
    }
    harness = Harness(ros_context)
    stamps: list[float] = []
    try:
        monitor = harness.add(harness_node(ros_context))
        monitor.create_subscription(JointState, "/rig2/" + contract.JOINT_STATES,
                                    lambda msg: stamps.append(stamp_seconds(msg)), LATEST_QOS)
        # the experiment runs: the plant advances only when the controller answers, so a plant time
        # past phase 1 (0.5 s) means plant, controller and disturbance found each other under /rig2
        assert harness.spin_until(lambda: bool(stamps) and max(stamps) > 1.0, 120), \
            {name: p.poll() for name, p in processes.items()}
        services = {name for name, _ in monitor.get_service_names_and_types()}
        for joint in contract.UARM_JOINTS:
            assert contract.resolve(contract.brake_service(joint), "/rig2") in services
        assert contract.resolve(contract.RESET_SERVICE, "/rig2") in services
        topics = {name for name, _ in monitor.get_topic_names_and_types()}
        assert contract.resolve(contract.JOINT_STATES) not in topics  # nothing in the root namespace
        assert {contract.resolve(n, "/rig2") for n in (contract.COMMANDS, contract.DISTURBANCE,
                                                        contract.REFERENCE, contract.PHASE)} <= topics
        time.sleep(0.5)  # stopped mid-run, messages in flight
    finally:
        results = {name: _ctrl_c(process) for name, process in processes.items()}
        harness.close()
    for name, (code, output) in results.items():
        assert code == 0, f"{name} exited {code}:\n{output}"
        for bad in ("Traceback", "FATAL", "Exception", "KeyboardInterrupt"):
            assert bad not in output, f"{name}:\n{output}"
    assert "brakes engaged: ['joint3']" in results["plant_sim"][1]


def harness_node(context):
    from rclpy.node import Node

    return Node("workspace_monitor", context=context)


#: The rosdep key of each PyPI dependency the code imports, from ros/rosdistro's rosdep/python.yaml
#: (read 2026-08-22); ``None``: the file has no key for it (installed with pip from requirements-core.txt).
ROSDEP_KEYS = {"numpy": "python3-numpy", "scipy": "python3-scipy", "matplotlib": "python3-matplotlib",
               "yaml": "python3-yaml", "numba": "python3-numba", "rosbags": "python3-rosbags-pip",
               "cvxpy": "python3-cvxpy-pip", "control": "python-control-pip", "slycot": "python-slycot-pip",
               "dask": None, "distributed": None}
#: ROS packages imported by their own names (message packages end in _msgs / _srvs / _interfaces).
ROS_PYTHON = {"rclpy", "ament_index_python", "launch", "launch_ros"}


def _imported_top_levels() -> set[str]:
    import ast

    found: set[str] = set()
    for path in [*(ROOT / PACKAGE).rglob("*.py"), *(ROOT / "launch").glob("*.py")]:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return found - set(sys.stdlib_module_names) - {PACKAGE, "__future__"}


def test_package_xml_names_every_imported_package_by_its_rosdep_key():
    import xml.etree.ElementTree as ElementTree

    root = ElementTree.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3" and root.findtext("name") == PACKAGE
    depends = {e.text for tag in ("depend", "exec_depend") for e in root.iter(tag)}
    comments = (ROOT / "package.xml").read_text()
    requirements = (ROOT / "requirements-core.txt").read_text()
    for module in sorted(_imported_top_levels()):
        if module in ROS_PYTHON or module.endswith(("_msgs", "_srvs", "_interfaces")):
            assert module in depends, f"ROS package {module} is imported but not an exec_depend"
        else:
            assert module in ROSDEP_KEYS, f"{module} is imported: give its rosdep key here and in package.xml"
            key = ROSDEP_KEYS[module]
            if key is None:  # said so in package.xml, installed from requirements-core.txt
                assert module in comments and f"{module}==" in requirements, module
            else:
                assert key in depends, f"{module}: exec_depend {key} missing"
    keys = {key for key in ROSDEP_KEYS.values() if key}
    # no key that rosdep does not have (rosdep install would stop at it)
    unknown = {d for d in depends if d.startswith("python") and d not in keys | {"python3-bokeh-pip", "python3-pytest"}}
    assert not unknown, unknown
