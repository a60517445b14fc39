"""The realtime plant's stepping thread and its period statistics.

:class:`RealtimeStepping` is a part of :class:`~uarm_control.nodes.plant.PlantNode` (a mixin): a
dedicated thread steps the rig on the wall clock at ``rate_hz``, taking the newest valid command
and disturbance itself once per period from subscriptions no executor spins (no Python callback
per message), holding the last command, and after ``watchdog_timeout`` without one applying zero
torque with every brake engaged. What it uses of the node is declared below.
"""
from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ..contract import COMMANDS, DISTURBANCE
from ..sim.lockstep import checked_command, checked_disturbance
from .common import array_from_bytes

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.impl.rcutils_logger import RcutilsLogger
    from rclpy.subscription import Subscription

    from ..sim.lockstep import LockstepRules
    from ..sim.rig import RigSimulator

__all__ = ["RealtimeStats", "RealtimeStepping"]


class RealtimeStats:
    """Period statistics of the realtime loop (wall clock)."""

    def __init__(self) -> None:
        self.intervals: list[float] = []
        self.missed_periods = 0
        self.ticks = 0

    def record(self, now: float, last: float | None, period: float, missed: int) -> None:
        self.ticks += 1
        self.missed_periods += missed
        if last is not None and len(self.intervals) < 10_000_000:
            self.intervals.append(now - last)

    def summary(self, period: float) -> dict[str, float]:
        """p50 / p99 / max of |interval - period| (s) and the share of missed periods."""
        if not self.intervals:
            return {"ticks": self.ticks, "missed_share": 0.0}
        error = np.abs(np.asarray(self.intervals) - period)
        return {"ticks": self.ticks, "p50": float(np.percentile(error, 50)),
                "p99": float(np.percentile(error, 99)), "max": float(error.max()),
                "missed_share": self.missed_periods / max(1, self.ticks + self.missed_periods)}


class RealtimeStepping:
    """The realtime stepping thread of the plant node (see the module docstring)."""

    # what the plant node provides (declared for the type checker; set by PlantNode.__init__)
    sim: RigSimulator
    rules: LockstepRules
    lock: threading.Lock
    n: int
    max_command: list[float]
    max_disturbance: float
    watchdog_timeout: float
    watchdog_trips: int
    realtime_stats: RealtimeStats
    _running: bool
    _realtime_thread: threading.Thread | None
    _last_command_wall: float
    _watchdog_tripped: bool
    _command_sub: Subscription
    _disturbance_sub: Subscription

    if TYPE_CHECKING:
        @property
        def context(self) -> Context: ...

        def get_clock(self) -> Any: ...

        def get_logger(self) -> RcutilsLogger: ...

        def _state_snapshot(self) -> tuple: ...

        def _actuators_snapshot(self) -> tuple: ...

        def _publish(self, state: tuple | None = None, status: tuple | None = None) -> None: ...

        def _after_step(self, brakes_changed: bool) -> tuple[tuple, tuple | None]: ...

        def _check_estop(self) -> None: ...

        def _reject(self, topic: str, error: Exception) -> None: ...

    def _take_newest(self, subscription, topic: str, check):
        """Realtime, the stepping thread: take every message waiting on ``subscription`` (keep-last
        10) and return the newest one ``check`` accepts (``check(ArrayData)``; ``ValueError``:
        rejected and counted), ``None`` if none."""
        waiting = []
        while True:
            # rclpy's own take, as its executors call it (the subscription is on no executor)
            with subscription.handle:
                taken = subscription.handle.take_message(subscription.msg_type, True)
            if taken is None:
                break
            waiting.append(taken[0])
        for data in reversed(waiting):
            try:
                return check(array_from_bytes(data))
            except ValueError as error:  # MalformedMessage included
                self._reject(topic, error)
        return None

    def _checked_realtime_command(self, msg) -> list[float]:
        return checked_command(msg.data, cast("Sequence[float]", self.sim.motor_mask), self.max_command)

    def _checked_realtime_disturbance(self, msg) -> tuple[list[float], int | None]:
        return checked_disturbance(msg.data, self.n, self.max_disturbance), msg.stamp_ns

    def _watchdog(self, now: float) -> list[float]:
        """Realtime, under self.lock: the command to apply; after ``watchdog_timeout`` without one
        (once armed by a first command) zero torque and every brake engaged."""
        if not math.isfinite(self._last_command_wall) or now - self._last_command_wall <= self.watchdog_timeout:
            self._watchdog_tripped = False
            return self.rules.command
        if not self._watchdog_tripped:
            self._watchdog_tripped = True
            self.watchdog_trips += 1
            for joint in range(self.n):
                self.sim.request_brake(joint, True)
            self.get_logger().warning(f"no command for {self.watchdog_timeout:g} s: zero torque, every brake "
                                      f"engaged (release them with the brake services)")
        return [0.0] * self.n

    def _stop_stepping(self) -> None:
        """Stop the realtime stepping thread (destroy, or the context shutting down)."""
        self._running = False
        thread = self._realtime_thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2.0)

    def _realtime_loop(self) -> None:
        try:
            self._step_realtime()
        except Exception as error:  # noqa: BLE001 - e.g. the context shut down under a publish
            if self._running and self.context.ok():
                self.get_logger().error(f"realtime stepping stopped: {error!r}")
                raise

    def _step_realtime(self) -> None:
        period = self.sim.period
        status: tuple | None  # the actuators snapshot; after a step only if the brakes changed
        with self.lock:
            self.rules.time_base_ns = self.get_clock().now().nanoseconds
            state, status = self._state_snapshot(), self._actuators_snapshot()
        self._publish(state, status)
        next_tick = time.perf_counter() + period
        last = None
        while self._running:
            delay = next_tick - time.perf_counter()
            if delay > 0.0:
                time.sleep(delay)
            now = time.perf_counter()
            missed = max(0, int((now - next_tick) / period))
            command = self._take_newest(self._command_sub, COMMANDS, self._checked_realtime_command)
            disturbance = self._take_newest(self._disturbance_sub, DISTURBANCE, self._checked_realtime_disturbance)
            with self.lock:
                if not self._running:
                    break
                if command is not None:
                    self.rules.command, self._last_command_wall = command, time.monotonic()
                if disturbance is not None:  # held from now on
                    self.rules.disturbance = disturbance[0]
                    self.rules.stamped_disturbance_seen |= disturbance[1] is not None
                command = self._watchdog(time.monotonic())
                revision = self.sim.brake_revision
                for _ in range(1 + missed):  # plant time stays locked to the wall clock
                    self.sim.advance(command, self.rules.disturbance)
                self.rules.steps_taken += 1 + missed
                state, status = self._after_step(self.sim.brake_revision != revision)
            if not self._running:
                break
            self._publish(state, status)
            self._check_estop()
            self.realtime_stats.record(now, last, period, missed)
            last = now
            next_tick += (1 + missed) * period
