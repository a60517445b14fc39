"""The lockstep protocol's rules without ROS (``uarm_control.sim.lockstep``): which command and which
disturbance answer which plant state, the actuator status and its acknowledgement, the stamp gate."""
from __future__ import annotations

import math

import numpy as np
import pytest

from uarm_control.sim.config import RigConfig
from uarm_control.sim.lockstep import (
    ActuatorStatus,
    AnswerVerdict,
    LockstepRules,
    StampGate,
    actuator_status,
    checked_command,
    requests_registered,
)
from uarm_control.sim.rig import RigSimulator

PERIOD_NS = 1_000_000


def rig(**config) -> RigSimulator:
    return RigSimulator(RigConfig(**config), configuration="APA", brakes_engaged=["joint3"])


def test_a_command_answers_the_current_step_and_the_plant_never_advances_without_one():
    rules = LockstepRules(rig())
    assert rules.advance_if_ready(disturbance_publishers=0) is None and rules.sim.step_index == 0
    rules.offer_command([0.1, 0.0, 0.0])
    assert rules.advance_if_ready(0) is False  # stepped, no brake change
    assert rules.sim.step_index == 1 and rules.stamp_ns == PERIOD_NS and rules.steps_taken == 1
    assert rules.advance_if_ready(0) is None  # the next step needs its own command


def test_once_a_stamped_disturbance_was_seen_each_step_waits_for_its_answer():
    rules = LockstepRules(rig())
    assert rules.offer_disturbance([0.2, 0.0, 0.0], 0) is AnswerVerdict.APPLIED
    rules.offer_command([0.0, 0.0, 0.0])
    assert rules.advance_if_ready(disturbance_publishers=1) is False
    rules.offer_command([0.0, 0.0, 0.0])  # step 1: command first, disturbance missing
    assert rules.advance_if_ready(disturbance_publishers=1) is None
    assert rules.waiting_for_disturbance(1) and not rules.waiting_for_disturbance(0)  # no publisher: no wait
    # an answer to another step is never applied, and the plant still waits
    assert rules.offer_disturbance([9.0, 0.0, 0.0], 0) is AnswerVerdict.OTHER_STEP
    assert rules.advance_if_ready(1) is None and rules.disturbance == [0.2, 0.0, 0.0]
    assert rules.offer_disturbance([0.3, 0.0, 0.0], PERIOD_NS) is AnswerVerdict.APPLIED
    assert rules.advance_if_ready(1) is False and rules.sim.step_index == 2


def test_a_disturbance_answered_ahead_is_kept_for_the_next_step_and_a_wrong_guess_is_dropped():
    """``answer_ahead``: the answer stamped with the next step's stamp waits there (the plant then needs
    only the command); applied to that step alone, the values the direct calls give; one for a step
    that does not come next (a reset) is never applied; two steps ahead is another step's (stale)."""
    rules, direct = LockstepRules(rig()), rig()
    assert rules.offer_disturbance([0.1, 0.0, 0.0], 0) is AnswerVerdict.APPLIED
    for k in range(5):
        ahead = [0.1 * (k + 2), 0.0, 0.0]
        assert rules.offer_disturbance(ahead, (k + 1) * PERIOD_NS) is AnswerVerdict.AHEAD
        assert rules.offer_disturbance([9.0, 0.0, 0.0], (k + 2) * PERIOD_NS) is AnswerVerdict.OTHER_STEP
        rules.offer_command([0.05, 0.0, 0.0])
        assert rules.advance_if_ready(disturbance_publishers=1) is False  # no wait for the disturbance
        direct.advance([0.05, 0.0, 0.0], [0.1 * (k + 1), 0.0, 0.0])
        assert rules.disturbance_ready and rules.disturbance == ahead
    assert rules.sim.q.tolist() == direct.q.tolist() and rules.sim.qd.tolist() == direct.qd.tolist()
    # a guess for a step the plant never reaches: a reset restarts the stamps
    rules.offer_disturbance([5.0, 0.0, 0.0], rules.stamp_ns + PERIOD_NS)
    rules.sim.reset()
    rules.clear_inputs()
    rules.offer_disturbance([0.0, 0.0, 0.0], 0)
    rules.offer_command([0.0, 0.0, 0.0])
    assert rules.advance_if_ready(1) is False and not rules.disturbance_ready
    assert rules.advance_if_ready(1) is None and rules.waiting_for_disturbance(1)  # step 1 waits for its answer


def test_an_unstamped_disturbance_is_held_and_makes_nobody_wait():
    rules = LockstepRules(rig())
    rules.offer_disturbance([0.1, 0.0, 0.0], None)
    for _ in range(3):
        rules.offer_command([0.0, 0.0, 0.0])
        assert rules.advance_if_ready(disturbance_publishers=1) is False
    assert not rules.stamped_disturbance_seen and rules.disturbance == [0.1, 0.0, 0.0]


def test_the_rules_step_the_rig_exactly_as_direct_calls_do():
    """Driving the protocol (command k, stamped disturbance k) equals stepping the simulator with
    the same inputs: the rules add nothing and lose nothing."""
    rules, direct = LockstepRules(rig()), rig()
    rng = np.random.default_rng(5)
    for k in range(200):
        command = rng.uniform(-0.3, 0.3, 3).tolist()
        disturbance = [0.05 * math.sin(0.1 * k), 0.0, 0.0]
        if k % 2 or k == 0:  # either arrival order (a stamped disturbance first makes the plant wait)
            rules.offer_disturbance(disturbance, rules.stamp_ns)
            rules.offer_command(command)
        else:
            rules.offer_command(command)
            assert rules.advance_if_ready(1) is None  # waits for the disturbance answer
            rules.offer_disturbance(disturbance, rules.stamp_ns)
        assert rules.advance_if_ready(1) is not None
        direct.step(command, disturbance)
    assert rules.sim.q.tolist() == direct.q.tolist() and rules.sim.qd.tolist() == direct.qd.tolist()
    assert rules.sim.measurement_lists() == direct.measurement_lists()


def test_brake_changes_are_reported_when_they_act():
    rules = LockstepRules(rig())
    rules.sim.request_brake(1, True)  # joint 2, engages after 15 ms
    status = actuator_status(rules.sim, rules.stamp_ns)
    assert status.brake_pending == (0.0, 1.0, 0.0) and status.brake_engaged == (0.0, 0.0, 1.0)
    assert status.motor_enabled == (1.0, 0.0, 1.0)  # APA
    changes = []
    for _ in range(20):
        rules.offer_command([0.0, 0.0, 0.0])
        changes.append(rules.advance_if_ready(0))
    assert changes.index(True) == 14 and changes.count(True) == 1  # acted during the 15th period
    assert actuator_status(rules.sim, rules.stamp_ns).brake_engaged == (0.0, 1.0, 1.0)


def test_a_brake_request_counts_as_registered_only_from_its_plant_time_on():
    names = ("joint1", "joint2", "joint3")
    before = ActuatorStatus(4_000_000, names, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (1.0, 0.0, 1.0))
    pending = ActuatorStatus(5_000_000, names, (0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 1.0))
    acted = ActuatorStatus(20_000_000, names, (0.0, 1.0, 1.0), (0.0, 0.0, 0.0), (1.0, 0.0, 1.0))
    assert not requests_registered(before, 5_000_000, {"joint2": True})  # older than the request
    assert requests_registered(pending, 5_000_000, {"joint2": True})
    assert requests_registered(acted, 5_000_000, {"joint2": True})
    # joint 3 already engaged: a request to engage it again is registered; one to release is not yet
    assert requests_registered(pending, 5_000_000, {"joint3": True})
    assert not requests_registered(pending, 5_000_000, {"joint3": False})
    assert not requests_registered(pending, 5_000_000, {"joint2": True, "joint3": False})


def test_commands_ignore_passive_entries_and_reject_the_rest_whole():
    mask = [1.0, 0.0, 1.0]
    assert checked_command([0.1, float("nan"), 0.2], mask) == [0.1, 0.0, 0.2]
    assert checked_command([0.1, 5.0, 0.2], mask) == [0.1, 0.0, 0.2]
    for bad in ([0.1, 0.0], [float("inf"), 0.0, 0.0], [0.0, 0.0, float("nan")], ["x", 0.0, 0.0]):
        with pytest.raises(ValueError):
            checked_command(bad, mask)


def test_the_stamp_gate_lets_each_stamp_through_once_in_a_row():
    gate = StampGate()
    assert gate.first_time(0) and not gate.first_time(0)
    assert gate.first_time(1_000_000) and not gate.first_time(1_000_000)
    assert gate.first_time(0)  # after a reset stamps restart: "new" is "different", not "later"
    gate.forget()
    assert gate.first_time(0)


def test_clear_inputs_forgets_what_arrived_for_the_step():
    rules = LockstepRules(rig())
    rules.offer_command([0.1, 0.0, 0.0])
    rules.offer_disturbance([0.1, 0.0, 0.0], None)
    rules.clear_inputs()
    assert rules.advance_if_ready(0) is None and rules.command == [0.0] * 3 and rules.disturbance == [0.0] * 3


def test_strict_lockstep_ignores_unstamped_answers_once_a_stamped_one_was_seen():
    """strict_lockstep (issue 19, item 9): before any stamped answer an unstamped one is taken (a
    plain client); after one, unstamped commands and disturbances are ignored and counted."""
    rules = LockstepRules(rig(), strict=True)
    assert rules.offer_command([0.1, 0.0, 0.0], None) is AnswerVerdict.APPLIED  # nothing stamped yet
    assert rules.advance_if_ready(0) is False
    assert rules.offer_command([0.2, 0.0, 0.0], PERIOD_NS) is AnswerVerdict.APPLIED
    assert rules.advance_if_ready(0) is False and rules.unstamped_ignored == 0
    for _ in range(3):
        assert rules.offer_command([9.0, 0.0, 0.0], None) is AnswerVerdict.UNSTAMPED
        assert rules.offer_disturbance([9.0, 0.0, 0.0], None) is AnswerVerdict.UNSTAMPED
    assert rules.unstamped_ignored == 6 and not rules.command_ready and rules.disturbance == [0.0, 0.0, 0.0]
    assert rules.advance_if_ready(0) is None  # nothing answered step 2: the plant waits
    loose = LockstepRules(rig())  # the default: an unstamped command still answers the current step
    loose.offer_command([0.1, 0.0, 0.0], 0)
    loose.advance_if_ready(0)
    assert loose.offer_command([0.3, 0.0, 0.0], None) is AnswerVerdict.APPLIED and loose.unstamped_ignored == 0
