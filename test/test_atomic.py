"""All-or-nothing file writes (``uarm_control.atomic``)."""
from __future__ import annotations

import pytest

from uarm_control.atomic import atomic_path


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
