"""Small helpers shared by the rclpy node shells: QoS, executors, parameter declaration, messages.

The contract's names (topics, services, phases, …) are in :mod:`uarm_control.contract`.
"""
from __future__ import annotations

import difflib
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any, TypeVar

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from .. import kernels
from ..contract import (
    ParameterSpec,
    array_stamp_label,
    parse_array_stamp_label,
)
from ..network import configure, describe
from ..wire import (
    ArrayData,
    JointStateData,
    MalformedMessage,
    UnsupportedEncoding,
    read_float64_array,
    read_joint_state,
)

#: Reliable, keep-last: every lockstep message must arrive.
RELIABLE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
#: Reliable, depth 1: for inputs where only the newest sample matters. In lockstep there is
#: never more than one in flight; in realtime a node that fell behind answers the freshest
#: state instead of working through a queue of stale ones (which adds latency every period).
LATEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: Reliable, keep-all: the plant's inputs. Every message is taken in order, so a malformed or an
#: extra message (another publisher, a stale answer, a flood) never displaces the valid answer in
#: the queue; a flooding publisher is slowed down by flow control instead.
INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: Best effort, keep-last 10: a realtime plant's inputs, taken by its stepping thread once per period
#: (the newest valid one counts; a few are kept so a malformed newest one does not hide a valid one
#: just before it). Best effort: a realtime command is a stream refreshed every period, a lost one is
#: a late one (the watchdog covers silence), and without the reliable protocol's acknowledgements a
#: flood costs the plant less: measured here under 20 000 commands/s, 93–99 % of the periods kept
#: (reliable: 88–97 %); both match reliable and best-effort publishers.
LATEST_INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
                              durability=DurabilityPolicy.VOLATILE)
#: Reliable, keep-all: every service (brake, motor, reset, start) and its clients. rclpy's default
#: (keep-last 10) drops requests beyond ten in flight: 50 concurrent ``/uarm/reset`` calls saw 10–11
#: answers; keep-all answers every one (the queue is bounded only by memory).
SERVICE_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: Transient local (latched): late joiners get the last value (controller phase).
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


# -- nodes -----------------------------------------------------------------------------------------
class ContractNode(Node):
    """An rclpy node built the way every node of this package is: on a given context (in-process
    runs and tests give each run its own), with parameter overrides (in-process) or the command
    line's ``--ros-args`` (executables)."""

    def __init__(self, name: str, *, context: Context | None = None,
                 parameter_overrides: Sequence[Any] | None = None,
                 cli_args: Sequence[str] | None = None) -> None:
        super().__init__(name, context=context, parameter_overrides=list(parameter_overrides or []),
                         cli_args=list(cli_args) if cli_args is not None else None)


# -- parameters ----------------------------------------------------------------------------------
def declare_parameters(node: Node, specs: Iterable[ParameterSpec]) -> dict[str, Any]:
    """Declare ``specs`` on ``node`` and return their current values by name."""
    values: dict[str, Any] = {}
    for spec in specs:
        node.declare_parameter(spec.name, spec.default, ParameterDescriptor(description=spec.description))
        value = node.get_parameter(spec.name).value
        if isinstance(spec.default, list):
            value = list(value) if value is not None else []
        values[spec.name] = value
    return values


#: Parameters rclpy itself declares on every node (not ours to refuse).
RCLPY_PARAMETERS = ("use_sim_time",)


def refuse_undeclared_overrides(node: Node) -> None:
    """``ValueError`` naming every parameter override (``-p``, a params file, in-process overrides)
    that ``node`` did not declare: rclpy ignores them silently, so a typo (``lawz:=h2``) would run
    the default. Call once every parameter is declared."""
    # rclpy keeps the overrides only in this attribute (no public accessor in Jazzy)
    given = getattr(node, "_parameter_overrides", {})
    unknown = sorted(name for name in given if not node.has_parameter(name) and name not in RCLPY_PARAMETERS)
    if not unknown:
        return
    declared = sorted(node.get_parameters_by_prefix(""))
    hints = []
    for name in unknown:
        close = difflib.get_close_matches(name, declared, n=1)
        hints.append(f"{name!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    raise ValueError(f"{node.get_name()} has no parameter {', '.join(hints)}")


def warm_kernels(kernel: str) -> None:
    """Load (or compile) the numba kernels now unless ``kernel`` is ``python``: a node does it before it
    answers its first state, so the first period is not a 0.3–10 s stall."""
    if kernel != kernels.PYTHON:
        kernels.warm_up()


# -- executors -----------------------------------------------------------------------------------
def make_executor(context: Context | None = None):
    """The fastest single-threaded executor available (rclpy's EventsExecutor if present).

    Measured here: ``rclpy.experimental.EventsExecutor`` runs the lockstep loop several
    times faster than ``SingleThreadedExecutor``; MultiThreadedExecutor is far slower.
    """
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # older rclpy
        return rclpy.executors.SingleThreadedExecutor(context=context)
    # EventsExecutor() calls faulthandler.enable(), which needs a real stderr file descriptor;
    # under a notebook or pytest's capsys sys.stderr has none: hand it the process's own.
    stderr = sys.stderr
    try:
        stderr.fileno()
    except (AttributeError, OSError, ValueError):
        sys.stderr = sys.__stderr__
    try:
        return EventsExecutor(context=context)
    finally:
        sys.stderr = stderr


def spin_until_shutdown(executor, context: Context | None = None,
                        stop: threading.Event | None = None) -> None:
    """Spin ``executor`` until its context shuts down or ``stop`` is set (Ctrl-C, SIGTERM).

    Not ``executor.spin()``: measured here, this rclpy's EventsExecutor busy-waits in
    ``spin()`` (100 % of a core while idle) but sleeps in ``spin_until_future_complete``.
    """
    context = context or rclpy.get_default_context()
    done = Future()
    context.on_shutdown(lambda: done.done() or done.set_result(None))
    failures: list[float] = []
    while context.ok() and not done.done() and not (stop is not None and stop.is_set()):
        try:
            executor.spin_until_future_complete(done, timeout_sec=0.1)
        except RuntimeError as error:
            # Seen here under load in realtime: this rclpy's EventsExecutor raising "Unable to
            # convert call argument '0' to Python object" out of one dispatch. A node must not
            # die of one bad event: log it and go on, unless it keeps happening.
            now = time.monotonic()
            failures = [t for t in failures if now - t < 1.0] + [now]
            rclpy.logging.get_logger("uarm_control").error(f"executor error (continuing): {error}")
            if len(failures) > 20:
                raise


#: Errors a node raises on bad parameters or files: reported in one line, exit status 2.
STARTUP_ERRORS: tuple[type[BaseException], ...] = (ValueError, TypeError, KeyError, OSError, RuntimeError,
                                                  ParameterException)


_NodeT = TypeVar("_NodeT", bound=Node)


def run_node(factory: Callable[[], _NodeT], args: list[str] | None = None,
             before_close: Callable[[Any, _NodeT], None] | None = None) -> None:
    """The ``main()`` of a node executable: init, spin until Ctrl-C / SIGTERM, clean up.

    A node that cannot start (a bad parameter, an unreadable or refused design file) prints one
    line ``<executable>: error: <reason>`` on stderr and exits with status 2, without a traceback.
    SIGINT and SIGTERM stop it cleanly, exit status 0: the spin loop ends, ``before_close(executor,
    node)`` runs (the recorder takes what is queued), the node is destroyed (its threads stopped)
    and only then is the ROS context shut down, so nothing publishes on a dead context.
    """
    network = configure()
    stop = threading.Event()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    node = None
    executor = None
    try:
        try:
            node = factory()
        except STARTUP_ERRORS as error:
            name = os.path.basename(sys.argv[0]) or "node"
            print(f"{name}: error: {error}", file=sys.stderr, flush=True)
            raise SystemExit(2) from None
        node.get_logger().info(describe(network))
        executor = make_executor()
        executor.add_node(node)
        if not stop.is_set():
            spin_until_shutdown(executor, stop=stop)
        if before_close is not None:
            before_close(executor, node)
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown()


# -- messages ------------------------------------------------------------------------------------
def stamp_from_ns(ns: int) -> Time:
    """``builtin_interfaces/Time`` for an integer number of nanoseconds."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def ns_from_stamp(stamp: Time) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def joint_state_from_bytes(data: bytes) -> JointStateData:
    """A serialized ``sensor_msgs/JointState`` (a raw subscription's message), read.

    Plain CDR is read by :func:`uarm_control.wire.read_joint_state`; another encapsulation
    (XCDR2 from some other client) by rclpy's deserializer.

    Raises
    ------
    MalformedMessage
        The bytes are not a JointState.
    """
    try:
        return read_joint_state(data)
    except UnsupportedEncoding:
        msg = _deserialized(data, JointState)
        return JointStateData(ns_from_stamp(msg.header.stamp), msg.header.frame_id, tuple(msg.name),
                              tuple(msg.position), tuple(msg.velocity), tuple(msg.effort))


def array_from_bytes(data: bytes) -> ArrayData:
    """A serialized ``std_msgs/Float64MultiArray``, read (as :func:`joint_state_from_bytes`).

    Raises
    ------
    MalformedMessage
        The bytes are not a Float64MultiArray.
    """
    try:
        return read_float64_array(data)
    except UnsupportedEncoding:
        msg = _deserialized(data, Float64MultiArray)
        return ArrayData(tuple((d.label, d.size, d.stride) for d in msg.layout.dim), msg.layout.data_offset,
                         tuple(msg.data))


def _deserialized(data: bytes, msg_type: type) -> Any:
    try:
        return deserialize_message(data, msg_type)
    except Exception as error:  # rclpy raises a bare RuntimeError-like error on bad bytes
        raise MalformedMessage(f"not a {msg_type.__name__}: {error}") from None


def state_problem(msg: Any, joints: Sequence[str]) -> str | None:
    """Why a ``JointState`` (a message object or :class:`~uarm_control.wire.JointStateData`) is not
    a usable plant state for ``joints`` (``None`` if it is): names missing, field lengths
    different from the names', non-finite position or velocity."""
    names = list(msg.name)
    missing = [j for j in joints if j not in names]
    if missing:
        return f"names {names} lack {missing}"
    n = len(names)
    if len(msg.position) != n or len(msg.velocity) != n:
        return f"{n} names but {len(msg.position)} positions and {len(msg.velocity)} velocities"
    if not all(math.isfinite(x) for x in msg.position) or not all(math.isfinite(x) for x in msg.velocity):
        return "non-finite position or velocity"
    return None


def read_state(data: bytes, joints: Sequence[str]) -> tuple[JointStateData | None, str | None]:
    """A raw ``/joint_states`` message checked as a plant state for ``joints``: ``(state, None)``, or
    ``(None, why)`` if it is malformed or not usable (:func:`state_problem`)."""
    try:
        msg = joint_state_from_bytes(data)
    except MalformedMessage as error:
        return None, str(error)
    problem = state_problem(msg, joints)
    return (None, problem) if problem is not None else (msg, None)


def stamped_array(values: Sequence[float], stamp_ns: int | None = None,
                  reuse: Float64MultiArray | None = None) -> Float64MultiArray:
    """A ``/uarm/disturbance`` or ``/effort_controller/commands`` message; with ``stamp_ns`` it says
    which plant state it answers.

    The stamp travels in the (otherwise free) label of the array's single layout dimension,
    so the message stays a plain ``Float64MultiArray`` of one torque per joint. ``reuse``
    fills that message object instead of making a new one (a publisher's hot path).
    """
    msg = reuse if reuse is not None else Float64MultiArray()
    msg.data = [float(v) for v in values]
    if stamp_ns is None:
        msg.layout.dim = []
    else:
        n = len(values)
        if len(msg.layout.dim) == 1:
            dim = msg.layout.dim[0]
            dim.label, dim.size, dim.stride = array_stamp_label(stamp_ns), n, n
        else:
            msg.layout.dim = [MultiArrayDimension(label=array_stamp_label(stamp_ns), size=n, stride=n)]
    return msg


def array_stamp(msg: Float64MultiArray) -> int | None:
    """The plant stamp (ns) an array message answers, or ``None`` if it is unstamped."""
    return parse_array_stamp_label(msg.layout.dim[0].label) if msg.layout.dim else None
