"""Imports run one way (README, *Layout*): cli → harness → nodes → experiment → laws, sim, recording,
scoring → synthesis → models → contract, seed data; nothing below ``nodes`` imports rclpy."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "uarm_control"

#: layer of each top-level module or sub-package (higher imports lower, never the reverse)
LAYERS = {"contract": 0, "errors": 0, "wire": 0, "seed000": 0, "seed001": 0, "seed004": 0, "atomic": 0, "figures": 0,
          "network": 0, "fastdds_localhost": 0, "kernels": 0, "progress": 0, "interrupts": 0, "launching": 0,
          "models": 1, "urdf": 1, "synthesis": 2,
          "laws": 3, "sim": 3, "recording": 3, "scoring": 3,
          "experiment": 4, "fused_loop": 4, "nodes": 5, "harness": 6, "calibration": 6, "campaign": 6, "cli": 7}
BELOW_NODES = sorted(name for name, layer in LAYERS.items() if layer < LAYERS["nodes"])


def _part(path: Path) -> str:
    return path.relative_to(PACKAGE).parts[0].removesuffix(".py")


def _imported_parts(path: Path) -> set[str]:
    """Top-level parts of ``uarm_control`` that ``path`` imports (relative or absolute)."""
    tree = ast.parse(path.read_text())
    depth_of_file = len(path.relative_to(PACKAGE).parts) - 1  # 0 for uarm_control/x.py
    parts = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                up = node.level - 1  # levels above the file's own package
                base = list(path.relative_to(PACKAGE).parts[:depth_of_file])[:max(0, depth_of_file - up)]
                target = base + (node.module.split(".") if node.module else [])
                if not target:  # from .. import seed000
                    target = [alias.name for alias in node.names]
                    parts.update(target)
                    continue
                parts.add(target[0])
            elif node.module and node.module.startswith("uarm_control."):
                parts.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            parts.update(a.name.split(".")[1] for a in node.names if a.name.startswith("uarm_control."))
    return parts


def test_every_module_belongs_to_a_layer():
    parts = {_part(p) for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" or p.parent != PACKAGE}
    assert parts <= set(LAYERS), parts - set(LAYERS)


def test_imports_run_one_way():
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.parent == PACKAGE and path.name == "__init__.py":
            continue
        own = LAYERS[_part(path)]
        for part in _imported_parts(path):
            if part in LAYERS and LAYERS[part] > own:
                upward.append(f"{path.relative_to(ROOT)} imports {part}")
    assert not upward, upward


def test_the_layer_check_sees_relative_imports():
    assert _imported_parts(PACKAGE / "laws" / "robust.py") >= {"seed000", "contract", "models", "synthesis"}
    assert "nodes" in _imported_parts(PACKAGE / "harness" / "inprocess.py")


def test_nothing_below_the_nodes_imports_rclpy():
    modules = [f"uarm_control.{p.relative_to(PACKAGE).with_suffix('').as_posix().replace('/', '.')}"
               for p in sorted(PACKAGE.rglob("*.py")) if _part(p) in BELOW_NODES]
    modules = [m.removesuffix(".__init__") for m in modules]
    code = ("import importlib, sys\n"
            f"for name in {modules!r}:\n    importlib.import_module(name)\n"
            "print(sorted(m for m in sys.modules if m == 'rclpy' or m.startswith('rclpy.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


#: What the synthesis needs and a run never does: python-control brings matplotlib, cvxpy its
#: solvers; together ≈ 2 s of CPU at every start of a node, a sweep worker or a calibration worker
#: (measured: the controller node's import 3.2 → 1.0 s, the disturbance node's 2.5 → 1.0 s).
SYNTHESIS_ONLY = ("control", "cvxpy", "matplotlib", "slycot")


def test_the_nodes_and_a_run_do_not_load_the_synthesis_libraries(design_file):
    """Every node's module, the calibration worker's and a robust-law run (the design file read,
    the controller built, both phases: 2.5 s of plant time) load none of :data:`SYNTHESIS_ONLY`."""
    code = ("import sys\n"
            "import uarm_control.nodes.plant, uarm_control.nodes.controller, uarm_control.nodes.disturbance\n"
            "import uarm_control.nodes.recorder, uarm_control.calibration.objective\n"
            "from uarm_control.experiment import run_without_ros\n"
            "from uarm_control.harness.config import experiment_parameters\n"
            f"run = run_without_ros(experiment_parameters('mu', 'td1', {str(design_file)!r}), 2.5)\n"
            "assert set(run.phase.tolist()) == {1, 2}\n"
            f"print(sorted(m for m in sys.modules if m.split('.')[0] in {SYNTHESIS_ONLY!r}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout

# -- no import circles between modules (issue 23.3; imports under TYPE_CHECKING count) ------------------------
def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _module_imports(name: str, path: Path, modules: set[str]) -> set[str]:
    """The package's modules ``path`` imports (``from .x import y`` counts ``x.y`` when that is a module)."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                target = ".".join(base[:len(base) - (node.level - 1)] + (node.module.split(".") if node.module else []))
            else:
                target = node.module or ""
            found |= {f"{target}.{a.name}" if f"{target}.{a.name}" in modules else target for a in node.names}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
    return {m for m in found if m in modules and m != name}


def import_circles(package: Path) -> list[list[str]]:
    """The strongly connected components (more than one module) of the package's import graph."""
    paths = {_module_name(p, package.parent): p for p in package.rglob("*.py")}
    graph = {m: _module_imports(m, p, set(paths)) for m, p in paths.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles = []

    def visit(v: str) -> None:  # Tarjan
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while (w := stack.pop()) != v:
                component.append(w)
            if component:
                circles.append(sorted([*component, v]))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(circles)


def test_no_import_circles():
    """Type-only imports count: a circle of any kind is one module's idea split over two."""
    assert import_circles(PACKAGE) == []


def test_the_circle_check_finds_a_type_only_circle(tmp_path):
    package = tmp_path / "uarm_control"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "sub" / "__init__.py").write_text("")
    (package / "sub" / "a.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .b import B\n")
    (package / "sub" / "b.py").write_text("from . import a\n")
    (package / "c.py").write_text("from .sub.a import x\n")
    assert import_circles(package) == [["uarm_control.sub.a", "uarm_control.sub.b"]]


def _private_reads(source: str) -> list[str]:
    """``x._name`` where ``x`` is not ``self`` or ``cls``, and ``from m import _name``: a private
    name used outside the object or module that owns it."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            if not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                found.append(f"{node.lineno}: {ast.unparse(node)}")
        elif isinstance(node, ast.ImportFrom) and node.module != "__future__":
            found += [f"{node.lineno}: import {a.name}" for a in node.names
                      if a.name.startswith("_") and not a.name.startswith("__")]
    return found


def test_no_private_name_is_read_across_objects_or_modules():
    found = {str(path.relative_to(ROOT)): hits for path in sorted(PACKAGE.rglob("*.py"))
             if (hits := _private_reads(path.read_text()))}
    assert found == {}


def test_the_private_read_check_finds_one():
    assert _private_reads("rig._q = 1\nself._q = 2\n") == ["1: rig._q"]
    assert _private_reads("from .rig import _BrakeEvent, RigSimulator\n") == ["1: import _BrakeEvent"]
    assert _private_reads("self.drive._decay\n") == ["1: self.drive._decay"]


#: The one module allowed over the size limit: numba caches compiled functions per file, so the
#: kernels stay in one.
LONG_MODULES = {"uarm_control/kernels.py"}
MODULE_LINES, FUNCTION_LINES = 450, 100


def test_no_module_over_450_lines_and_no_function_over_100():
    too_long = []
    for path in sorted(PACKAGE.rglob("*.py")):
        name, source = str(path.relative_to(ROOT)), path.read_text()
        if source.count("\n") > MODULE_LINES and name not in LONG_MODULES:
            too_long.append(f"{name}: {source.count(chr(10))} lines")
        too_long += [f"{name}: {node.name}() {node.end_lineno - node.lineno + 1} lines"
                     for node in ast.walk(ast.parse(source))
                     if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
                     and node.end_lineno is not None and node.end_lineno - node.lineno + 1 > FUNCTION_LINES]
    assert too_long == []
