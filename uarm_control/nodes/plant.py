"""``plant_sim``: node ``uarm_plant``, the emulated rig as ROS 2 topics and services.

A thin shell over :class:`uarm_control.sim.rig.RigSimulator`:

- publishes ``/joint_states`` (and ``/clock`` in lockstep), subscribes
  ``/effort_controller/commands`` and ``/uarm/disturbance``;
- serves ``/uarm/<joint>/brake``, ``/uarm/<joint>/motor`` and ``/uarm/reset``;
- publishes ``/uarm/actuators`` (transient local), an addition to the contract: a
  ``sensor_msgs/JointState`` stamped with the plant time whose ``position[i]`` is 1.0 while
  joint i's brake is engaged (else 0.0), ``velocity[i]`` 1.0 while a brake change of joint i
  waits for its delay, ``effort[i]`` 1.0 while its motor is enabled. It is published when a
  brake or motor request has been registered (the acknowledgement a lockstep client waits for
  before answering the state, so the request takes effect at that state's plant time whatever
  the wall-clock latency), when a brake acts, and on reset.

The services live on a companion node, ``uarm_plant_services``, spun by its own executor
thread, because a brake request is answered only once the brake has actually engaged or
released (after the brake delay, in plant time): in lockstep the plant must keep stepping on
commands while such a request waits, which one single-threaded executor cannot do.

Modes
-----
``lockstep``: publish the state of step k, wait for the next command (and the stamped
disturbance answer, if a disturbance node answers), then advance one period — the rules are
:class:`uarm_control.sim.lockstep.LockstepRules`. While waiting, the current state is
re-published every ``republish_period`` seconds of wall time with the same stamp. The plant
never advances without a command.

``realtime``: a dedicated thread steps the plant on the wall clock at ``rate_hz``, holding
the last command; after ``watchdog_timeout`` without a command, zero torque and every brake engaged.

(One node whose inputs, snapshots, health and services are tied to one lock; the realtime
stepping thread and its period statistics are in :mod:`.plant_realtime`, the services node in
:mod:`.plant_services`, the rules in :mod:`uarm_control.sim.lockstep`.)
"""
from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any, cast

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..contract import (
    ACTUATORS,
    CLOCK,
    COMMANDS,
    DIAGNOSTICS,
    DISTURBANCE,
    JOINT_STATES,
    LOCKSTEP,
    PLANT_INPUTS_NODE,
    PLANT_NODE,
    REALTIME,
    RESET_SERVICE,
    resolve,
)
from ..sim.lockstep import AnswerVerdict, LockstepRules, actuator_status, checked_command, checked_disturbance
from ..sim.parameters import MODEL_PARAMETER, plant_parameter_specs, rig_from
from ..wire import JointStateWriter, clock_bytes
from .common import (
    INPUT_QOS,
    LATCHED_QOS,
    LATEST_INPUT_QOS,
    RELIABLE_QOS,
    ContractNode,
    array_from_bytes,
    declare_parameters,
    refuse_undeclared_overrides,
    run_node,
    stamp_from_ns,
    warm_kernels,
)
from .plant_realtime import RealtimeStats, RealtimeStepping
from .plant_services import PlantServices

NODE_NAME = PLANT_NODE
#: How often the plant publishes its health on /diagnostics (wall s).
DIAGNOSTICS_PERIOD = 1.0
#: ``/diagnostics`` key: the plant has seen a stamped disturbance (from then on, in lockstep, it waits
#: for the disturbance answer of every step); a harness starts the controller only after it.
STAMPED_DISTURBANCE_KEY = "stamped disturbance seen"
#: Realtime: /diagnostics warns when more than this share of the periods since its last report was missed.
MISSED_SHARE_WARNING = 0.05


def _taken_by_the_stepping_thread(data: bytes) -> None:  # pragma: no cover - never spun
    """The callback of the realtime input subscriptions, which no executor ever calls."""


class PlantNode(ContractNode, RealtimeStepping):
    """Node ``uarm_plant``. Call :meth:`destroy_node` to stop its threads.

    Threads and locks: the simulator and the input buffers are guarded by :attr:`lock`; messages
    are built from snapshots taken under it and published after it is released (under a separate
    publishing lock that keeps them in order: a snapshot older than one already published is
    dropped), so a slow publish never blocks a command, a service or the stepping thread.
    """

    def __init__(self, **node_options: Any) -> None:
        """``node_options``: ``context``, ``parameter_overrides``, ``cli_args`` (:class:`ContractNode`)."""
        super().__init__(NODE_NAME, **node_options)
        model_name = declare_parameters(self, [MODEL_PARAMETER])[MODEL_PARAMETER.name]
        p = declare_parameters(self, plant_parameter_specs(model_name))
        refuse_undeclared_overrides(self)
        self.mode: str = p["mode"]
        self.sim = rig_from({MODEL_PARAMETER.name: model_name, **p})
        warm_kernels(self.sim.kernel)  # before the first state: a compile must not stall the first period
        config = self.sim.requested_config
        self.n = self.sim.n
        self.joint_names = list(self.sim.joint_names)
        self.period_ns = self.sim.period_ns
        self.watchdog_timeout = float(p["watchdog_timeout"])
        self.service_timeout = float(p["service_timeout"])
        self.max_disturbance = float(p["max_disturbance"])
        self.max_command = [float(p["max_command_ratio"]) * limit for limit in self.sim.torque_limit.tolist()]
        #: Which command and disturbance answer which state (and the inputs held in realtime).
        self.rules = LockstepRules(self.sim, wait_for_disturbance=bool(p["wait_for_disturbance"]),
                                   strict=bool(p["strict_lockstep"]))

        #: Guards the simulator and the command / disturbance buffers across threads.
        self.lock = threading.Lock()
        self.brake_changed = threading.Condition(self.lock)
        self._publish_lock = threading.Lock()
        self._state_seq = 0          # bumped on every step and reset (under self.lock)
        self._published_state_seq = -1
        self._actuators_seq = 0
        self._published_actuators_seq = -1
        self._last_command_wall = -math.inf
        self._watchdog_tripped = False
        self._reset_count = 0
        self._estop_reported: str | None = None
        self.rejected: dict[str, int] = {COMMANDS: 0, DISTURBANCE: 0}  #: health counters (/diagnostics)
        self.stale_answers = 0
        self.watchdog_trips = 0
        self.command_publishers = 0
        self.last_marks: dict[str, int] = {}  #: per topic, the message_mark of the last message published
        self._missed_window = (0, 0)  # (ticks, missed periods) at the last diagnostics

        self._state_pub = self.create_publisher(JointState, JOINT_STATES, RELIABLE_QOS)
        self._clock_pub = self.create_publisher(ClockMsg, CLOCK, RELIABLE_QOS) if self.mode == LOCKSTEP else None
        self._actuators_pub = self.create_publisher(JointState, ACTUATORS, LATCHED_QOS)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, RELIABLE_QOS)
        # serialized on the hot path (uarm_control.wire), read and checked here. Lockstep: keep-all
        # queues taken by the executor, so a malformed or extra message never displaces a valid
        # answer. Realtime: only the newest valid input of a period matters; the stepping thread
        # takes them itself once per period from a companion node that no executor spins, so a
        # flood costs no Python callback per message (issue 19: 20 000 commands/s starved the loop)
        self._input_node: Node | None = None
        if self.mode == LOCKSTEP:
            self._command_sub = self.create_subscription(Float64MultiArray, COMMANDS, self._on_command,
                                                         INPUT_QOS, raw=True)
            self._disturbance_sub = self.create_subscription(Float64MultiArray, DISTURBANCE,
                                                             self._on_disturbance, INPUT_QOS, raw=True)
        else:
            self._input_node = Node(PLANT_INPUTS_NODE, context=self.context, namespace=self.get_namespace(),
                                    start_parameter_services=False)
            self._command_sub = self._input_node.create_subscription(
                Float64MultiArray, COMMANDS, _taken_by_the_stepping_thread, LATEST_INPUT_QOS, raw=True)
            self._disturbance_sub = self._input_node.create_subscription(
                Float64MultiArray, DISTURBANCE, _taken_by_the_stepping_thread, LATEST_INPUT_QOS, raw=True)
        self._state_writer = JointStateWriter(self.joint_names)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))

        self._running = True
        self._realtime_thread: threading.Thread | None = None
        self.realtime_stats = RealtimeStats()
        if self.mode == LOCKSTEP:
            self.create_timer(float(p["republish_period"]), self._republish,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
            with self.lock:
                state, status = self._state_snapshot(), self._actuators_snapshot()
            self._publish(state, status)
        else:
            # The stepping thread shares the GIL with the executor thread; by default a thread
            # waiting for the GIL asks for it only after 5 ms (sys.getswitchinterval), which
            # showed as 0.8 ms p99 and 5.8 ms worst-case period errors at 1 kHz. Ask sooner.
            sys.setswitchinterval(min(sys.getswitchinterval(), float(p["gil_switch_interval"])))
            self._realtime_thread = threading.Thread(target=self._realtime_loop, name="uarm_plant_realtime",
                                                     daemon=True)
            self._realtime_thread.start()
            self.context.on_shutdown(self._stop_stepping)
        self.service_node = PlantServices(self)
        self.get_logger().info(
            f"{model_name} rig, configuration {self.sim.initial_configuration}, mode {self.mode}, "
            f"{config.rate_hz:g} Hz, {'ideal' if config.ideal else 'non-ideal'}, "
            f"brakes engaged: "
            f"{[self.joint_names[i] for i in self.sim.initial_brakes] or 'none'}")  # not a contract name: the word

    # -- snapshots (under self.lock) and publishing (outside it) -------------------------------
    @property
    def steps_taken(self) -> int:
        """Periods stepped since start."""
        return self.rules.steps_taken

    @property
    def rejected_messages(self) -> int:
        """Messages rejected as malformed, on every input topic."""
        return sum(self.rejected.values())

    def _state_snapshot(self) -> tuple:
        return (self._state_seq, self.rules.stamp_ns, *self.sim.measurement_lists())

    def _actuators_snapshot(self) -> tuple:
        self._actuators_seq += 1
        return (self._actuators_seq, actuator_status(self.sim, self.rules.stamp_ns, self._reset_count))

    def _publish(self, state: tuple | None = None, status: tuple | None = None) -> None:
        """Publish snapshots in order; call without self.lock."""
        with self._publish_lock:
            if state is not None and state[0] >= self._published_state_seq:
                self._published_state_seq = state[0]
                _, stamp_ns, position, velocity, effort = state
                if self._clock_pub is not None:
                    self._clock_pub.publish(clock_bytes(stamp_ns))
                    self.last_marks[CLOCK] = stamp_ns
                self._state_pub.publish(self._state_writer.pack(stamp_ns, position, velocity, effort))
                self.last_marks[JOINT_STATES] = stamp_ns
            if status is not None and status[0] > self._published_actuators_seq:
                self._published_actuators_seq = status[0]
                actuators = status[1]
                msg = JointState()
                msg.header.stamp = stamp_from_ns(actuators.stamp_ns)
                msg.header.frame_id = actuators.frame_id
                msg.name = list(actuators.names)
                msg.position = list(actuators.brake_engaged)
                msg.velocity = list(actuators.brake_pending)
                msg.effort = list(actuators.motor_enabled)
                self._actuators_pub.publish(msg)

    def _after_step(self, brakes_changed: bool) -> tuple[tuple, tuple | None]:
        """Snapshots after a step (under self.lock): the state, and the actuators if they changed."""
        self._state_seq += 1
        status = None
        if brakes_changed:
            status = self._actuators_snapshot()
            self.brake_changed.notify_all()
        return self._state_snapshot(), status

    def _waiting_for_disturbance(self) -> bool:
        return self.rules.waiting_for_disturbance(self._disturbance_sub.get_publisher_count())

    def _republish(self) -> None:
        with self.lock:
            state = self._state_snapshot()
            waiting = self.rules.command_ready and self._waiting_for_disturbance()
            time_s = self.sim.time
        self._publish(state)
        if waiting:
            self.get_logger().warning(f"lockstep: waiting for the {DISTURBANCE} answer to t={time_s:.4f} s",
                                      throttle_duration_sec=2.0)

    # -- health ---------------------------------------------------------------------------------------
    def _check_estop(self) -> None:
        cause = self.sim.estop_cause
        if cause is not None and self._estop_reported != cause:
            self._estop_reported = cause
            self.get_logger().error(f"EMERGENCY STOP at t={self.sim.time:.4f} s: {cause}; torque zero, every brake "
                                    f"engaged; {RESET_SERVICE} clears it")
            self._publish_diagnostics()

    def diagnostics(self) -> DiagnosticStatus:
        """The plant's health as one ``DiagnosticStatus``."""
        estop = self.sim.estop_cause
        status = DiagnosticStatus(name=NODE_NAME, hardware_id=self.sim.config.model)
        ticks = self.realtime_stats.ticks + self.realtime_stats.missed_periods
        window = (ticks - self._missed_window[0], self.realtime_stats.missed_periods - self._missed_window[1])
        self._missed_window = (ticks, self.realtime_stats.missed_periods)
        if estop is not None:
            status.level, status.message = DiagnosticStatus.ERROR, f"emergency stop: {estop}"
        elif self._watchdog_tripped:
            status.level, status.message = DiagnosticStatus.WARN, "watchdog tripped: no command"
        elif window[0] and window[1] > MISSED_SHARE_WARNING * window[0]:
            status.level = DiagnosticStatus.WARN
            status.message = f"missed {window[1]} of {window[0]} periods since the last report"
        elif self.command_publishers > 1:
            status.level, status.message = DiagnosticStatus.WARN, f"{self.command_publishers} publishers on {COMMANDS}"
        else:
            status.level, status.message = DiagnosticStatus.OK, "running"
        values: dict[str, object] = {f"rejected {topic}": count for topic, count in self.rejected.items()}
        values.update({"stale answers ignored": self.stale_answers,
                       "unstamped answers ignored (strict_lockstep)": self.rules.unstamped_ignored,
                       "emergency stop": estop or "",
                       "overruns (missed periods)": self.realtime_stats.missed_periods,
                       "watchdog trips": self.watchdog_trips, f"publishers on {COMMANDS}": self.command_publishers,
                       "steps": self.rules.steps_taken, "plant time (s)": f"{self.sim.time:.4f}",
                       STAMPED_DISTURBANCE_KEY: self.rules.stamped_disturbance_seen,
                       "resets": self._reset_count})
        status.values = [KeyValue(key=key, value=str(value)) for key, value in values.items()]
        return status

    def _publish_diagnostics(self) -> None:
        publishers = self._command_sub.get_publisher_count()
        if publishers > 1 and publishers != self.command_publishers:
            self.get_logger().warning(f"{publishers} publishers on {self._command_sub.topic_name}: "
                                      "their answers interleave")
        self.command_publishers = publishers
        with self.lock:
            status = self.diagnostics()
            stamp = stamp_from_ns(self.rules.stamp_ns)
        message = DiagnosticArray(status=[status])
        message.header.stamp = stamp
        self._diagnostics_pub.publish(message)

    # -- inputs ---------------------------------------------------------------------------------------
    def _reject(self, topic: str, error: Exception) -> None:
        self.rejected[topic] += 1
        self.get_logger().error(f"rejected message on {resolve(topic, self.get_namespace())}: {error}",
                                throttle_duration_sec=1.0)

    def _on_command(self, data: bytes) -> None:
        try:
            msg = array_from_bytes(data)
            command = checked_command(msg.data, cast("Sequence[float]", self.sim.motor_mask), self.max_command)
        except ValueError as error:  # MalformedMessage included
            self._reject(COMMANDS, error)
            return
        stamp = msg.stamp_ns
        with self.lock:
            verdict = self.rules.offer_command(command, stamp)
            if verdict is AnswerVerdict.OTHER_STEP:
                assert stamp is not None  # OTHER_STEP is only the verdict on a stamped answer
                self.stale_answers += 1
                self.get_logger().warning(f"command for t={stamp * 1e-9:.4f} s arrived at "
                                          f"t={self.sim.time:.4f} s: ignored", throttle_duration_sec=1.0)
                return
            if verdict is AnswerVerdict.UNSTAMPED:
                self.get_logger().warning("unstamped command ignored (strict_lockstep)", throttle_duration_sec=1.0)
                return
            self._last_command_wall = time.monotonic()
            state, status = self._advance_if_ready()
        self._publish(state, status)
        self._check_estop()

    def _on_disturbance(self, data: bytes) -> None:
        try:
            msg = array_from_bytes(data)
            disturbance = checked_disturbance(msg.data, self.n, self.max_disturbance)
        except ValueError as error:
            self._reject(DISTURBANCE, error)
            return
        stamp = msg.stamp_ns
        with self.lock:
            verdict = self.rules.offer_disturbance(disturbance, stamp)
            if verdict is AnswerVerdict.OTHER_STEP:
                assert stamp is not None  # OTHER_STEP is only the verdict on a stamped answer
                self.stale_answers += 1
                self.get_logger().warning(
                    f"disturbance for t={stamp * 1e-9:.4f} s arrived at t={self.sim.time:.4f} s: not applied",
                    throttle_duration_sec=1.0)
                return
            if verdict is AnswerVerdict.UNSTAMPED:
                self.get_logger().warning("unstamped disturbance ignored (strict_lockstep)", throttle_duration_sec=1.0)
                return
            if verdict is AnswerVerdict.AHEAD:  # the next step's: kept until the plant gets there
                return
            state, status = self._advance_if_ready()
        self._publish(state, status)
        self._check_estop()

    def _advance_if_ready(self) -> tuple[tuple | None, tuple | None]:
        """Lockstep, under self.lock: one period once the command (and expected disturbance) for this
        step arrived; the snapshots to publish."""
        brakes_changed = self.rules.advance_if_ready(self._disturbance_sub.get_publisher_count())
        if brakes_changed is None:
            return None, None
        return self._after_step(brakes_changed)

    # -- services (called from the services node's threads) --------------------------------------
    def set_brake(self, joint: int, engage: bool) -> tuple[bool, str]:
        """Request a brake change and wait until the brake is in that state. Realtime: at most
        ``service_timeout`` s of wall time; lockstep: as long as it takes (the brake acts in plant
        time, which advances only on commands; a slow client is not a failure)."""
        name = self.joint_names[joint]
        word = "engaged" if engage else "released"
        deadline = time.monotonic() + self.service_timeout if self.mode == REALTIME else math.inf
        with self.brake_changed:
            if self.sim.estop_cause is not None and not engage:
                return False, (f"{name} brake stays engaged: emergency stop ({self.sim.estop_cause}); "
                               f"call {RESET_SERVICE}")
            self.sim.request_brake(joint, engage)
            status = self._actuators_snapshot()  # the acknowledgement: registered at this plant time
        self._publish(status=status)
        with self.brake_changed:
            reset_revision = self._reset_count
            while self.sim.brake_state(joint) != engage:
                if self._reset_count != reset_revision:
                    return False, f"{name} brake request cancelled by {RESET_SERVICE}"
                if not self.sim.brake_pending(joint):
                    return False, f"{name} brake request superseded by a later request"
                if not self._running:
                    return False, f"{name} brake request cancelled: the plant is shutting down"
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    return False, (f"{name} brake not yet {word} after {self.service_timeout:g} s wall time; "
                                   f"the request stays pending")
                self.brake_changed.wait(min(remaining, 0.5))
            return True, f"{name} brake {word} at t={self.sim.time:.4f} s"

    def set_motor(self, joint: int, enabled: bool) -> tuple[bool, str]:
        with self.lock:
            self.sim.set_motor(joint, enabled)
            status = self._actuators_snapshot()
            message = (f"{self.joint_names[joint]} motor {'enabled' if enabled else 'disabled'} "
                       f"at t={self.sim.time:.4f} s")
        self._publish(status=status)
        return True, message

    def reset(self) -> tuple[bool, str]:
        with self.brake_changed:
            self.sim.reset()
            self._reset_count += 1
            self._estop_reported = None
            self.rules.clear_inputs()
            if self.mode == REALTIME:
                self.rules.time_base_ns = self.get_clock().now().nanoseconds
            self._state_seq += 1
            state, status = self._state_snapshot(), self._actuators_snapshot()
            self.brake_changed.notify_all()
        self._publish(state, status)
        return True, "rig reset to its configured initial state"

    # -- lifecycle ----------------------------------------------------------------------------------
    def destroy_node(self) -> None:
        self._stop_stepping()
        with self.brake_changed:
            self.brake_changed.notify_all()  # waiting brake calls see _running false and return
        self.service_node.close()
        if self._input_node is not None:
            self._input_node.destroy_node()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Console script ``plant_sim`` (``ros2 run uarm_control plant_sim``)."""
    run_node(PlantNode, args)


if __name__ == "__main__":
    main()
