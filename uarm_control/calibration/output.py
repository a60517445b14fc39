"""What ``calibrate`` writes: a ``plant_sim`` params file and a JSON report, each whole."""
from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from ..atomic import atomic_write_text
from ..contract import PLANT_NODE, params_file_key

__all__ = ["write_rig_file", "write_report"]


def write_rig_file(path: Path | str, plant: Mapping[str, Any], header: str) -> Path:
    """``plant`` as a params file (``plant_sim --ros-args --params-file PATH``; keyed ``/**/uarm_plant``:
    it applies in any namespace), atomically."""
    clean = {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in plant.items()}
    body = yaml.safe_dump({params_file_key(PLANT_NODE): {"ros__parameters": clean}}, sort_keys=False,
                          default_flow_style=None)
    comment = "".join(f"# {line}\n" for line in header.splitlines())
    path = Path(path)
    atomic_write_text(path, comment + body)
    return path


def write_report(path: Path | str, report: Mapping[str, Any]) -> Path:
    path = Path(path)
    atomic_write_text(path, json.dumps(report, indent=2, allow_nan=False) + "\n")
    return path
