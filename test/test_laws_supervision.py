"""The controller's supervision rules without ROS (uarm_control.laws.supervision)."""
from __future__ import annotations

import pytest

from uarm_control.laws.supervision import STALL, FaultReason, PlantWatch, SilenceClock


def test_silence_counts_only_the_time_the_watcher_was_free():
    clock = SilenceClock(now=0.0)
    for k in range(1, 51):  # ticks every 10 ms for 0.5 s: all of it counts
        clock.tick(k * 0.01)
    assert clock.silent == pytest.approx(0.5)
    clock.tick(0.5 + 1.3)  # the node itself was blocked 1.3 s (a compile, a busy machine): not counted
    assert clock.silent == pytest.approx(0.5)
    assert not clock.exceeds(0.6) and clock.exceeds(0.4)
    clock.heard(1.81)
    assert clock.silent == 0.0 and clock.tick(1.82) == pytest.approx(0.01)


def test_a_gap_of_exactly_the_stall_still_counts_and_off_means_never():
    clock = SilenceClock(now=0.0)
    clock.tick(STALL)
    assert clock.silent == pytest.approx(STALL)
    clock.tick(STALL + 10.0)
    assert clock.silent == pytest.approx(STALL)
    for limit in (0.0, float("inf"), -1.0):
        assert not clock.exceeds(limit)
    with pytest.raises(ValueError):
        SilenceClock(0.0, stall=0.0)


def test_the_plant_is_gone_when_every_publisher_of_the_start_has_left():
    watch = PlantWatch()
    assert not watch.gone([])  # not started: nothing to lose
    watch.start([b"plant", b"probe"])
    assert not watch.gone([b"plant", b"probe"]) and not watch.gone([b"plant"]) and not watch.gone([b"probe"])
    assert watch.gone([]) and watch.gone([b"a second plant started later"])
    watch.stop()
    assert not watch.gone([])


def test_every_fault_reason_says_what_and_why():
    texts = {reason.text("detail") for reason in FaultReason}
    assert len(texts) == len(FaultReason)
    assert all(text.endswith(": detail") for text in texts)
    assert FaultReason.PLANT_GONE.text("") == FaultReason.PLANT_GONE.value
