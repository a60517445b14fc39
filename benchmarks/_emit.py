"""The benchmarks' output: one JSON object printed, and written whole to ``--json`` if given."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from uarm_control.atomic import atomic_write_text


def emit(result: dict[str, Any], path: Path | None) -> None:
    """Print a benchmark's JSON object, and write it to ``path`` too (whole or not at all)."""
    text = json.dumps(result, indent=2)
    print(text)
    if path is not None:
        atomic_write_text(path, text + "\n")
