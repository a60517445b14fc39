"""The plant's companion node ``uarm_plant_services``: brake, motor and reset services on their own
executor thread, over what :class:`PlantControls` offers (the plant node implements it)."""
from __future__ import annotations

import threading
from functools import partial
from typing import Protocol

import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from std_srvs.srv import SetBool, Trigger

from ..contract import PLANT_SERVICES_NODE, RESET_SERVICE, brake_service, motor_service
from .common import SERVICE_QOS

SERVICES_NODE_NAME = PLANT_SERVICES_NODE


class PlantControls(Protocol):
    """What the services act on: the plant node's joints and its three thread-safe controls, each
    answering ``(success, message)``."""

    joint_names: list[str]
    n: int

    @property
    def context(self) -> Context: ...

    def get_namespace(self) -> str: ...

    def set_brake(self, joint: int, engage: bool) -> tuple[bool, str]: ...

    def set_motor(self, joint: int, enabled: bool) -> tuple[bool, str]: ...

    def reset(self) -> tuple[bool, str]: ...


class PlantServices(Node):
    """Companion node ``uarm_plant_services``: brake, motor and reset services of ``uarm_plant``."""

    def __init__(self, plant: PlantControls) -> None:
        super().__init__(SERVICES_NODE_NAME, context=plant.context, namespace=plant.get_namespace())
        self.plant = plant
        group = ReentrantCallbackGroup()
        for index, joint in enumerate(plant.joint_names):
            self.create_service(SetBool, brake_service(joint), partial(self._on_brake, index),
                                qos_profile=SERVICE_QOS, callback_group=group)
            self.create_service(SetBool, motor_service(joint), partial(self._on_motor, index),
                                qos_profile=SERVICE_QOS, callback_group=group)
        self.create_service(Trigger, RESET_SERVICE, self._on_reset, qos_profile=SERVICE_QOS, callback_group=group)
        self._closing = False
        self._executor = MultiThreadedExecutor(num_threads=max(4, plant.n + 1), context=plant.context)
        self._executor.add_node(self)
        self._thread = threading.Thread(target=self._spin, name=SERVICES_NODE_NAME, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self._executor.spin()
        except (ExternalShutdownException, rclpy.executors.ShutdownException):
            pass
        except Exception:  # noqa: BLE001
            # rclpy's executor shutdown can destroy a guard condition under a running handler
            # ("InvalidHandle: ... destruction was requested", seen once at a test's teardown):
            # harmless while closing, a real error otherwise
            if not self._closing:
                raise

    def _on_brake(self, joint: int, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        response.success, response.message = self.plant.set_brake(joint, bool(request.data))
        return response

    def _on_motor(self, joint: int, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        response.success, response.message = self.plant.set_motor(joint, bool(request.data))
        return response

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.plant.reset()
        return response

    def close(self) -> None:
        self._closing = True
        self._executor.shutdown(timeout_sec=1.0)
        self._thread.join(timeout=2.0)
        self.destroy_node()


