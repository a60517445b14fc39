"""Files built once per test run and shared by every pytest-xdist worker (issue 25.7).

The controller process names one directory (:data:`CACHE_ENV`, set by ``conftest.pytest_configure``
before the workers start; they inherit it); the first worker to ask for a file builds it under an
exclusive file lock, the others wait for it and read it. Without the variable (a helper run by hand)
the files go to a fresh temporary directory of the process.
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

CACHE_ENV = "UARM_TEST_SHARED_DIR"
_local: list[Path] = []


def shared_dir() -> Path:
    root = os.environ.get(CACHE_ENV)
    if root:
        return Path(root)
    if not _local:
        _local.append(Path(tempfile.mkdtemp(prefix="uarm_test_shared_")))
    return _local[0]


def shared_file(name: str, build: Callable[[Path], None]) -> Path:
    """``<shared dir>/name``, made by ``build(path)`` the first time any worker asks for it (a
    failed build leaves nothing behind, so the next worker tries again and fails the same way)."""
    path = shared_dir() / name
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.parent / f".{path.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not path.exists():
            partial = path.with_name(f".{path.name}.part")
            build(partial)
            partial.rename(path)
    return path
