"""A lockstep PD client node (the ``pd_demo`` command's controller): answers every new plant state
with ``Kp (q* − q) − Kd q̇`` once enabled (zero torque before)."""
from __future__ import annotations

import numpy as np
from rclpy.context import Context
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..contract import COMMANDS, JOINT_STATES
from ..sim.lockstep import StampGate
from .common import RELIABLE_QOS, ns_from_stamp

#: PD gains (N·m/rad, N·m·s/rad) for joints 1 and 3 with joint 2 braked: about critically
#: damped for the nominal inertias seen by each joint (0.25 and 0.014 kg·m² at q = 0).
KP = np.array([3.0, 0.0, 0.5])
KD = np.array([1.6, 0.0, 0.16])


class PdClient(Node):
    """Lockstep PD client: answers every new plant state with ``Kp (q* - q) - Kd qd``."""

    def __init__(self, context: Context, targets: np.ndarray) -> None:
        super().__init__("uarm_pd_demo", context=context)
        self.targets = targets
        self.gate = StampGate()
        self.enabled = False
        self.last_state: JointState | None = None
        self.answered = 0
        self.peak_torque = np.zeros(3)
        self._pub = self.create_publisher(Float64MultiArray, COMMANDS, RELIABLE_QOS)
        self.create_subscription(JointState, JOINT_STATES, self._on_state, RELIABLE_QOS)
        self._msg = Float64MultiArray()

    def _on_state(self, msg: JointState) -> None:
        if not self.gate.first_time(ns_from_stamp(msg.header.stamp)):
            return
        self.last_state = msg
        q, qd = np.asarray(msg.position), np.asarray(msg.velocity)
        tau = KP * (self.targets - q) - KD * qd if self.enabled else np.zeros(3)
        self.peak_torque = np.maximum(self.peak_torque, np.abs(np.asarray(msg.effort)))
        self._msg.data = tau.tolist()
        self._pub.publish(self._msg)
        self.answered += 1
