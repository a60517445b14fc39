"""All-or-nothing file writes (``uarm_control.atomic``)."""
from __future__ import annotations

import pytest

from uarm_control.atomic import atomic_path, atomic_write_text


def test_the_file_appears_whole_under_its_name(tmp_path):
    target = tmp_path / "scores.json"
    with atomic_path(target) as tmp:
        assert tmp.parent == target.parent and tmp.suffix == ".json" and tmp != target
        tmp.write_text("new")
        assert not target.exists()  # nothing under the final name until the block succeeds
    assert target.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["scores.json"]


def test_a_failure_keeps_the_previous_content_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "figure.png"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(target, fsync=False) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash while writing")
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["figure.png"]


def test_a_block_that_writes_nothing_fails_and_changes_nothing(tmp_path):
    target = tmp_path / "report.md"
    target.write_text("old")
    with pytest.raises(FileNotFoundError):
        with atomic_path(target):
            pass  # no temporary file to flush and rename
    assert target.read_text() == "old"


def test_a_missing_folder_that_check_writable_allowed_is_made(tmp_path):
    """check_writable accepts a path whose folders are still to be made; the writer then makes them
    (before: calibrate --output new/r.yaml failed after the whole fit, naming a temporary file)."""
    from uarm_control.atomic import check_writable

    path = tmp_path / "new" / "deeper" / "r.yaml"
    check_writable(path)
    assert not path.parent.exists()  # the check leaves nothing behind
    atomic_write_text(path, "x: 1\n")
    assert path.read_text() == "x: 1\n" and sorted(p.name for p in path.parent.iterdir()) == ["r.yaml"]
