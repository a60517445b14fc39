"""The robust laws do what their designs say, checked against a computation that shares nothing
with ``uarm_control.laws`` (issue 25.1).

For every robust law of seed 000 the APA experiment is run without ROS (bit-identical to the nodes
in lockstep: ``test_nodes_experiment.py``) and every command the law gives is recomputed here from
scratch: the discrete controller from the design file's raw JSON matrices (``x[k+1] = A x + B e``,
``u = C x + D e``, ``v = −u``, state zeroed when its phase starts), the acceleration feedforward from
the references the law itself published, and computed torque (seed 000, eqs. 3–5) from the
first-principles Lagrangian of ``reference_dynamics`` with Table 1 typed again. A law whose robust
term is dropped, scaled, delayed, sign-flipped or fed another error fails here, as does a computed
torque with another partition.

And the laws' scores differ as their designs say: on the ideal rig each law's tracking error under
τd1 and τd2, relative to computed torque alone, is the ratio its controller gives in the linear loop
it was designed for (simulated here from the design file).
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from reference_dynamics import uarm2_reference

from uarm_control.contract import COMPUTED_TORQUE, H2, H2HINF, HINF, MU
from uarm_control.experiment import build_experiment, run_loop, run_without_ros
from uarm_control.harness.config import experiment_parameters
from uarm_control.laws.apa import Stage

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker.
pytestmark = pytest.mark.xdist_group("laws_effect")

ROBUST_LAWS = (H2, HINF, H2HINF, MU)
PERIOD = 1e-3
#: Agreement of a recomputed torque with the law's (N·m): the reference's inertia and Coriolis
#: terms are finite differences (fourth order, h = 1e-3), good to about 1e-9 here; the robust terms
#: checked below are 1e-3 N·m and more.
TORQUE_ATOL = 1e-7
#: Torques are recomputed on every STRIDE-th state and on the first and last of every stage (the
#: controllers' states advance on every state).
STRIDE = 20
PHASE1_STAGES = (Stage.PHASE1, Stage.BRAKE2)
#: Seed 000, Table 2, typed again (phase-1 Kv as docs/assumptions.md reads it): ``ct`` without a
#: design file runs these, in the design file's layout.
TABLE_2 = {"phases": {"1": {"parameters": {"Kp": [20.0], "Kv": [20.0]}},
                      "2": {"parameters": {"Kp": [10.0, 20.0], "Kv": [5.0, 20.0]}}}}


def _captured_run(law: str, profile: str, design_file) -> list[tuple]:
    """Run the experiment; keep ``(t, q, qd, output, stage)`` of every state the law answered."""
    parts = build_experiment(experiment_parameters(law, profile, str(design_file)))
    law_step = parts.program.step
    rows: list[tuple] = []

    def observed(t, q, qd):
        out = law_step(t, q, qd)
        if out is not None:
            rows.append((t, np.array(q, float), np.array(qd, float), out, parts.program.stage))
        return out

    parts.program.step = observed
    run_loop(parts.sim, parts.program, parts.disturbance)
    return rows


class RawController:
    """The design file's discrete controller, read from the JSON by hand and run with numpy."""

    def __init__(self, design: dict, phase: int, law: str) -> None:
        entry = design["phases"][str(phase)]["methods"][law]["discrete_controller"]
        assert entry["dt"] == pytest.approx(PERIOD)
        self.A, self.B, self.C, self.D = (np.array(entry[k], float) for k in "ABCD")
        self.x = np.zeros(self.A.shape[0])

    def v(self, e: np.ndarray) -> np.ndarray:
        u = self.C @ self.x + self.D @ e
        self.x = self.A @ self.x + self.B @ e
        return -u


def _phase_gains(design: dict, phase: int) -> tuple[np.ndarray, np.ndarray]:
    parameters = design["phases"][str(phase)]["parameters"]
    return np.atleast_1d(np.array(parameters["Kp"], float)), np.atleast_1d(np.array(parameters["Kv"], float))


def recompute(rows: list[tuple], design: dict, law: str) -> tuple[np.ndarray, np.ndarray, int]:
    """``(law torque, recomputed torque, skipped)`` on the compared states (:data:`STRIDE`) whose
    feedforward the next reference gives (``skipped`` counts the others: each segment's last state)."""
    arm = uarm2_reference()
    gains = {phase: _phase_gains(design, phase) for phase in (1, 2)}
    robust = {phase: RawController(design, phase, law) for phase in (1, 2)} if law != COMPUTED_TORQUE else {}
    got, expected, skipped = [], [], 0
    for k, (_t, q, qd, out, stage) in enumerate(rows):
        nxt = rows[k + 1] if k + 1 < len(rows) else None
        if stage is Stage.PHASE2 and rows[k - 1][4] is Stage.RELEASE3 and law in robust:
            robust[2].x[:] = 0.0  # phase 2's controller starts from zero state (seed 000, "Experimental Results")
        in_phase1 = stage in PHASE1_STAGES
        same_segment = nxt is not None and (nxt[4] in PHASE1_STAGES) == in_phase1
        # the robust state advances on every answered state, whether or not it is compared
        if in_phase1:
            e = np.array([out.reference_position[0] - q[1]])
            v = robust[1].v(e) if robust else np.zeros(1)
        elif stage is Stage.RELEASE3:
            v = np.zeros(1)
        else:
            e = np.array([out.reference_position[0] - q[0], out.reference_position[1] - q[2]])
            v = robust[2].v(e) if robust else np.zeros(2)
        if not same_segment or (stage is Stage.RELEASE3) != (nxt[4] is Stage.RELEASE3):
            skipped += 1
            continue
        if k % STRIDE and stage is rows[k - 1][4] and (nxt is None or nxt[4] is stage):
            continue  # the reference dynamics costs 12 ms a state: every STRIDE-th and each stage's ends
        accel = (np.array(nxt[3].reference_velocity) - np.array(out.reference_velocity)) / PERIOD
        if in_phase1:
            kp, kv = gains[1]
            free = [0, 1]
            controlled = [1]
        elif stage is Stage.RELEASE3:
            kp, kv = gains[2][0][:1], gains[2][1][:1]
            free, controlled, accel = [0], [0], accel[:1]
        else:
            kp, kv = gains[2]
            free = controlled = [0, 2]
        qd_free = np.zeros(3)
        qd_free[free] = qd[free]  # braked joints do not move
        M = arm.mass_matrix(q)
        b = arm.coriolis_vector(q, qd_free)
        ref_pos = np.array(out.reference_position)[: len(controlled)]
        ref_vel = np.array(out.reference_velocity)[: len(controlled)]
        tau_prime = accel + kv * (ref_vel - qd_free[controlled]) + kp * (ref_pos - q[controlled]) + v
        tau = np.zeros(3)
        if in_phase1:
            # joint 2 is unactuated: M[1,0] qdd1 + M[1,1] qdd2 + b[1] = 0 with qdd2 = tau'
            qdd1 = -(M[1, 1] * tau_prime[0] + b[1]) / M[1, 0]
            tau[0] = M[0, 0] * qdd1 + M[0, 1] * tau_prime[0] + b[0]
        else:
            tau[free] = M[np.ix_(free, free)] @ tau_prime + b[free]
        got.append(out.torque)
        expected.append(tau)
    return np.array(got), np.array(expected), skipped


@pytest.fixture(scope="module")
def design(design_file) -> dict:
    return json.loads(design_file.read_text())


@pytest.mark.parametrize("law", ROBUST_LAWS)
def test_every_command_of_a_robust_law_is_computed_torque_plus_the_designed_controller(law, design, design_file):
    rows = _captured_run(law, "td1", design_file)
    stages = {row[4] for row in rows}
    assert stages == {Stage.PHASE1, Stage.BRAKE2, Stage.RELEASE3, Stage.PHASE2, Stage.DONE}
    got, expected, skipped = recompute(rows, design, law)
    # the last answered state has no next reference, nor do the last of phase 1 and of RELEASE3
    assert skipped == 3
    assert len(got) > len(rows) // STRIDE
    assert np.abs(got - expected).max() < TORQUE_ATOL
    # and the robust term is what makes the agreement: the same states with v = 0 miss by far
    _, ct_only, _ = recompute(rows, design, COMPUTED_TORQUE)
    assert np.abs(got - ct_only).max() > 1e-3


def test_computed_torque_alone_is_recomputed_with_no_robust_term(design, design_file):
    rows = _captured_run(COMPUTED_TORQUE, "td1", design_file)
    got, expected, skipped = recompute(rows, TABLE_2, COMPUTED_TORQUE)
    assert skipped == 3
    assert np.abs(got - expected).max() < TORQUE_ATOL



# -- the laws' scores differ as their designs say -----------------------------------------------------------
#: Seed 000, eqs. 26–27, typed again (onsets t_d1 = 0.25 s, t_d2 = 1 s, μ = 0.3; docs/assumptions.md
#: C9), applied to joint 1 during phase 1 (the first 2 s).
TAU_D = {"td1": lambda t: 0.5 * np.exp(-3 * (t - 0.25)) * np.sin(4 * np.pi * (t - 0.25)) if t >= 0.25 else 0.0,
         "td2": lambda t: 0.3 * np.exp(-(t - 1.0) ** 2 / (2 * 0.3 ** 2)) * np.sin(0.8 * np.pi * (t - 1.0))}
DISTURBED_FOR = 2.0
#: Agreement of a measured L2 ratio with the linear prediction: the disturbance reaches joint 2's
#: acceleration through 1 / (M12 − M11 M22 / M21), which varies by a few % along the trajectory and
#: cancels in the ratio only to first order (2.0 % the largest difference seen here, the mixed design).
RATIO_RTOL = 0.03


def _predicted_rms(design: dict, law: str, profile: str) -> float:
    """RMS of phase 1's tracking error under ``profile`` by the design's own linear loop: computed
    torque leaves ë + K_v ė + K_p e = −v − d (d: the disturbance's share of joint 2's acceleration,
    a constant factor that cancels in a ratio), v = −(C x + D e) from the design file's raw matrices,
    exact zero-order hold at the design's period."""
    kp, kv = (float(g[0]) for g in _phase_gains(design, 1))
    robust = RawController(design, 1, law) if law != COMPUTED_TORQUE else None
    e = ed = 0.0
    errors = []
    for k in range(int(round(DISTURBED_FOR / PERIOD))):
        v = float(robust.v(np.array([e]))[0]) if robust else 0.0
        a = -kv * ed - kp * e - v - TAU_D[profile](k * PERIOD)
        e, ed = e + ed * PERIOD + 0.5 * a * PERIOD ** 2, ed + a * PERIOD
        errors.append(e)
    return float(np.sqrt(np.mean(np.square(errors))))


def _measured_rms(law: str, profile: str, design_file) -> float:
    """RMS tracking error over the disturbed phase 1 of the ROS-free experiment on the ideal rig
    (the model the designs assume: computed torque exact, no friction, delay or noise), computed
    here (phase 2 adds about 0.002° on this rig whatever the disturbance)."""
    run = run_without_ros(experiment_parameters(law, profile, str(design_file), rig="ideal"), DISTURBED_FOR)
    error = np.nan_to_num(run.reference - run.position)[1:]
    return float(np.sqrt(np.mean(np.square(error).sum(axis=1))))


@pytest.fixture(scope="module")
def ideal_rms(design_file) -> dict[tuple[str, str], float]:
    return {(law, profile): _measured_rms(law, profile, design_file)
            for law in (COMPUTED_TORQUE, *ROBUST_LAWS) for profile in TAU_D}


@pytest.mark.parametrize("profile", sorted(TAU_D))
@pytest.mark.parametrize("law", ROBUST_LAWS)
def test_each_laws_error_against_computed_torques_is_what_its_design_predicts(law, profile, design, ideal_rms):
    """issue 25.1: the laws' scores differ as their designs say. On the ideal rig each law's L2
    relative to computed torque alone equals the ratio its designed controller gives in the linear
    loop it was designed for, computed here from the design file (e.g. under τd2 H2's design
    predicts 1.05: worse than computed torque, as measured; the mixed design about 0.19)."""
    predicted = _predicted_rms(design, law, profile) / _predicted_rms(design, COMPUTED_TORQUE, profile)
    measured = ideal_rms[law, profile] / ideal_rms[COMPUTED_TORQUE, profile]
    assert measured == pytest.approx(predicted, rel=RATIO_RTOL)
    assert abs(predicted - 1.0) > 0.04  # every law's design moves the error by more than the tolerance
