"""``disturbance``: node ``uarm_disturbance``, the torque disturbances τd1 / τd2 of seed 000.

Answers every new plant state (each stamp once) with the disturbance at that state's plant time
on ``/uarm/disturbance``, stamped with the state it answers
(:func:`~uarm_control.nodes.common.stamped_array`), so in lockstep the value applied at
step k is exactly ``τd(t_k)``. With ``answer_ahead`` (lockstep, plant-time origin: the value is a
function of the stamp alone) it also answers the next state, whose stamp is the last one plus the
last step between two states, and does not answer that state again when it comes: the plant keeps
the answer until it gets there (:class:`~uarm_control.sim.lockstep.LockstepRules`), so in lockstep it
waits a round trip for the controller only. A wrong guess (a reset) costs nothing: that state is
answered when it arrives. The disturbance acts on one joint (``joint1`` by default) during
phase 1 of the experiment, gated by plant time (:class:`~uarm_control.laws.disturbances.GatedDisturbance`).
"""
from __future__ import annotations

from typing import Any

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..contract import DISTURBANCE, DISTURBANCE_NODE, JOINT_STATES, REFERENCE
from ..laws.disturbances import GatedDisturbance
from ..laws.parameters import (
    DISTURBANCE_PARAMETERS,
    TIME_ORIGINS,
    gated_disturbance_from,
)
from ..models import known_joint_names
from ..sim.lockstep import StampGate
from ..wire import ArrayWriter
from .common import (
    LATEST_QOS,
    RELIABLE_QOS,
    ContractNode,
    declare_parameters,
    ns_from_stamp,
    read_state,
    refuse_undeclared_overrides,
    run_node,
)

NODE_NAME = DISTURBANCE_NODE


class DisturbanceNode(ContractNode):
    """Node ``uarm_disturbance``: a shell over :class:`~uarm_control.laws.disturbances.GatedDisturbance`."""

    def __init__(self, **node_options: Any) -> None:
        """``node_options``: ``context``, ``parameter_overrides``, ``cli_args`` (:class:`ContractNode`)."""
        super().__init__(NODE_NAME, **node_options)
        self.parameters = declare_parameters(self, DISTURBANCE_PARAMETERS)
        refuse_undeclared_overrides(self)
        p = self.parameters
        # checked now (profile, time_origin, active_until, a joint of some model); against the plant's
        # own joints once its first state names them
        joints = [j.strip() for j in p["joint"].split(",")]
        known = known_joint_names()
        unknown = [j for j in joints if j not in known]
        if unknown:
            raise ValueError(f"joint {', '.join(unknown)} is not a joint of any model ({', '.join(known)})")
        self.disturbance: GatedDisturbance = gated_disturbance_from(p, joints)
        self.profile_name: str = p["profile"]
        self.joint: str = p["joint"]
        self.experiment_time = p["time_origin"] == TIME_ORIGINS[1]
        #: Answer the next state ahead: only on plant time (in experiment time the value of the next
        #: state can depend on a reference that has not arrived yet).
        self.answer_ahead = bool(p["answer_ahead"]) and not self.experiment_time
        self._previous_ns: int | None = None
        self._answered_ahead_ns: int | None = None
        self._experiment_start_ns: int | None = None
        self.gate = StampGate()
        self.published = 0
        #: Per topic, the :func:`~uarm_control.recording.cdr.message_mark` of the last message published
        #: (an in-process harness waits until a recorder has taken it).
        self.last_marks: dict[str, int] = {}
        self._writer: ArrayWriter | None = None
        self._names: tuple[str, ...] | None = None
        self._pub = self.create_publisher(Float64MultiArray, DISTURBANCE, RELIABLE_QOS)
        self.create_subscription(JointState, JOINT_STATES, self._on_state, LATEST_QOS, raw=True)
        if self.experiment_time:
            self.create_subscription(JointState, REFERENCE, self._on_reference, RELIABLE_QOS)
        self.get_logger().info(f"profile {self.profile_name} on {self.joint} "
                               f"for t < {self.disturbance.active_until:g} s"
                               + ("; answering each next state ahead" if self.answer_ahead else ""))

    def _on_reference(self, msg: JointState) -> None:
        if self._experiment_start_ns is None:
            self._experiment_start_ns = ns_from_stamp(msg.header.stamp)

    def _values_at(self, stamp_ns: int) -> list[float]:
        """Torque per joint at the plant stamp ``stamp_ns``."""
        if not self.experiment_time:
            return self.disturbance.at(stamp_ns * 1e-9)
        values = [0.0] * len(self.disturbance.joint_names)
        if self._experiment_start_ns is not None:  # else the experiment has not started
            value = self.disturbance.torque(stamp_ns * 1e-9 - self._experiment_start_ns * 1e-9)
            for index in self.disturbance.joint_indices:
                values[index] = value
        return values

    def _on_state(self, data: bytes) -> None:
        msg, problem = read_state(data, self.disturbance.joints)  # before the gate: junk never moves it
        if problem is not None:
            self.get_logger().error(f"{JOINT_STATES} message ignored: {problem}", throttle_duration_sec=1.0)
            return
        assert msg is not None  # read_state returns a state whenever it returns no problem
        stamp_ns = msg.stamp_ns
        if not self.gate.first_time(stamp_ns):
            return
        names = msg.name
        if names != self._names:
            try:
                self.disturbance = gated_disturbance_from(self.parameters, list(names))
            except ValueError as error:
                self.get_logger().error(f"{error} ({JOINT_STATES})", throttle_duration_sec=5.0)
                return
            self._names = names
            self._writer = ArrayWriter(len(names))
        assert self._writer is not None  # made with self._names, which these names equal
        if stamp_ns != self._answered_ahead_ns:
            self._answer(stamp_ns)
        previous, self._previous_ns = self._previous_ns, stamp_ns
        if self.answer_ahead and previous is not None and stamp_ns > previous:
            ahead = 2 * stamp_ns - previous
            self._answer(ahead)
            self._answered_ahead_ns = ahead

    def _answer(self, stamp_ns: int) -> None:
        assert self._writer is not None
        self._pub.publish(self._writer.pack(self._values_at(stamp_ns), stamp_ns))
        self.last_marks[DISTURBANCE] = stamp_ns
        self.published += 1


def main(args: list[str] | None = None) -> None:
    """Console script ``disturbance`` (``ros2 run uarm_control disturbance``)."""
    run_node(DisturbanceNode, args)


if __name__ == "__main__":
    main()
