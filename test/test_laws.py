"""Control laws without ROS: trajectories, disturbances, computed torque, the APA experiment logic."""
from __future__ import annotations

import math

import numpy as np
import pytest
from reference_dynamics import uarm2_reference

from uarm_control.contract import Phase
from uarm_control.experiment import run_loop
from uarm_control.laws import (
    ApaProgram,
    ApaSchedule,
    GatedDisturbance,
    PdGains,
    QuinticSegment,
    computed_torque,
    disturbance_profile,
    load_law,
    tau_d1,
    tau_d2,
)
from uarm_control.models import build_model, partition_terms
from uarm_control.sim.config import RigConfig
from uarm_control.sim.rig import RigSimulator

GAINS = {1: PdGains.of([20.0], [20.0]), 2: PdGains.of([10.0, 20.0], [5.0, 20.0])}
RNG = np.random.default_rng(11)


def test_quintic_boundary_conditions_and_derivatives():
    seg = QuinticSegment.between(1.0, 3.0, [0.0, 1.0], [0.5, -1.0])
    p, v, a = seg.evaluate(1.0)
    assert p == [0.0, 1.0] and np.allclose(v, 0) and np.allclose(a, 0)
    p, v, a = seg.evaluate(3.0)
    assert np.allclose(p, [0.5, -1.0]) and np.allclose(v, 0) and np.allclose(a, 0)
    # the classic 10 s^3 - 15 s^4 + 6 s^5 profile at mid-time: exactly half way, peak velocity 15/8 h / T
    p, v, _ = seg.evaluate(2.0)
    assert np.allclose(p, [0.25, 0.0]) and np.allclose(v, np.array([0.5, -2.0]) * 15 / 8 / 2)
    h = 1e-6
    for t in np.linspace(1.01, 2.99, 37):
        p0, v0, a0 = map(np.array, seg.evaluate(t))
        p1, v1, _ = map(np.array, seg.evaluate(t + h))
        pm, vm, _ = map(np.array, seg.evaluate(t - h))
        assert np.allclose((p1 - pm) / (2 * h), v0, atol=1e-7)
        assert np.allclose((v1 - vm) / (2 * h), a0, atol=1e-6)
    assert np.allclose(seg.evaluate(10.0)[0], [0.5, -1.0]) and np.allclose(seg.evaluate(0.0)[0], [0.0, 1.0])


def test_quintic_bumpless_start_from_a_moving_joint():
    seg = QuinticSegment.between(0.0, 2.0, [0.1], [1.0], start_velocity=[0.3])
    p, v, a = seg.evaluate(0.0)
    assert p[0] == pytest.approx(0.1) and v[0] == pytest.approx(0.3) and a[0] == pytest.approx(0.0)
    p, v, a = seg.evaluate(2.0)
    assert p[0] == pytest.approx(1.0) and v[0] == 0.0 and a[0] == 0.0
    assert seg.evaluate(2.0 - 1e-9)[1][0] == pytest.approx(0.0, abs=1e-6)


def test_disturbances_match_eqs_26_27():
    assert tau_d1(0.0) == 0.0 and tau_d1(0.2499) == 0.0 and tau_d1(0.25) == 0.0
    assert tau_d1(0.25 + 0.125) == pytest.approx(0.5 * math.exp(-0.375))  # sin(pi/2) at a quarter period
    assert tau_d1(0.25 + 0.375) == pytest.approx(-0.5 * math.exp(-1.125))
    assert tau_d2(1.0) == 0.0
    assert tau_d2(1.0 + 0.625) == pytest.approx(0.3 * math.exp(-0.625**2 / 0.18))  # sin(0.8 pi 0.625) = 1
    assert tau_d2(1.0 - 0.625) == pytest.approx(-0.3 * math.exp(-0.625**2 / 0.18))
    assert disturbance_profile("none")(1.0) == 0.0
    with pytest.raises(ValueError, match="unknown disturbance"):
        disturbance_profile("td3")


@pytest.mark.parametrize("active, passive", [([0], [1]), ([0, 2], [])])
def test_computed_torque_linearizes_the_nominal_model(active, passive):
    """With the nominal model as plant, the controlled joints' accelerations equal tau' (eq. 5)."""
    model, ref = build_model("uarm2"), uarm2_reference()
    locked = [j for j in range(3) if j not in active + passive]
    for _ in range(20):
        q, qd = RNG.uniform(-1, 1, 3), RNG.uniform(-1, 1, 3)
        qd[locked] = 0.0
        c = passive or active
        q_ref, qd_ref, qdd_ref = RNG.uniform(-1, 1, len(c)), RNG.uniform(-1, 1, len(c)), RNG.uniform(-5, 5, len(c))
        v = RNG.uniform(-1, 1, len(c))
        gains = GAINS[1] if passive else GAINS[2]
        law = computed_torque(model, q, qd, active=active, passive=passive, q_ref=q_ref, qd_ref=qd_ref,
                              qdd_ref=qdd_ref, gains=gains, v=v)
        kp, kv = np.array(gains.Kp), np.array(gains.Kv)
        tau_prime = qdd_ref + kv * (qd_ref - qd[c]) + kp * (q_ref - q[c]) + v
        free = active + passive
        M = ref.mass_matrix(q)
        b = ref.coriolis_vector(q, qd)
        qdd_free = np.linalg.solve(M[np.ix_(free, free)], (law.torque - b)[free])
        qdd = np.zeros(3)
        qdd[free] = qdd_free
        assert np.allclose(qdd[c], tau_prime, rtol=1e-6, atol=1e-6)
        assert all(law.torque[j] == 0.0 for j in range(3) if j not in active)


def test_coupling_guard_bounds_m_bar():
    M = np.array([[0.2, 0.001, 0.0], [0.001, 0.05, 0.0], [0.0, 0.0, 0.01]])
    b = np.zeros(3)
    raw = partition_terms(M, b, [0], [1])
    guarded = partition_terms(M, b, [0], [1], coupling_floor=0.02)
    assert not raw.guarded and guarded.guarded
    assert abs(raw.M_bar[0, 0]) > 9.0  # -det/M21 = -0.01/0.001: it blows up as M21 -> 0
    assert abs(guarded.M_bar[0, 0]) == pytest.approx(abs(0.001 - 0.2 * 0.05 / 0.02))


def bare_run(ideal, disturbance: str | None = None, gains=GAINS, **schedule):
    sim = RigSimulator(RigConfig(ideal=ideal), configuration="APA", brakes_engaged=["joint3"])
    experiment = ApaProgram(build_model("uarm2"), gains, schedule=ApaSchedule(**schedule))
    fn = None if disturbance is None else GatedDisturbance(disturbance, "joint1", sim.joint_names)
    return run_loop(sim, experiment, fn), experiment


def test_apa_ct_ideal_tracks_within_0_01_deg_and_respects_the_brakes():
    run, _ = bare_run(ideal=True)
    error = np.degrees(run.reference - run.position)
    assert np.nanmax(np.abs(error)) < 0.01
    assert np.abs(run.final_error_deg).max() < 0.01
    phase1 = (run.phase == Phase.PHASE1)
    phase2 = (run.phase == Phase.PHASE2) | (run.phase == Phase.DONE)
    assert np.all(run.position[phase1, 2] == 0.0)               # joint 3 braked through phase 1
    held = run.position[phase2, 1]
    assert np.all(held == held[0])                               # joint 2 braked through phase 2
    assert run.phase[0] == Phase.PHASE1 and run.phase[-1] == Phase.DONE
    assert [(round(t, 3), j, e) for t, j, e in run.brake_log] == [
        (0.0, "joint3", True), (0.0, "joint2", False), (2.0, "joint2", True), (2.025, "joint3", False)]


def test_apa_ct_reaches_targets_within_half_a_degree_on_the_default_rig():
    run, _ = bare_run(ideal=False)
    assert np.abs(run.final_error_deg).max() < 0.5


def test_apa_waits_for_a_late_confirmation_and_faults_on_refusal():
    model = build_model("uarm2")
    exp = ApaProgram(model, GAINS)
    q = np.zeros(3)
    out = exp.step(0.0, q, q)
    assert {(r.joint, r.engage) for r in out.brake_requests} == {("joint3", True), ("joint2", False)}
    assert exp.step(0.010, q, q) is not None  # before the 25 ms deadline: no confirmation needed yet
    assert exp.step(0.025, q, q) is None      # deadline passed, confirmations missing: wait
    exp.confirm("joint3", True, "ok")
    assert exp.step(0.025, q, q) is None
    exp.confirm("joint2", True, "ok")
    assert exp.step(0.025, q, q).phase == Phase.PHASE1
    out = exp.step(2.0, q, q)
    assert [(r.joint, r.engage) for r in out.brake_requests] == [("joint2", True)]
    exp.confirm("joint2", False, "brake jammed")
    out = exp.step(2.001, q, q)
    assert out.phase == Phase.FAULT and out.torque == [0.0, 0.0, 0.0] and "jammed" in exp.fault_reason


def test_a_fault_before_the_first_state_gives_zero_torque_in_phase_255():
    """A supervision fault can come before the experiment's first state (the plant gone while the
    controller waits): every state is then answered with zero torque in phase 255, no brake call
    (before: a TypeError from the missing start time)."""
    exp = ApaProgram(build_model("uarm2"), GAINS)
    exp.fault("plant gone")
    out = exp.step(0.0, np.zeros(3), np.zeros(3))
    assert out.phase == Phase.FAULT and out.torque == [0.0, 0.0, 0.0] and out.brake_requests == []
    assert exp.phase == Phase.FAULT and exp.fault_reason == "plant gone"


def test_schedule_validation():
    with pytest.raises(ValueError):
        ApaSchedule(switch_time=0.3)
    with pytest.raises(ValueError):
        ApaSchedule(phase2_end=2.01)
    with pytest.raises(ValueError, match="UArm II"):
        ApaProgram(build_model("chen2link"), GAINS)


def test_computed_torque_guard_matches_the_partition_guard():
    """The scalar phase-1 path and partition_terms agree, guard included (a state where M_21 is small)."""
    model = build_model("uarm2")
    q, qd = np.array([0.2, 2.9, 0.0]), np.array([0.3, -0.2, 0.0])  # q2 near 166°: M_21 ≈ 0.019
    for floor in (0.0, 0.05):
        law = computed_torque(model, q, qd, active=[0], passive=[1], q_ref=[2.8], qd_ref=[0.0], qdd_ref=[1.0],
                              gains=GAINS[1], v=[0.1], coupling_floor=floor)
        M, b = model.mass_matrix(q), model.bias(q, np.array([0.3, -0.2, 0.0]))
        part = partition_terms(M, b, [0], [1], coupling_floor=floor)
        tau_prime = 1.0 + 20.0 * (0.0 - qd[1]) + 20.0 * (2.8 - q[1]) + 0.1
        assert law.torque[0] == pytest.approx(part.M_bar[0, 0] * tau_prime + part.b_bar[0], rel=1e-12)
        assert law.guarded == part.guarded == (floor > 0.0)


def test_ct_with_a_design_file_runs_the_gains_the_design_was_made_for(design_file):
    """``ct`` given a design file takes its K_p, K_v from it (the same loop the robust laws close):
    for seed 000's design, Table 2 (typed again; phase-1 K_v as docs/assumptions.md reads it)."""
    gains = load_law("ct", str(design_file), 1e-3).gains
    assert (gains[1].Kp, gains[1].Kv) == ((20.0,), (20.0,))
    assert (gains[2].Kp, gains[2].Kv) == ((10.0, 20.0), (5.0, 20.0))
    assert load_law("ct", str(design_file), 1e-3).robust == {1: None, 2: None}
