"""The compiled control law (uarm_control.kernels: computed_torque_3r, state_space_step) against the
pure-Python reference (laws/computed_torque.py, DiscreteController.step)."""
from __future__ import annotations

import numpy as np
import pytest

from uarm_control.laws.computed_torque import CompiledComputedTorque, PdGains, computed_torque
from uarm_control.laws.robust import DiscreteControllerRunner
from uarm_control.models import build_model
from uarm_control.synthesis.design_file import DiscreteController

CASES = [((0,), (1,)), ((0,), ()), ((0, 2), ()), ((2,), (1,)), ((1, 2), ())]


@pytest.mark.parametrize("active, passive", CASES)
@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_computed_torque_agrees_with_the_reference_on_random_states(active, passive, gravity):
    rng = np.random.default_rng(len(active) * 10 + len(passive) + int(gravity))
    model = build_model("uarm2", payload_mass=0.0, gravity=gravity)
    law = CompiledComputedTorque(model)
    nc = len(passive) or len(active)
    for _ in range(300):
        q, qd = rng.uniform(-3, 3, 3).tolist(), rng.uniform(-5, 5, 3).tolist()
        refs = [rng.uniform(-2, 2, nc).tolist() for _ in range(3)]
        gains = PdGains.of(rng.uniform(1, 900, nc), rng.uniform(1, 60, nc))
        v = rng.uniform(-1, 1, nc).tolist() if rng.random() < 0.7 else None
        floor = float(rng.choice([0.0, 0.02, 0.5]))
        kwargs = dict(active=list(active), passive=list(passive), q_ref=refs[0], qd_ref=refs[1], qdd_ref=refs[2],
                      gains=gains, v=v, coupling_floor=floor)
        a = computed_torque(model, q, qd, **kwargs)
        b = law(q, qd, **kwargs)
        scale = max(1.0, np.abs(a.torque).max())
        assert np.abs(np.subtract(a.torque, b.torque)).max() <= 1e-12 * scale
        assert a.error == b.error and a.error_rate == b.error_rate and a.guarded == b.guarded


@pytest.mark.parametrize("order, n", [(1, 1), (4, 2), (11, 2)])
def test_the_discrete_controller_state_update_agrees_with_numpy(order, n):
    rng = np.random.default_rng(order)
    A = rng.normal(size=(order, order))
    A *= 0.95 / max(abs(np.linalg.eigvals(A)))
    controller = DiscreteController(1, "test", A, rng.normal(size=(order, n)), rng.normal(size=(n, order)),
                                    rng.normal(size=(n, n)), 1e-3, np.ones(n), np.ones(n), ("joint2",) * n,
                                    ("joint1",) * n, None, 1.0, 1.0)
    python, compiled = DiscreteControllerRunner(controller, "python"), DiscreteControllerRunner(controller, "compiled")
    for _ in range(2000):
        e = rng.normal(size=n).tolist()
        u_p, u_c = python.update(e), compiled.update(e)
        assert np.abs(u_p - u_c).max() <= 1e-12 * max(1.0, np.abs(u_p).max())
    assert np.abs(python.x - compiled.x).max() <= 1e-12 * max(1.0, np.abs(python.x).max())
    compiled.reset()
    assert not compiled.x.any()
