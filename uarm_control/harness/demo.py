"""The ``pd_demo`` run: the plant and a PD client in this process, lockstep, joint 2 braked."""
from __future__ import annotations

import time

import numpy as np
from rclpy.context import Context
from std_srvs.srv import SetBool

from .. import seed000
from ..contract import UARM_JOINTS, brake_service
from ..network import localhost_only
from ..nodes.common import make_executor
from ..nodes.pd_client import PdClient
from ..nodes.plant import PlantNode
from .inprocess import overrides

__all__ = ["TARGETS_DEG", "run_demo"]

TARGETS_DEG = seed000.TARGETS_DEG


def _spin_until(executor, predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


def run_demo(duration: float, ideal: bool, domain_id: int) -> dict:
    """Run the demo and return its summary (also printed by :func:`main`)."""
    localhost_only()
    context = Context()
    context.init(domain_id=domain_id)
    plant = client = None
    try:
        plant = PlantNode(context=context, parameter_overrides=overrides({"ideal": ideal}))
        client = PdClient(context, np.radians(TARGETS_DEG))
        executor = make_executor(context)
        executor.add_node(plant)
        executor.add_node(client)
        if not _spin_until(executor, lambda: client.answered > 0, 10.0):
            raise RuntimeError("the PD client never received a plant state")
        brake = client.create_client(SetBool, brake_service(UARM_JOINTS[1]))
        if not brake.wait_for_service(timeout_sec=10.0):
            raise RuntimeError(f"{brake.srv_name} is not available")
        future = brake.call_async(SetBool.Request(data=True))
        if not _spin_until(executor, future.done, 10.0) or not future.result().success:
            raise RuntimeError(f"joint 2 brake did not engage: {future.result()}")
        brake_message = future.result().message
        steps_before = plant.steps_taken
        client.enabled = True
        wall0 = time.perf_counter()
        end_step = steps_before + round(duration * plant.sim.config.rate_hz)
        _spin_until(executor, lambda: plant.steps_taken >= end_step, 10.0 + 20.0 * duration)
        wall = time.perf_counter() - wall0
        steps = plant.steps_taken - steps_before
        state = client.last_state
        assert state is not None  # set before the client's first answer, waited for above
        q = np.asarray(state.position)
        errors = np.degrees(np.radians(TARGETS_DEG) - q)
        return {
            "plant_time_s": state.header.stamp.sec + state.header.stamp.nanosec * 1e-9,
            "brake": brake_message,
            "final_positions_deg": np.round(np.degrees(q), 4).tolist(),
            "errors_deg": {UARM_JOINTS[0]: round(float(errors[0]), 4), UARM_JOINTS[2]: round(float(errors[2]), 4)},
            "joint2_held_deg": round(float(np.degrees(q[1])), 6),
            "peak_torque_Nm": np.round(client.peak_torque, 4).tolist(),
            "lockstep_steps": steps,
            "wall_time_s": round(wall, 3),
            "steps_per_second": round(steps / wall, 1),
            "real_time_factor": round(steps / plant.sim.config.rate_hz / wall, 3),
            "ideal": ideal,
        }
    finally:
        for node in (client, plant):
            if node is not None:
                node.destroy_node()
        context.try_shutdown()
