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
LAYERS = {"contract": 0, "wire": 0, "seed000": 0, "seed001": 0, "seed004": 0, "atomic": 0, "network": 0,
          "fastdds_localhost": 0, "kernels": 0, "progress": 0, "interrupts": 0, "models": 1, "synthesis": 2,
          "laws": 3, "sim": 3, "recording": 3, "scoring": 3,
          "experiment": 4, "nodes": 5, "harness": 6, "calibration": 6, "campaign": 6, "cli": 7}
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
