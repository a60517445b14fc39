"""The compiled plant period (uarm_control.kernels.rig_period via sim/compiled.py) against the pure-Python
reference of sim/rig.py: random states, brake and stiction sets, commands, friction with stiction and
velocity reversals, delays and lags, noise; whole experiment runs; the kernel selection."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from uarm_control import kernels
from uarm_control.experiment import ExperimentParameters, run_without_ros
from uarm_control.sim.config import RigConfig
from uarm_control.sim.rig import RigSimulator

TOLERANCE = 1e-12


def _pair(config: dict, **rig) -> tuple[RigSimulator, RigSimulator]:
    python = RigSimulator(RigConfig(kernel="python", **config), **rig)
    compiled = RigSimulator(RigConfig(kernel="compiled", **config), **rig)
    assert (python.kernel, compiled.kernel) == ("python", "compiled")
    return python, compiled


def _random_config(rng: np.random.Generator) -> dict:
    coulomb = tuple(rng.uniform(0.01, 0.15, 3))
    return dict(
        friction_viscous=tuple(rng.uniform(0.0, 0.01, 3)), friction_coulomb=coulomb,
        friction_static=tuple(c * rng.uniform(0.5, 3.0) for c in coulomb),  # below and above Coulomb
        friction_stribeck_velocity=float(rng.uniform(0.005, 0.1)),
        command_delay=int(rng.integers(0, 3)), actuator_time_constant=float(rng.choice([0.0, rng.uniform(1e-4, 5e-3)])),
        amplifier_deadzone=tuple(rng.uniform(0.0, 0.05, 3)), disturbance_input=str(rng.choice(["external", "motor"])),
        encoder_noise=float(rng.choice([0.0, 2e-4])), noise_seed=int(rng.integers(0, 100)),
        substeps=int(rng.integers(1, 4)), velocity_cutoff_hz=float(rng.choice([0.0, 100.0])),
        brake_engage_delay=float(rng.choice([0.0, 0.0015, 0.003])), brake_release_delay=float(rng.choice([0.0, 0.002])),
        gravity=0.0, payload_mass=float(rng.uniform(0.0, 0.6)),  # the sweep's perturbed arms
        link_mass_scale=tuple(rng.uniform(0.8, 1.2, 3)), link_inertia_scale=tuple(rng.uniform(0.7, 1.3, 3)))


def _compare(a: RigSimulator, b: RigSimulator) -> float:
    """Largest difference of the true state and of what the sensors report."""
    ma, mb = a.measurement(), b.measurement()
    diffs = [np.abs(a.q - b.q).max(), np.abs(a.qd - b.qd).max(), np.abs(ma.position - mb.position).max(),
             np.abs(ma.velocity - mb.velocity).max(), np.abs(ma.effort - mb.effort).max()]
    assert (a.held == b.held).all() and a.step_index == b.step_index and a.estop_cause == b.estop_cause
    return max(diffs)


@pytest.mark.parametrize("seed", range(12))
def test_random_states_commands_brakes_and_friction_agree_with_the_reference_to_1e_12(seed):
    rng = np.random.default_rng(seed)
    configuration = "".join(rng.choice(["A", "P"], 3))
    brakes = [j for j in ("joint1", "joint2", "joint3") if rng.random() < 0.3]
    config = {**_random_config(rng), "gravity": 9.81 if seed % 4 == 3 else 0.0}  # vertical: never at rest
    python, compiled = _pair(config, configuration=configuration, brakes_engaged=brakes,
                             initial_positions=rng.uniform(-1.5, 1.5, 3))
    qd0 = rng.uniform(-0.5, 0.5, 3) * (rng.random(3) < 0.6)  # some joints exactly at rest: stiction candidates
    for sim in (python, compiled):
        sim.set_state(python.q, qd0)
    worst, stops, stuck_periods = 0.0, 0, 0
    for k in range(400):
        if rng.random() < 0.02:  # brake events, some of them due inside a period
            joint, engage = int(rng.integers(0, 3)), bool(rng.random() < 0.5)
            assert python.request_brake(joint, engage) == compiled.request_brake(joint, engage)
        command = (rng.uniform(-0.3, 0.3, 3) * (rng.random(3) < 0.7) * (k < 200)).tolist()  # then coast to rest
        disturbance = (rng.uniform(-0.05, 0.05, 3) * (rng.random() < 0.5)).tolist()
        before = python.qd
        python.step(command, disturbance)
        compiled.step(command, disturbance)
        after = python.qd
        stops += int(np.sum((before != 0.0) & (after == 0.0) & ~python.held))
        stuck_periods += int(np.sum((before == 0.0) & (after == 0.0) & ~python.held))
        worst = max(worst, _compare(python, compiled))
    assert worst <= TOLERANCE
    if config["gravity"] == 0.0:
        assert stops + stuck_periods > 0  # the stick-slip logic was exercised


def test_velocity_reversals_and_stiction_are_exercised_and_agree():
    """A joint thrown against strong Coulomb friction stops inside a substep (located reversal), then sticks."""
    config = dict(friction_viscous=(0.002,), friction_coulomb=(0.3,), friction_static=(0.4,), payload_mass=0.0)
    python, compiled = _pair(config, configuration="AAA")
    for sim in (python, compiled):
        sim.set_state([0.1, -0.2, 0.3], [0.6, -0.4, 0.9])
    stopped_at = None
    for k in range(1000):
        python.step([0.0, 0.0, 0.0])
        compiled.step([0.0, 0.0, 0.0])
        assert _compare(python, compiled) <= TOLERANCE
        if stopped_at is None and (python.qd == 0.0).all():
            stopped_at = k
    assert stopped_at is not None and stopped_at < 990
    q = compiled.q
    for _ in range(20):  # below the static level: stuck, bit for bit, on both paths
        python.step([0.05, 0.0, -0.05])
        compiled.step([0.05, 0.0, -0.05])
    assert (compiled.q == q).all() and (python.q == q).all()


def test_the_encoder_noise_is_the_same_seeded_sequence():
    python, compiled = _pair(dict(encoder_noise=1e-3, noise_seed=3, encoder_resolution=0.0), configuration="AAA")
    for _ in range(50):
        python.step([0.1, 0.0, 0.0])
        compiled.step([0.1, 0.0, 0.0])
    # without quantization the reading is q + noise: the noise itself must be the same draw
    noise_p = python.measurement().position - python.q
    noise_c = compiled.measurement().position - compiled.q
    assert np.abs(noise_p - noise_c).max() < 1e-12 and np.abs(noise_c).max() > 1e-5
    python.reset()
    compiled.reset()
    assert np.array_equal(python.measurement().position, compiled.measurement().position)


def test_an_emergency_stop_happens_at_the_same_period_with_the_same_cause():
    python, compiled = _pair(dict(ideal=True, max_velocity=3.0), configuration="AAA")
    for _ in range(400):
        python.step([2.0, -1.5, 1.0])
        compiled.step([2.0, -1.5, 1.0])
        assert _compare(python, compiled) <= TOLERANCE
    assert python.estop_cause is not None and python.estop_cause == compiled.estop_cause
    assert "exceeds max_velocity" in compiled.estop_cause


def test_a_state_the_encoder_cannot_count_raises_like_the_reference():
    for sim in _pair({}, configuration="AAA"):
        sim.state.block(sim.state.layout.Q)[0] = np.inf  # a corrupted state (not reachable through the API)
        with pytest.raises(OverflowError, match="cannot convert float infinity to integer"):
            sim.step([0.0, 0.0, 0.0])
        assert sim.estop_cause == "OverflowError: cannot convert float infinity to integer"


@pytest.mark.parametrize("law, plant", [("ct", {}), ("mu", {}), ("h2", {"friction_static": [0.03, 0.03, 0.03],
                                                                       "encoder_noise": 1e-4, "command_delay": 1,
                                                                       "actuator_time_constant": 0.002})])
def test_whole_experiment_runs_agree_with_the_reference(law, plant, request):
    design = "" if law == "ct" else str(request.getfixturevalue("design_file"))
    runs = {kernel: run_without_ros(ExperimentParameters({"brakes_engaged": "joint3", "kernel": kernel, **plant},
                                                         {"law": law, "design_file": design, "kernel": kernel},
                                                         {"profile": "td1"}))
            for kernel in ("python", "compiled")}
    a, b = runs["python"], runs["compiled"]
    assert len(a.time) == len(b.time) == 5001 and (a.phase == b.phase).all() and a.brake_log == b.brake_log
    for field in ("position", "velocity", "effort"):
        assert np.abs(getattr(a, field) - getattr(b, field)).max() <= 1e-9, field  # 5000 periods of feedback


def test_models_without_a_kernel_and_the_setting_select_the_python_path():
    assert RigSimulator(RigConfig(model="chen2link")).kernel == "python"
    assert RigSimulator(RigConfig(model="flexible_joint")).kernel == "python"
    assert RigSimulator(RigConfig(kernel="python")).kernel == "python"
    assert RigSimulator(RigConfig()).kernel == "compiled"  # auto, numba imports
    with pytest.raises(ValueError, match="kernel must be one of"):
        RigConfig(kernel="fast")


def test_the_kernels_are_cached_on_disk():
    """cache=True: numba keeps the compiled code beside kernels.py, so a new process loads it: every
    kernel of ``warm_up`` comes from the cache there (hits, no misses) once this process compiled it."""
    kernels.warm_up()
    script = ("import json\nfrom uarm_control import kernels\nkernels.warm_up()\n"
              "names = ('rig_period', 'computed_torque_3r', 'state_space_step')\n"
              "print(json.dumps({n: [sum(getattr(kernels, n).stats.cache_hits.values()),"
              " sum(getattr(kernels, n).stats.cache_misses.values())] for n in names}))\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, check=True)
    stats = json.loads(out.stdout.strip().splitlines()[-1])
    for name, (hits, misses) in stats.items():
        assert hits >= 1 and misses == 0, (name, hits, misses)
