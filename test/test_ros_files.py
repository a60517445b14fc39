"""The files a ROS install uses (issue items 1–2): ``urdf/uarm2.urdf``, ``launch/*.launch.py``,
``rviz/uarm2.rviz``, and their installation under ``share/uarm_control``.

No ``launch``, ``launch_ros``, robot_state_publisher or RViz exists here: the launch files are run
against small fakes of ``launch`` / ``launch_ros`` that record every Node; the package is installed
for real (``pip install --prefix``) and the real ``ament_index_python`` finds it there, so the
launch files read the installed files. The URDF is parsed with ``xml.etree`` (``yourdfpy`` would
bring trimesh[easy], about fifteen packages, for a tree this small).
"""
from __future__ import annotations

import ast
import configparser
import importlib.util
import math
import shutil
import subprocess
import sys
import tempfile
import types
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml

from uarm_control import contract, launching, urdf
from uarm_control.models import uarm2

ROOT = Path(__file__).resolve().parents[1]
URDF_PATH = ROOT / "urdf" / "uarm2.urdf"
RVIZ_PATH = ROOT / "rviz" / "uarm2.rviz"
LAUNCH_FILES = {name: ROOT / "launch" / f"{name}.launch.py" for name in ("experiment", "rig")}
SHARE = Path("share") / "uarm_control"

pytestmark = pytest.mark.xdist_group("ros_files")

#: Seed 000, Table 1, typed from the seed's text (shared/seeds/000_*.txt): m_i kg, I_i kg m², l_i m, l_ci m.
SEED_TABLE_1 = [(0.850, 0.0075, 0.203, 0.096), (0.850, 0.0075, 0.203, 0.096), (0.625, 0.0060, 0.203, 0.077)]


# -- the URDF ---------------------------------------------------------------------------------------------
def _floats(text: str | None) -> list[float]:
    return [float(x) for x in (text or "").split()]


def _origin(element: ET.Element | None) -> np.ndarray:
    """4x4 of a URDF ``<origin xyz rpy>`` (rpy: fixed-axis roll, pitch, yaw: Rz(y) Ry(p) Rx(r))."""
    origin = element.find("origin") if element is not None else None
    xyz = _floats(origin.get("xyz", "0 0 0")) if origin is not None else [0.0] * 3
    r, p, y = _floats(origin.get("rpy", "0 0 0")) if origin is not None else [0.0] * 3
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    transform = np.eye(4)
    transform[:3, :3] = rz @ ry @ rx
    transform[:3, 3] = xyz
    return transform


def _rotation(axis: list[float], angle: float) -> np.ndarray:
    """4x4 rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    k = np.asarray(axis) / np.linalg.norm(axis)
    skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    transform = np.eye(4)
    transform[:3, :3] = np.eye(3) + math.sin(angle) * skew + (1 - math.cos(angle)) * skew @ skew
    return transform


class Urdf:
    """The parts of a URDF the tests read: links, joints, and the frames for joint positions."""

    def __init__(self, text: str) -> None:
        self.root = ET.fromstring(text)
        self.links = {link.get("name"): link for link in self.root.findall("link")}
        self.joints = self.root.findall("joint")
        self.movable = [j for j in self.joints if j.get("type") != "fixed"]

    def root_link(self) -> str:
        children = {j.find("child").get("link") for j in self.joints}
        (root,) = set(self.links) - children
        return root

    def frames(self, q: dict[str, float]) -> dict[str, np.ndarray]:
        """Every link's frame in the root link's, with joint positions ``q`` (by joint name)."""
        frames = {self.root_link(): np.eye(4)}
        pending = list(self.joints)
        while pending:
            joint = next(j for j in pending if j.find("parent").get("link") in frames)
            pending.remove(joint)
            motion = np.eye(4)
            if joint.get("type") in ("revolute", "continuous"):
                motion = _rotation(_floats(joint.find("axis").get("xyz")), q[joint.get("name")])
            frames[joint.find("child").get("link")] = frames[joint.find("parent").get("link")] @ _origin(joint) @ motion
        return frames

    def com_positions(self, q: dict[str, float]) -> dict[str, np.ndarray]:
        """Centre of mass of every link with an ``<inertial>``, in the root frame."""
        frames = self.frames(q)
        return {name: (frames[name] @ _origin(link.find("inertial")))[:3, 3]
                for name, link in self.links.items() if link.find("inertial") is not None}

    def mass(self, link: str) -> float:
        return float(self.links[link].find("inertial/mass").get("value"))

    def inertia(self, link: str) -> dict[str, float]:
        return {k: float(v) for k, v in self.links[link].find("inertial/inertia").attrib.items()}


@pytest.fixture(scope="module")
def arm() -> Urdf:
    return Urdf(URDF_PATH.read_text())


def test_the_checked_in_urdf_is_the_generated_one(tmp_path):
    """S: ``urdf/uarm2.urdf`` equals what ``python3 -m uarm_control.urdf`` writes (it cannot drift)."""
    assert URDF_PATH.read_text() == urdf.uarm2_urdf(), "regenerate it: python3 -m uarm_control.urdf"
    out = subprocess.run([sys.executable, "-m", "uarm_control.urdf", str(tmp_path / "u.urdf")],
                         capture_output=True, text=True, check=True)
    assert (tmp_path / "u.urdf").read_text() == URDF_PATH.read_text(), out.stdout


def test_urdf_links_carry_table_1(arm):
    """R: masses, central inertias (planar z), COM distances and lengths are seed 000's Table 1."""
    assert [arm.root_link(), *[j.find("child").get("link") for j in arm.movable]] == [
        "base_link", "link1", "link2", "link3"]
    assert arm.links["base_link"].find("inertial") is None  # KDL: a root link has no inertia
    for i, (mass, inertia, _, com) in enumerate(SEED_TABLE_1, start=1):
        link = f"link{i}"
        assert arm.mass(link) == pytest.approx(mass, abs=1e-12)
        tensor = arm.inertia(link)
        assert tensor["izz"] == pytest.approx(inertia, abs=1e-12)
        assert tensor["ixy"] == tensor["ixz"] == tensor["iyz"] == 0.0
        ixx, iyy, izz = tensor["ixx"], tensor["iyy"], tensor["izz"]
        assert min(ixx, iyy, izz) > 0 and ixx + iyy >= izz and iyy + izz >= ixx and ixx + izz >= iyy
        np.testing.assert_allclose(_origin(arm.links[link].find("inertial"))[:3, 3], [com, 0, 0], atol=1e-12)
    # joint i+1 (and the tip) at the end of link i
    ends = {j.find("parent").get("link"): _origin(j)[:3, 3] for j in arm.joints}
    for i, (_, _, length, _) in enumerate(SEED_TABLE_1, start=1):
        np.testing.assert_allclose(ends[f"link{i}"], [length, 0, 0], atol=1e-12)


def test_urdf_joints_are_the_plants(arm):
    """R / S: three revolute joints about z, named as the plant's JointState, effort = the rig's torque
    limit (2 N m), range ±π, speed = the rig's emergency-stop speed."""
    from uarm_control.sim.config import RigConfig

    assert [j.get("name") for j in arm.movable] == list(uarm2.JOINT_NAMES) == ["joint1", "joint2", "joint3"]
    for joint, effort in zip(arm.movable, uarm2.TORQUE_LIMIT):
        assert joint.get("type") == "revolute"
        assert _floats(joint.find("axis").get("xyz")) == [0.0, 0.0, 1.0]
        limit = {k: float(v) for k, v in joint.find("limit").attrib.items()}
        assert limit == {"lower": -math.pi, "upper": math.pi, "effort": effort, "velocity": RigConfig.max_velocity}
        assert effort == 2.0
    assert [j.get("name") for j in arm.joints if j.get("type") == "fixed"] == ["tip_joint"]


def _planar_fk(q: np.ndarray) -> np.ndarray:
    """Tip (x, y) of seed 000's arm, relative angles: x = Σ l_i cos(Σ_{k≤i} q_k), independently typed."""
    theta = np.cumsum(q)
    lengths = np.array([row[2] for row in SEED_TABLE_1])
    return np.array([lengths @ np.cos(theta), lengths @ np.sin(theta)])


def test_urdf_forward_kinematics_is_the_arms(arm):
    """R: composing the URDF's joint frames puts the tip where the planar arm's kinematics do, in the
    plane z = 0, for random joint angles."""
    rng = np.random.default_rng(0)
    for q in rng.uniform(-math.pi, math.pi, size=(20, 3)):
        tip = arm.frames(dict(zip(uarm2.JOINT_NAMES, q)))["tip"][:3, 3]
        np.testing.assert_allclose(tip[:2], _planar_fk(q), atol=1e-12)
        assert abs(tip[2]) < 1e-12


def test_urdf_inertia_and_com_give_the_models_energies(arm):
    """S (against the model's code): with the URDF's masses, COMs and central z-inertias, the kinetic
    energy ½ Σ (m |v_c|² + I ω²) (COM velocities by central differences of the URDF's kinematics)
    equals the model's ½ q̇ᵀ M(q) q̇, and g Σ m y_c its potential energy with gravity along -y."""
    model = uarm2.uarm2_model(gravity=9.81)
    names = [f"link{i}" for i in (1, 2, 3)]
    rng = np.random.default_rng(1)
    for q, qd in zip(rng.uniform(-math.pi, math.pi, (10, 3)), rng.uniform(-3, 3, (10, 3))):
        h = 1e-6
        ahead = arm.com_positions(dict(zip(uarm2.JOINT_NAMES, q + h * qd)))
        behind = arm.com_positions(dict(zip(uarm2.JOINT_NAMES, q - h * qd)))
        omega = np.cumsum(qd)
        kinetic = sum(0.5 * arm.mass(n) * float(np.sum(((ahead[n] - behind[n]) / (2 * h)) ** 2))
                      + 0.5 * arm.inertia(n)["izz"] * omega[i] ** 2 for i, n in enumerate(names))
        assert kinetic == pytest.approx(model.kinetic_energy(q, qd), rel=1e-7)
        com = arm.com_positions(dict(zip(uarm2.JOINT_NAMES, q)))
        potential = 9.81 * sum(arm.mass(n) * com[n][1] for n in names)
        assert potential == pytest.approx(model.potential_energy(q), rel=1e-9, abs=1e-12)


def test_the_urdf_is_the_nominal_arm_without_the_plants_payload(arm):
    """S: the tip frame carries no mass: the plant's payload_mass is model mismatch, not URDF."""
    assert arm.links["tip"].find("inertial") is None
    assert sum(arm.mass(f"link{i}") for i in (1, 2, 3)) == pytest.approx(sum(row[0] for row in SEED_TABLE_1))


# -- the RViz config ----------------------------------------------------------------------------------------
def test_the_rviz_config_shows_the_robot_model_and_tf(arm):
    """S: valid YAML; a RobotModel display reading /robot_description (transient local, as
    robot_state_publisher latches it), a TF display, fixed frame = the URDF's root link."""
    config = yaml.safe_load(RVIZ_PATH.read_text())
    manager = config["Visualization Manager"]
    displays = {d["Class"]: d for d in manager["Displays"]}
    model = displays["rviz_default_plugins/RobotModel"]
    assert model["Description Source"] == "Topic" and model["Value"] is True
    assert model["Description Topic"]["Value"] == launching.DESCRIPTION_REMAPPING[0]
    assert model["Description Topic"]["Durability Policy"] == "Transient Local"
    assert displays["rviz_default_plugins/TF"]["Enabled"] is True
    assert manager["Global Options"]["Fixed Frame"] == arm.root_link() == urdf.BASE_LINK


# -- installation ------------------------------------------------------------------------------------------
#: What setup.py needs to build the package (copied, so the build leaves nothing in the source tree).
SOURCE_PARTS = ("setup.py", "setup.cfg", "package.xml", "resource", "config", "launch", "urdf", "rviz", "uarm_control")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The package installed with ``pip install --prefix`` (no deps); the prefix."""
    source, prefix = tmp_path_factory.mktemp("source"), tmp_path_factory.mktemp("prefix")
    for part in SOURCE_PARTS:
        if (ROOT / part).is_dir():
            shutil.copytree(ROOT / part, source / part, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        else:
            shutil.copy2(ROOT / part, source / part)
    ours = sorted(map(str, Path(sys.prefix).glob("lib/python*/site-packages/*uarm_control*")))
    # --ignore-installed: without it pip uninstalls the environment's own (editable) uarm_control first
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--ignore-installed", "--no-build-isolation",
                    "--no-compile", "--disable-pip-version-check", "-q", "--prefix", str(prefix), str(source)],
                   check=True, capture_output=True, text=True)
    assert sorted(map(str, Path(sys.prefix).glob("lib/python*/site-packages/*uarm_control*"))) == ours
    return prefix


def test_install_puts_the_ros_files_under_share(installed):
    """B: launch files, URDF, RViz config and params files land in share/uarm_control, as in the
    source tree, and the ament index marks the package."""
    share = installed / SHARE
    expected = {f"launch/{p.name}" for p in LAUNCH_FILES.values()} | {"urdf/uarm2.urdf", "rviz/uarm2.rviz"}
    expected |= {f"config/{p.name}" for p in (ROOT / "config").glob("*.yaml")} | {"package.xml"}
    for relative in sorted(expected):
        assert (share / relative).read_bytes() == (ROOT / relative).read_bytes(), relative
    assert (installed / "share" / "ament_index" / "resource_index" / "packages" / "uarm_control").is_file()


def _console_scripts(prefix: Path) -> dict[str, str]:
    (entry_points,) = prefix.glob("lib/python*/site-packages/uarm_control-*.dist-info/entry_points.txt")
    parser = configparser.ConfigParser()
    parser.read(entry_points)
    return dict(parser["console_scripts"])


# -- the launch files against fakes of launch / launch_ros ---------------------------------------------------
class _Recorder:
    """What the fake launch modules saw."""

    def __init__(self) -> None:
        self.nodes: list[dict] = []


def _fake_modules(seen: _Recorder) -> dict[str, types.ModuleType]:
    class LaunchDescription:
        def __init__(self, entities=()):
            self.entities = list(entities)

    class DeclareLaunchArgument:
        def __init__(self, name, *, default_value=None, description="", choices=None):
            assert isinstance(name, str) and isinstance(default_value, str) and description
            if choices is not None:  # launch refuses a default outside the choices
                assert default_value in choices, (name, default_value, choices)
            self.name, self.default_value, self.choices = name, default_value, choices

    class OpaqueFunction:
        def __init__(self, *, function, args=None, kwargs=None):
            self.function = function

    def node(*, package, executable, **options):
        assert set(options) <= {"name", "namespace", "parameters", "arguments", "remappings", "output"}, options
        record = {"package": package, "executable": executable, **options}
        seen.nodes.append(record)
        return record

    names = ("launch", "launch.actions", "launch_ros", "launch_ros.actions")
    modules = {name: types.ModuleType(name) for name in names}
    modules["launch"].LaunchDescription = LaunchDescription
    modules["launch.actions"].DeclareLaunchArgument = DeclareLaunchArgument
    modules["launch.actions"].OpaqueFunction = OpaqueFunction
    modules["launch_ros.actions"].Node = node
    modules["launch"].actions = modules["launch.actions"]
    modules["launch_ros"].actions = modules["launch_ros.actions"]
    return modules


@pytest.fixture
def run_launch(installed, monkeypatch, tmp_path):
    """``run_launch(name, **arguments)`` → (declared arguments, Node records): the launch file's
    ``generate_launch_description()`` with the fakes, then its OpaqueFunction with the arguments
    (defaults for the rest, checked against the declared choices as ``ros2 launch`` does)."""
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(installed))
    (tmp_path / "launch_tmp").mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "launch_tmp"))  # the params files written

    def run(name: str, **arguments: str):
        seen = _Recorder()
        for module_name, module in _fake_modules(seen).items():
            monkeypatch.setitem(sys.modules, module_name, module)
        spec = importlib.util.spec_from_file_location(f"_launch_{name}", LAUNCH_FILES[name])
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        description = module.generate_launch_description()
        declared = {e.name: e for e in description.entities if hasattr(e, "default_value")}
        assert set(arguments) <= set(declared), set(arguments) - set(declared)
        values = {n: arguments.get(n, a.default_value) for n, a in declared.items()}
        for n, value in values.items():
            if declared[n].choices is not None and value not in declared[n].choices:
                raise ValueError(f"{n}: {value!r} not in {declared[n].choices}")
        context = types.SimpleNamespace(launch_configurations=values)
        for entity in description.entities:
            if hasattr(entity, "function"):
                entity.function(context)
        return declared, seen.nodes

    return run


def _parameters(record: dict) -> dict[str, dict]:
    """The params files of a Node record, loaded: {key: ros__parameters}."""
    found = {}
    for path in record.get("parameters", []):
        for key, section in yaml.safe_load(Path(path).read_text()).items():
            found[key] = section["ros__parameters"]
    return found


def _declared_parameters(node: str, model: str) -> set[str]:
    """The parameters each of our nodes declares, from the specs the node declares them from, and
    the ones rclpy declares itself (``use_sim_time``, accepted by refuse_undeclared_overrides)."""
    from uarm_control.laws.parameters import CONTROLLER_PARAMETERS, DISTURBANCE_PARAMETERS
    from uarm_control.nodes.common import RCLPY_PARAMETERS
    from uarm_control.nodes.recorder import RECORDER_PARAMETERS
    from uarm_control.sim.parameters import MODEL_PARAMETER, plant_parameter_specs

    specs = {contract.PLANT_NODE: [MODEL_PARAMETER, *plant_parameter_specs(model)],
             contract.CONTROLLER_NODE: CONTROLLER_PARAMETERS, contract.DISTURBANCE_NODE: DISTURBANCE_PARAMETERS,
             contract.RECORDER_NODE: RECORDER_PARAMETERS}[node]
    extra = {"metadata"} if node == contract.RECORDER_NODE else set()
    return {spec.name for spec in specs} | extra | set(RCLPY_PARAMETERS)


def _our_nodes(records: list[dict], installed: Path) -> dict[str, dict]:
    """Our Node records by contract node name, each checked: an installed console script, no ``name``
    (launch_ros's ``__node:=`` would rename the plant's companion nodes too), one params file keyed
    ``/**/<node>`` with only parameters that node declares."""
    scripts = _console_scripts(installed)
    node_of = {exe: node for node, exe in contract.EXECUTABLES.items()}
    ours = {}
    for record in records:
        if record["package"] != "uarm_control":
            continue
        assert record["executable"] in scripts, record["executable"]
        assert "name" not in record
        node = node_of[record["executable"]]
        (key, parameters), = _parameters(record).items()
        assert key == f"/**/{node}"
        model = parameters.get("model", contract.UARM2)
        assert set(parameters) <= _declared_parameters(node, model), set(parameters) - _declared_parameters(node, model)
        ours[node] = {**record, "params": parameters}
    return ours


def test_both_launch_files_are_python_that_imports_launch_the_usual_way():
    """S: they parse; launch / launch_ros imported at the top (no other ROS module), one
    generate_launch_description()."""
    for path in LAUNCH_FILES.values():
        tree = ast.parse(path.read_text(), str(path))
        imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert imported <= {"launch", "launch.actions", "launch_ros.actions", "ament_index_python.packages",
                            "pathlib", "uarm_control.launching"}, imported
        assert [n.name for n in tree.body if isinstance(n, ast.FunctionDef)][-1] == "generate_launch_description"


def test_experiment_launch_defaults(run_launch, installed):
    """B: plant, disturbance, controller, recorder; the calibrated rig (study's default rig) in
    lockstep; law ct, profile none; use_sim_time on every node but the plant (the clock's source)."""
    from uarm_control.harness.config import rig_plant_parameters

    declared, records = run_launch("experiment")
    assert list(declared) == ["law", "design_file", "profile", "rig", "mode", "namespace", "use_sim_time",
                              "output", "storage"]
    assert declared["rig"].default_value == "calibrated"
    assert len(records) == 4
    ours = _our_nodes(records, installed)
    assert set(ours) == {contract.PLANT_NODE, contract.DISTURBANCE_NODE, contract.CONTROLLER_NODE,
                         contract.RECORDER_NODE}
    assert all("namespace" not in r for r in records)
    plant = ours[contract.PLANT_NODE]["params"]
    assert plant == {**rig_plant_parameters("calibrated"), "mode": contract.LOCKSTEP}
    assert "use_sim_time" not in plant
    controller, disturbance = ours[contract.CONTROLLER_NODE]["params"], ours[contract.DISTURBANCE_NODE]["params"]
    assert (controller["law"], controller["design_file"], controller["hold_after_done"]) == ("ct", "", False)
    assert controller["start_after_subscribers"] == 2
    assert (disturbance["profile"], disturbance["time_origin"]) == ("none", "experiment")
    assert all(ours[n]["params"]["use_sim_time"] is True for n in ours if n != contract.PLANT_NODE)
    recorder = ours[contract.RECORDER_NODE]["params"]
    assert recorder == {"output": "", "storage": "sqlite3", "controller": "ct", "disturbance": "none",
                        "use_sim_time": True}


def test_experiment_launch_arguments(run_launch, installed, tmp_path):
    """B: law, design_file, profile, rig, mode, namespace, use_sim_time, output reach the nodes."""
    _, records = run_launch("experiment", law="mu", design_file="/d/design.json", profile="td1",
                            namespace="rig2", mode="realtime", rig="default", output=str(tmp_path / "bag"),
                            storage="mcap")
    ours = _our_nodes(records, installed)
    assert {r["namespace"] for r in records} == {"/rig2"}
    p = {n: ours[n]["params"] for n in ours}
    assert p[contract.PLANT_NODE]["mode"] == contract.REALTIME
    assert p[contract.PLANT_NODE]["disturbance_input"] == "external"  # plant.yaml, not the calibrated rig
    assert (p[contract.CONTROLLER_NODE]["law"], p[contract.CONTROLLER_NODE]["design_file"]) == ("mu", "/d/design.json")
    assert p[contract.CONTROLLER_NODE]["hold_after_done"] is True  # realtime: controller.yaml's (hold)
    assert p[contract.DISTURBANCE_NODE]["profile"] == "td1"
    assert p[contract.RECORDER_NODE] == {"output": str(tmp_path / "bag"), "storage": "mcap", "controller": "mu",
                                         "disturbance": "td1", "use_sim_time": False}  # auto: realtime
    _, records = run_launch("experiment", rig="ideal", use_sim_time="true", mode="realtime")
    p = {n: r["params"] for n, r in _our_nodes(records, installed).items()}
    assert p[contract.PLANT_NODE]["ideal"] is True and p[contract.CONTROLLER_NODE]["use_sim_time"] is True
    rig = tmp_path / "rig.yaml"
    rig.write_text("/**:\n  ros__parameters:\n    payload_mass: 0.0\n/**/uarm_plant:\n  ros__parameters:\n"
                   "    noise_seed: 7\n/other/uarm_plant:\n  ros__parameters:\n    noise_seed: 8\n")
    _, records = run_launch("experiment", rig=str(rig))
    assert _our_nodes(records, installed)[contract.PLANT_NODE]["params"] == {
        "payload_mass": 0.0, "noise_seed": 7, "mode": contract.LOCKSTEP}


@pytest.mark.parametrize("arguments, error", [
    ({"law": "mu"}, "needs design_file"),
    ({"namespace": "rig 2"}, "not a ROS namespace"),
    ({"rig": "/no/such/rig.yaml"}, "nor a params file"),
    ({"mode": "fast"}, "not in"),
    ({"profile": "square"}, "not in"),  # a seed-001 profile: not this experiment's
])
def test_experiment_launch_refuses_bad_arguments(run_launch, arguments, error):
    """B: a robust law without a design file, a bad namespace, a missing rig file, a bad choice."""
    with pytest.raises((ValueError, FileNotFoundError), match=error):
        run_launch("experiment", **arguments)


def test_rig_launch(run_launch, installed):
    """B: the plant, robot_state_publisher with the installed URDF as robot_description, RViz with
    the installed config; TF and the description in the namespace; rviz:=false leaves RViz out."""
    declared, records = run_launch("rig", namespace="/rig2/")
    assert list(declared) == ["rig", "mode", "namespace", "use_sim_time", "rviz"]
    by_executable = {r["executable"]: r for r in records}
    assert set(by_executable) == {"plant_sim", "robot_state_publisher", "rviz2"}
    assert {r["namespace"] for r in records} == {"/rig2"}
    assert set(_our_nodes(records, installed)) == {contract.PLANT_NODE}
    publisher = by_executable["robot_state_publisher"]
    assert publisher["package"] == "robot_state_publisher"
    (key, parameters), = _parameters(publisher).items()
    assert key == "/**" and parameters == {"robot_description": URDF_PATH.read_text(), "use_sim_time": True}
    assert ("/tf", "tf") in publisher["remappings"] and ("/tf_static", "tf_static") in publisher["remappings"]
    rviz = by_executable["rviz2"]
    assert rviz["package"] == "rviz2" and rviz["arguments"] == ["-d", str(installed / SHARE / "rviz" / "uarm2.rviz")]
    assert ("/robot_description", "robot_description") in rviz["remappings"]
    _, records = run_launch("rig", rviz="false", mode="realtime")
    assert [r["executable"] for r in records] == ["plant_sim", "robot_state_publisher"]
    assert _parameters(records[1])["/**"]["use_sim_time"] is False


def test_every_file_the_launch_files_name_is_installed(run_launch, installed):
    """B: every path given to a node (params files aside, written per launch) lies in the installed
    share/uarm_control and exists there."""
    _, records = run_launch("rig")
    paths = [a for r in records for a in r.get("arguments", []) if "/" in a]
    assert paths
    for path in map(Path, paths):
        assert path.is_file() and path.is_relative_to(installed / SHARE), path


def test_the_launch_constants_are_the_packages():
    """S: the rig names, default rig, storages, time origin and node files are the harness's,
    the recorder's and the disturbance node's own."""
    from uarm_control.harness import config
    from uarm_control.laws.parameters import TIME_ORIGINS
    from uarm_control.recording import STORAGES

    assert launching.RIG_FILES == config.RIG_FILES and launching.DEFAULT_RIG == config.DEFAULT_RIG
    assert launching.IDEAL in config.RIGS and set(launching.STORAGES) == set(STORAGES)
    assert launching.NODE_FILES == config.NODE_FILES and TIME_ORIGINS[1] == "experiment"


# -- the params sections, as rcl reads them ---------------------------------------------------------------
KEYS = ["uarm_plant", "/uarm_plant", "/**/uarm_plant", "/**", "/rig2/uarm_plant", "/*/uarm_plant",
        "/other/uarm_plant", "/rig2/other", "/**/other", "other"]


def test_node_section_matches_keys_as_rcl_does(tmp_path, ros_context):
    """R (rcl itself): for each namespace, the sections launching.node_section applies to the plant
    are the ones rclpy gives a node of that name and namespace from the same file; later sections win."""
    from rclpy.node import Node

    path = tmp_path / "p.yaml"
    sections = {key: {"ros__parameters": {f"from_{i}": i, "last": i}} for i, key in enumerate(KEYS)}
    path.write_text(yaml.safe_dump(sections, sort_keys=False))
    for namespace in ("", "/rig2", "/a/b"):
        node = Node(contract.PLANT_NODE, namespace=namespace, context=ros_context,
                    cli_args=["--ros-args", "--params-file", str(path)],
                    automatically_declare_parameters_from_overrides=True, start_parameter_services=False)
        try:
            from_rcl = {name: node.get_parameter(name).value for name in node.get_parameters_by_prefix("")
                        if name.startswith("from_") or name == "last"}  # not rclpy's own
        finally:
            node.destroy_node()
        assert launching.node_section(path, contract.PLANT_NODE, namespace) == from_rcl, namespace
        assert from_rcl  # some key matched in every namespace (/**)


def test_the_launch_params_files_apply_in_a_namespace(run_launch, installed, ros_context, tmp_path):
    """B: the params files experiment.launch.py writes start our four nodes under ``__ns:=/rig2``:
    no parameter refused, the values the launch chose, the names the contract gives."""
    from uarm_control.nodes.controller import ControllerNode
    from uarm_control.nodes.disturbance import DisturbanceNode
    from uarm_control.nodes.plant import PlantNode
    from uarm_control.nodes.recorder import RecorderNode

    _, records = run_launch("experiment", namespace="rig2", profile="td1", output=str(tmp_path / "bag"))
    ours = _our_nodes(records, installed)
    classes = {contract.PLANT_NODE: PlantNode, contract.DISTURBANCE_NODE: DisturbanceNode,
               contract.CONTROLLER_NODE: ControllerNode, contract.RECORDER_NODE: RecorderNode}
    for name, record in ours.items():
        node = classes[name](context=ros_context, cli_args=["--ros-args", "--params-file", record["parameters"][0],
                                                             "-r", "__ns:=/rig2"])
        try:
            assert node.get_fully_qualified_name() == f"/rig2/{name}"
            for key in ("mode", "profile", "time_origin", "start_after_subscribers", "storage", "use_sim_time"):
                if key in record["params"]:
                    assert node.get_parameter(key).value == record["params"][key], (name, key)
        finally:
            node.destroy_node()


def test_rcl_reads_the_urdf_back_from_the_publishers_params_file(run_launch, ros_context):
    """R (rcl's YAML parser): robot_state_publisher's params file gives back the URDF text exactly."""
    from rclpy.node import Node

    _, records = run_launch("rig", namespace="rig2", rviz="false")
    (publisher,) = [r for r in records if r["executable"] == launching.ROBOT_STATE_PUBLISHER]
    node = Node(launching.ROBOT_STATE_PUBLISHER, namespace="/rig2", context=ros_context,
                cli_args=["--ros-args", "--params-file", publisher["parameters"][0]],
                automatically_declare_parameters_from_overrides=True, start_parameter_services=False)
    try:
        assert node.get_parameter("robot_description").value == URDF_PATH.read_text()
        assert node.get_parameter("use_sim_time").value is True
    finally:
        node.destroy_node()
