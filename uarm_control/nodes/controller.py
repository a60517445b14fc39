"""``controller``: node ``uarm_controller``, computed torque + robust law with phase switching.

A thin shell over a control program (:class:`~uarm_control.laws.program.ControlProgram`: the APA
program, or a tracking or output-feedback one) and the client-side session around it
(:class:`uarm_control.laws.session.ControlSession`, whose rules the ROS-free loop shares): answers
every new plant state (each stamp once, so it works in lockstep and realtime alike) with

- ``/effort_controller/commands``: motor torques,
- ``/uarm/controller/reference``: desired position and velocity of the joints controlled now,
  stamped with the state it answers,
- ``/uarm/controller/phase`` (transient local) whenever the phase changes,

and calls ``/uarm/<joint>/brake`` when the program needs it. Two rules keep lockstep runs
bit-identical whatever the wall-clock latencies: the command answering the state at which a
brake request is made is held until the plant acknowledges the request on ``/uarm/actuators``
(so the request takes effect at that state's plant time), and brake answers are required by
fixed plant-time deadlines (``brake_settle_time`` after the request) — if one is late the node
holds its answer to that state until it arrives (in lockstep the plant waits). ``law:=ct`` is
computed torque with PD only; ``h2``, ``hinf``, ``h2hinf``, ``mu``
add the discrete controller of that method from ``design_file``. The node's parameters and the
program they build are in :mod:`uarm_control.laws.parameters`; the brake-acknowledgement rule
in :func:`uarm_control.sim.lockstep.requests_registered`. Without ``autostart`` the
program starts at the first state after a call of ``/uarm/controller/start``. If the plant is
reset (``/uarm/reset``: its stamps go backwards in lockstep, the reset count in ``/uarm/actuators``
changes in realtime) the program is reset too, once. The node keeps what is ROS: the brake
calls and their futures, the wall-clock supervision, the publishers and the logs.

Supervision (:mod:`uarm_control.laws.supervision`): a plant that leaves the ROS graph faults the run
in both modes; no wall-clock timeout faults a plant that is alive but slow (``state_timeout`` and
``brake_answer_timeout`` are opt-in for realtime rigs and never count time this node was blocked).
The fault path never raises: phase 255, zero torque, and an engage request to every brake of the
program's joints, sent as soon as (and whenever) the brake service is there; from then on every
state is answered with zero torque (the law is not asked again), so a lockstep plant steps on and
the brakes engage. Every callback is
guarded: an unexpected error is logged with its traceback and faults the run instead of killing the node.
"""
from __future__ import annotations

import functools
import time
import traceback
from collections.abc import Callable
from typing import Any, TypeVar

from rclpy.clock import Clock, ClockType
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt8
from std_srvs.srv import SetBool, Trigger

from ..contract import (
    ACTUATORS,
    COMMANDS,
    CONTROLLER_NODE,
    JOINT_STATES,
    PHASE,
    REFERENCE,
    REFERENCE_PHASE_PREFIX,
    RESET_SERVICE,
    START_SERVICE,
    Phase,
    brake_service,
)
from ..laws.parameters import CONTROLLER_PARAMETERS, control_program_from
from ..laws.program import BrakeRequest, ControlOutput, ControlProgram
from ..laws.session import RUNNING, Answer, ControlSession, Reply
from ..laws.supervision import FaultReason, PlantWatch, SilenceClock
from ..sim.lockstep import ActuatorStatus, StampGate
from ..wire import ArrayWriter, JointStateData, JointStateWriter
from .common import (
    LATCHED_QOS,
    LATEST_QOS,
    RELIABLE_QOS,
    SERVICE_QOS,
    ContractNode,
    declare_parameters,
    ns_from_stamp,
    read_state,
    refuse_undeclared_overrides,
    run_node,
    warm_kernels,
)

NODE_NAME = CONTROLLER_NODE
#: How often the ROS graph is asked whether the plant is still there (wall s).
GRAPH_CHECK_PERIOD = 0.1

_Callback = TypeVar("_Callback", bound=Callable[..., Any])


def _guarded(callback: _Callback) -> _Callback:
    """A callback that never raises: an unexpected error is logged and faults the run."""
    @functools.wraps(callback)
    def run(self: ControllerNode, *args: Any) -> Any:
        try:
            return callback(self, *args)
        except Exception as error:  # noqa: BLE001 - a node never dies of one callback
            self.get_logger().error(f"{callback.__name__}: {error!r}\n{traceback.format_exc()}",
                                    throttle_duration_sec=1.0)
            self._fault(FaultReason.INTERNAL_ERROR.text(f"{callback.__name__}: {error!r}"))
            return args[-1] if args and callback.__name__ == "_on_start" else None
    return run  # type: ignore[return-value]


class ControllerNode(ContractNode):
    """Node ``uarm_controller``."""

    def __init__(self, **node_options: Any) -> None:
        """``node_options``: ``context``, ``parameter_overrides``, ``cli_args`` (:class:`ContractNode`)."""
        super().__init__(NODE_NAME, **node_options)
        p = declare_parameters(self, CONTROLLER_PARAMETERS)
        self.law: str = p["law"]
        #: The program's session: start, resets, brake requests and answers, held command, fault hold.
        self.session = ControlSession(control_program_from(p), autostart=bool(p["autostart"]),
                                      hold_after_done=bool(p["hold_after_done"]))
        self.start_after_subscribers = int(p["start_after_subscribers"])
        self.gate = StampGate()
        self.answered = 0
        #: Per topic, the :func:`~uarm_control.recording.cdr.message_mark` of the last message published
        #: (an in-process harness waits until a recorder has taken it).
        self.last_marks: dict[str, int] = {}
        self.rejected_states = 0
        self.state_timeout = float(p["state_timeout"])
        self.brake_answer_timeout = float(p["brake_answer_timeout"])
        #: Silence of the plant in free wall time (``state_timeout``, opt-in).
        self._state_clock = SilenceClock(time.monotonic())
        #: The plant's ``/joint_states`` publishers at the start of the run (gone: fault).
        self.plant_watch = PlantWatch()
        self._next_graph_check = 0.0
        self._waiting: JointStateData | None = None
        self._published_phase: int | None = None
        #: joint -> (the call of its brake service for the session's unanswered request, clock of its answer)
        self._calls: dict[str, tuple[Future, SilenceClock]] = {}
        #: Joints whose fault-time engage request is still to be sent (their service not there yet).
        self.fault_brakes_pending: set[str] = set()
        #: Joints whose fault-time engage request was sent.
        self.fault_brakes_sent: set[str] = set()
        self._names: tuple[str, ...] | None = None
        self._index: list[int] = []

        refuse_undeclared_overrides(self)
        warm_kernels(p["kernel"])  # before the first state: a compile must not stall the first answer

        self._command_pub = self.create_publisher(Float64MultiArray, COMMANDS, RELIABLE_QOS)
        self._reference_pub = self.create_publisher(JointState, REFERENCE, RELIABLE_QOS)
        self._phase_pub = self.create_publisher(UInt8, PHASE, LATCHED_QOS)
        self._state_sub = self.create_subscription(JointState, JOINT_STATES, self._on_state, LATEST_QOS, raw=True)
        self.create_subscription(JointState, ACTUATORS, self._on_actuators, LATCHED_QOS)
        # one client per joint of the program, made now: the fault path creates nothing
        self._joint_brake_clients = {j: self.create_client(SetBool, brake_service(j), qos_profile=SERVICE_QOS)
                         for j in self.program.joints}
        self._brake_clients = {j: self._joint_brake_clients[j] for j in self.program.brake_joints}
        self.create_service(Trigger, START_SERVICE, self._on_start, qos_profile=SERVICE_QOS)
        self.create_timer(0.01, self._poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
        # the hot path's messages, serialized (uarm_control.wire): one writer per layout
        self._command_writer: ArrayWriter | None = None
        self._reference_writers: dict[tuple, JointStateWriter] = {}
        #: Completed when the program reaches phase 3 (done) or 255 (fault).
        self.finished = Future()
        self._publish_phase(Phase.IDLE)
        self.get_logger().info(f"law {self.law}, targets {p['targets_deg']} deg, "
                               f"{'autostart' if self.session.autostart else 'waiting for ' + START_SERVICE}")

    @property
    def program(self) -> ControlProgram:
        """The control program (the session's)."""
        return self.session.program

    # -- inputs -----------------------------------------------------------------------------------
    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.session.start():
            response.success, response.message = True, "starting at the next plant state"
        else:
            response.success, response.message = False, f"already running (phase {int(self.program.phase)})"
        return response

    def _restart(self, why: str) -> None:
        """The session saw a plant reset (it is back to idle): drop the state, the calls, the watch."""
        self.get_logger().info(f"{why}: program reset")
        self._calls.clear()
        self._waiting = None
        self.gate.forget()
        self.plant_watch.stop()
        self.fault_brakes_pending.clear()
        self._publish_phase(Phase.IDLE)

    @_guarded
    def _on_state(self, data: bytes) -> None:
        msg, problem = read_state(data, self.program.joints)  # before the gate: junk never moves it
        if problem is not None:
            self.rejected_states += 1
            self.get_logger().error(f"{JOINT_STATES} message ignored: {problem}", throttle_duration_sec=1.0)
            return
        assert msg is not None  # read_state returns a state whenever it returns no problem
        stamp = msg.stamp_ns
        if not self.gate.first_time(stamp):
            return
        self._state_clock.heard(time.monotonic())
        if self.session.stamp_seen(stamp):
            self._restart("plant time went backwards (reset)")
        if not self.session.may_answer(self._ready_to_start):
            self.gate.forget()  # not started (or not ready to): a lockstep plant waits and re-publishes this stamp
            return
        self._waiting = msg
        self._answer_waiting()

    def _ready_to_start(self) -> bool:
        """The program starts only when its brake services and its listeners are there:
        otherwise its first brake requests (or a recorder's first messages) would wait on
        discovery, which in realtime costs plant time."""
        if not all(client.service_is_ready() for client in self._brake_clients.values()):
            return False
        return self._reference_pub.get_subscription_count() >= self.start_after_subscribers

    @_guarded
    def _on_actuators(self, msg: JointState) -> None:
        try:
            resets = ActuatorStatus.resets_from(msg.header.frame_id)
            if resets is None:
                raise ValueError(f"frame_id {msg.header.frame_id!r} carries no reset count")
            status = ActuatorStatus(ns_from_stamp(msg.header.stamp), tuple(msg.name), tuple(msg.position),
                                    tuple(msg.velocity), tuple(msg.effort), resets)
            if not (len(status.names) == len(status.brake_engaged) == len(status.brake_pending)
                    == len(status.motor_enabled)):
                raise ValueError(f"{len(status.names)} names but fields of other lengths")
        except (ValueError, TypeError) as error:
            self.get_logger().error(f"malformed {ACTUATORS} ignored: {error}", throttle_duration_sec=1.0)
            return
        answer = self.session.actuators_seen(status)
        if answer.kind is Reply.RESET:  # realtime: stamps go on, the reset shows here only
            self._restart(f"{RESET_SERVICE} called ({ACTUATORS} resets={status.resets})")
        elif answer.kind is Reply.FAULT:
            self._fault(answer.reason)
        elif answer.kind is Reply.COMMAND:  # the held command: the plant shows its brake requests
            self._publish_torque(answer)

    # -- supervision --------------------------------------------------------------------------------
    def _fault(self, reason: str) -> None:
        """Stop the run: phase 255, zero torque, every brake of the program's joints requested.
        Never raises (each step is tried on its own and a failure logged)."""
        try:
            if self.program.phase == Phase.FAULT and self._published_phase == Phase.FAULT:
                return
            self.session.fault(reason)
            self._waiting = None
            self.fault_brakes_pending = set(self.program.joints)
            self.get_logger().error(f"fault: {self.program.fault_reason}; zero torque, brakes requested")
        except Exception as error:  # noqa: BLE001 - the fault path must not raise
            self.get_logger().error(f"fault handling: {error!r}")

        def zero_command() -> None:
            if self._names is not None:
                self._publish_command([0.0] * len(self._names), self.session.last_stamp_ns)

        for step in (lambda: self._publish_phase(Phase.FAULT), zero_command, self._send_fault_brakes):
            try:
                step()
            except Exception as error:  # noqa: BLE001 - e.g. a context shutting down under us
                self.get_logger().error(f"fault handling: {error!r}")

    def _send_fault_brakes(self) -> None:
        """Send the engage request of every joint whose brake service is there (the rest later)."""
        for joint in sorted(self.fault_brakes_pending):
            client = self._joint_brake_clients[joint]
            if client.service_is_ready():
                client.call_async(SetBool.Request(data=True))
                self.fault_brakes_pending.discard(joint)
                self.fault_brakes_sent.add(joint)

    def _plant_publishers(self) -> list[bytes]:
        """DDS endpoint ids of the ``/joint_states`` publishers in the graph now."""
        return [bytes(info.endpoint_gid) for info in self.get_publishers_info_by_topic(self._state_sub.topic_name)]

    def _supervise(self) -> None:
        """Timer: faults for a plant gone from the graph, and the opt-in silence and brake timeouts."""
        now = time.monotonic()
        silence = self._state_clock.tick(now)
        for future, clock in self._calls.values():
            if not future.done():
                clock.tick(now)
        if self.program.phase not in RUNNING:
            return
        if now >= self._next_graph_check:
            self._next_graph_check = now + GRAPH_CHECK_PERIOD
            present = self._plant_publishers()
            if not self.plant_watch.watching:
                self.plant_watch.start(present)
            elif self.plant_watch.gone(present):
                self._fault(FaultReason.PLANT_GONE.text(f"no {JOINT_STATES} publisher of the run is left"))
                return
        if self._state_clock.exceeds(self.state_timeout):
            self._fault(FaultReason.PLANT_SILENT.text(
                f"none on {JOINT_STATES} for {silence:.2f} s (state_timeout {self.state_timeout:g} s)"))
            return
        for joint in self.session.unanswered:
            call = self._calls.get(joint)
            if call is None:
                continue
            future, clock = call
            if not future.done() and clock.exceeds(self.brake_answer_timeout):
                self._fault(FaultReason.BRAKE_UNANSWERED.text(
                    f"{brake_service(joint)} silent for {clock.silent:.1f} s "
                    f"(brake_answer_timeout {self.brake_answer_timeout:g} s)"))
                return

    @_guarded
    def _poll(self) -> None:
        """Timer: supervise, send brake requests whose service appeared, collect answers, retry a waiting state
        (a held command is released by ``/uarm/actuators`` only)."""
        if self.fault_brakes_pending:
            self._send_fault_brakes()
        self._supervise()
        self._collect_brake_answers()
        if self._waiting is not None and not self.session.holding:
            self._answer_waiting()

    # -- brakes -------------------------------------------------------------------------------------
    def _call_if_ready(self, joint: str, engage: bool) -> None:
        """Call ``joint``'s brake service for the session's unanswered request, if the service is there."""
        client = self._brake_clients[joint]
        if client.service_is_ready():
            self._calls[joint] = (client.call_async(SetBool.Request(data=engage)), SilenceClock(time.monotonic()))

    def _send_brake_requests(self, requests: list[BrakeRequest]) -> None:
        """An answer's new requests (the session's now): each replaces its joint's earlier call; call them."""
        for request in requests:
            self._calls.pop(request.joint, None)
        for joint, engage in self.session.unanswered.items():
            if joint not in self._calls:
                self._call_if_ready(joint, engage)

    def _collect_brake_answers(self) -> None:
        """Make the calls whose service appeared; give the session the answers that arrived."""
        for joint, engage in list(self.session.unanswered.items()):
            call = self._calls.get(joint)
            if call is None:
                self._call_if_ready(joint, engage)
                continue
            future = call[0]
            if future.done():
                del self._calls[joint]
                result = future.result()
                if result is None:
                    self.session.brake_answered(joint, False, f"no answer from {brake_service(joint)}")
                else:
                    self.session.brake_answered(joint, result.success, result.message)

    # -- answering ------------------------------------------------------------------------------------
    def _answer_waiting(self) -> None:
        msg = self._waiting
        if msg is None or self.session.holding:
            return
        if self._names != msg.name:
            self._names = msg.name
            self._command_writer = ArrayWriter(len(self._names))
            try:
                self._index = [self._names.index(j) for j in self.program.joints]
            except ValueError:
                self.get_logger().error(f"{JOINT_STATES} names {self._names} lack the joints {self.program.joints}",
                                        throttle_duration_sec=5.0)
                self._waiting = None
                return
        position, velocity = msg.position, msg.velocity
        q = [position[i] for i in self._index]  # finite: state_problem checked it on arrival
        qd = [velocity[i] for i in self._index]
        self._collect_brake_answers()
        answer = self.session.answer(msg.stamp_ns, q, qd)
        if answer.kind is Reply.WAIT:
            return  # a brake answer is due: hold this state until it arrives (the timer retries)
        self._waiting = None
        if answer.kind is Reply.ZERO:
            # the fault hold: every state answered with zero torque, the law no longer asked, so a
            # lockstep plant keeps stepping and the requested brakes engage
            self._publish_torque(answer)
            return
        if answer.kind is Reply.FAULTED:  # the program faulted itself (a refused brake request)
            self._fault(answer.reason)
            return
        output = answer.output
        assert output is not None  # every answer to a state but WAIT carries the program's output
        self._send_brake_requests(output.brake_requests)
        if output.phase != self._published_phase:
            self._publish_phase(output.phase)
        if output.reference_joints:
            self._publish_reference(msg.stamp_ns, output)
        if answer.kind is Reply.FAULT:  # a non-finite torque: never published
            self._fault(answer.reason)
        elif answer.kind is Reply.COMMAND:
            self._publish_torque(answer)
        # HOLD: published once the plant has registered the requests (_on_actuators);
        # SILENT: the program is over, no more commands (a lockstep plant stops here)

    def _publish_torque(self, answer: Answer) -> None:
        """Publish an answer's torques (the program's joints) in the plant's joint order."""
        assert self._names is not None  # set by the state answered
        torque = [0.0] * len(self._names)
        for i, value in zip(self._index, answer.torque):
            torque[i] = value
        self._publish_command(torque, answer.stamp_ns)

    def _publish_reference(self, stamp_ns: int, output: ControlOutput) -> None:
        """``/uarm/controller/reference`` for the state stamped ``stamp_ns`` (effort empty; ``frame_id``
        ``phase=<n>``)."""
        position, velocity = output.reference_position, output.reference_velocity
        key = (tuple(output.reference_joints), len(position), len(velocity), int(output.phase))
        writer = self._reference_writers.get(key)
        if writer is None:  # frame_id "phase=<n>": the phase in which this state was answered
            writer = self._reference_writers[key] = JointStateWriter(
                key[0], frame_id=f"{REFERENCE_PHASE_PREFIX}{key[3]}", lengths=(key[1], key[2], 0))
        self._reference_pub.publish(writer.pack(stamp_ns, position, velocity, ()))
        self.last_marks[REFERENCE] = stamp_ns

    def _publish_command(self, torque: list[float], stamp_ns: int | None) -> None:
        """Publish the answer to the state stamped ``stamp_ns`` (the stamp travels with it, so the
        plant never applies it to another state)."""
        assert self._command_writer is not None  # made with self._names, by the first state answered
        self._command_pub.publish(self._command_writer.pack(torque, stamp_ns))
        if stamp_ns is not None:
            self.last_marks[COMMANDS] = stamp_ns
        self.answered += 1

    def _publish_phase(self, phase: Phase) -> None:
        self._published_phase = int(phase)
        self._phase_pub.publish(UInt8(data=int(phase)))
        self.last_marks[PHASE] = int(phase)
        if phase in (Phase.DONE, Phase.FAULT) and not self.finished.done():
            self.finished.set_result(int(phase))


def main(args: list[str] | None = None) -> None:
    """Console script ``controller`` (``ros2 run uarm_control controller``)."""
    run_node(ControllerNode, args)


if __name__ == "__main__":
    main()
