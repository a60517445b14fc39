"""The fused loop (``uarm_control.fused_loop``, ``kernels.apa_segment``) against the reference loop.

The reference is ``run_loop(kernel="python")``: every period in Python, the path the nodes run
(their runs equal the ROS-free runs bit for bit: ``test_nodes_experiment``, ``test_load``, the
sweeps' self-check). Here every row, the brake log and the final state of the rig, the law and
the robust controllers must be the same to the bit, on rigs that exercise every branch of the
fused kernel: delay line, torque lag, deadzone, disturbance at the amplifier or as a torque of its
own, encoder noise across a refill of its block, quantization, the velocity filter, substeps,
the coupling guard, an emergency stop and a non-finite torque handed back to Python.
"""
from __future__ import annotations

from collections import deque
from dataclasses import replace

import numpy as np
import pytest

from uarm_control import kernels
from uarm_control.contract import APA_LAWS, Phase
from uarm_control.experiment import ExperimentParameters, build_experiment, run_loop
from uarm_control.harness.config import experiment_parameters
from uarm_control.laws.robust import DiscreteControllerRunner
from uarm_control.sim.nonidealities import EncoderNoise

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="the fused loop needs numba")

FIELDS = ("time", "position", "velocity", "effort", "disturbance", "phase", "reference")

#: A rig with every non-ideality of the drive and the sensors switched on (values within their bounds).
RUGGED = {"command_delay": 3, "actuator_time_constant": 0.004, "amplifier_deadzone": [0.01, 0.02, 0.015],
          "disturbance_input": "motor", "encoder_noise": 2e-4, "encoder_resolution": 1e-4, "substeps": 3,
          "payload_mass": 0.08, "brake_engage_delay": 0.012, "brake_release_delay": 0.007}


def run_both(parameters: ExperimentParameters, duration: float | None = None, prepare=None, **kw):
    """The same experiment built twice and run by each loop; both results and both parts."""
    results = []
    for kernel in (kernels.PYTHON, kernels.COMPILED):
        parts = build_experiment(parameters)
        if prepare is not None:
            prepare(parts)
        try:
            run = run_loop(parts.sim, parts.program, parts.disturbance, duration, kernel=kernel, **kw)
        except (RuntimeError, ValueError) as error:
            run = error
        results.append((run, parts))
    return results


def assert_same(results) -> None:
    (ref, ref_parts), (fused, fused_parts) = results
    if isinstance(ref, Exception):
        assert type(fused) is type(ref) and str(fused) == str(ref)
    else:
        assert not isinstance(fused, Exception), fused
        for name in FIELDS:
            a, b = getattr(ref, name), getattr(fused, name)
            assert a.shape == b.shape and np.array_equal(a, b, equal_nan=True), name
            assert np.array_equal(np.signbit(a), np.signbit(b)), f"{name}: the signs of zeros differ"
        assert ref.brake_log == fused.brake_log
        assert (ref.faulted, ref.fault_reason) == (fused.faulted, fused.fault_reason)
    sa, sb = ref_parts.sim.state, fused_parts.sim.state
    assert np.array_equal(sa.s, sb.s) and np.array_equal(sa.held, sb.held)
    assert (sa.tick, sa.step_index, sa.estop_cause) == (sb.tick, sb.step_index, sb.estop_cause)
    assert list(sa.delay_line) == list(sb.delay_line)
    assert sa.noise._next == sb.noise._next and np.array_equal(sa.noise._array, sb.noise._array)
    pa, pb = ref_parts.program, fused_parts.program
    assert (pa.stage, pa.guard_activations, pa.fault_reason) == (pb.stage, pb.guard_activations, pb.fault_reason)
    for phase in (1, 2):
        ca, cb = pa.robust[phase], pb.robust[phase]
        assert (ca is None) == (cb is None)
        if ca is not None:
            assert np.array_equal(ca.x, cb.x), f"phase-{phase} controller state"


@pytest.fixture
def segments(monkeypatch):
    """Rows run by the fused kernel, counted by wrapping it."""
    counted = {"calls": 0, "rows": 0}
    original = kernels.apa_segment

    def counting(k0, k1, *args):
        result = original(k0, k1, *args)
        counted["calls"] += 1
        counted["rows"] += int(result[0]) - k0
        return result

    monkeypatch.setattr(kernels, "apa_segment", counting)
    return counted


@pytest.mark.parametrize("law", APA_LAWS)
def test_every_law_on_the_rugged_rig_is_the_reference_run_bit_for_bit(law, design_file, segments):
    parameters = experiment_parameters(law, "td1", design_file)
    parameters = replace(parameters, plant={**parameters.plant, **RUGGED})
    results = run_both(parameters)
    assert_same(results)
    rows = len(results[0][0].time)
    # one encoder reading at the start and one a period: 5 001 samples, so one refill of the block
    assert rows == 5001 and results[1][1].sim.state.noise._next == rows - EncoderNoise.BLOCK
    # the kernel ran nearly every row: only the events' rows (requests, deadlines, brake events,
    # the stage changes, noise refills, the last row) are the reference's
    assert segments["rows"] >= rows - 40, segments
    assert [(joint, engage) for _, joint, engage in results[0][0].brake_log] == [
        ("joint3", True), ("joint2", False), ("joint2", True), ("joint3", False)]


@pytest.mark.parametrize("rig,disturbance", [("calibrated", "td2"), ("calibrated", "none"), ("default", "td1"),
                                             ("default", "td2")])
def test_the_shipped_rigs_and_disturbances_are_the_reference_run_bit_for_bit(rig, disturbance, design_file):
    for law in ("ct", "h2hinf", "mu"):
        assert_same(run_both(experiment_parameters(law, disturbance, design_file, rig=rig)))


def test_the_disturbance_as_a_torque_of_its_own_an_ideal_drive_and_one_substep(design_file):
    parameters = experiment_parameters("hinf", "td1", design_file)
    parameters = replace(parameters, plant={**parameters.plant, "disturbance_input": "external", "substeps": 1,
                                            "ideal": True})
    assert_same(run_both(parameters))


def test_the_coupling_guard_counts_the_same(design_file):
    """A coupling floor above |M_21| everywhere: the guard acts in every phase-1 period."""
    parameters = experiment_parameters("h2", "td1", design_file)
    parameters = replace(parameters, controller={**parameters.controller, "coupling_floor": 1.0})
    results = run_both(parameters)
    assert_same(results)
    assert results[1][1].program.guard_activations > 1900


def test_a_run_from_a_stepped_rig_shorter_and_longer_than_the_schedule(design_file):
    parameters = experiment_parameters("mu", "td2", design_file, rig="calibrated")

    def stepped(parts):
        for _ in range(7):
            parts.sim.step([0.01, 0.0, -0.01], [0.0, 0.0, 0.0])

    for duration in (3.2, 6.0):
        assert_same(run_both(parameters, duration, prepare=stepped))


def test_an_emergency_stop_of_the_rig_is_the_references(design_file):
    """A joint faster than max_velocity stops the rig (every brake on) in a fused stretch: the kernel
    hands that row back, the Python loop stops the rig; joint 3's release is then never confirmed,
    and both loops raise the same error at its deadline, with the same state."""
    parameters = experiment_parameters("h2", "td1", design_file)
    parameters = replace(parameters, plant={**parameters.plant, "max_velocity": 0.3})
    results = run_both(parameters, stop_on_fault=True)
    assert isinstance(results[0][0], RuntimeError) and "brake confirmation missing" in str(results[0][0])
    assert_same(results)
    assert results[1][1].sim.estop_cause and "max_velocity" in results[1][1].sim.estop_cause


def test_a_non_finite_torque_is_handed_back_and_fails_as_the_reference_does(design_file):
    """A phase-2 controller whose output overflows: the kernel leaves the row to Python, where the
    session faults the run on the non-finite torque and the rig refuses it (the same error)."""
    def explosive(parts):
        runner = parts.program.robust[2]
        controller = replace(runner.controller, A=runner.controller.A * 1e3, C=runner.controller.C * 1e300)
        parts.program.robust[2] = DiscreteControllerRunner(controller, kernels.COMPILED)

    results = run_both(experiment_parameters("hinf", "none", design_file), prepare=explosive)
    assert isinstance(results[0][0], ValueError) and "non-finite" in str(results[0][0])
    assert_same(results)


def test_compiled_names_why_a_run_cannot_be_fused(design_file):
    parameters = experiment_parameters("h2", "td1", design_file)
    parts = build_experiment(replace(parameters, controller={**parameters.controller, "kernel": "python"}))
    assert parts.program.kernel == kernels.PYTHON
    with pytest.raises(ValueError, match="cannot run this experiment: the law's computed torque is the Python"):
        run_loop(parts.sim, parts.program, parts.disturbance, 1.0, kernel=kernels.COMPILED)
    parts = build_experiment(parameters)
    with pytest.raises(ValueError, match="not a GatedDisturbance"):
        run_loop(parts.sim, parts.program, lambda t: [0.0, 0.0, 0.0], 1.0, kernel=kernels.COMPILED)
    # a wrapped step (an observer, a mutation) is not bypassed: the run takes the reference path
    parts = build_experiment(parameters)
    parts.program.step = parts.program.step
    with pytest.raises(ValueError, match="step is wrapped"):
        run_loop(parts.sim, parts.program, parts.disturbance, 1.0, kernel=kernels.COMPILED)
    # auto falls back to the reference, and gives its run
    run = run_loop(parts.sim, parts.program, lambda t: [0.0, 0.0, 0.0], 1.0)
    assert run.phase[-1] == Phase.PHASE1


def test_the_delay_line_is_handed_back_in_order(design_file):
    """After a fused stretch the drive's delay line holds the last commands, oldest first."""
    parameters = experiment_parameters("ct", "none", design_file)
    parameters = replace(parameters, plant={**parameters.plant, "command_delay": 4, "ideal": False})
    (ref, ref_parts), (fused, fused_parts) = run_both(parameters, 1.0)
    assert isinstance(fused_parts.sim.state.delay_line, deque) and len(fused_parts.sim.state.delay_line) == 4
    assert_same([(ref, ref_parts), (fused, fused_parts)])
