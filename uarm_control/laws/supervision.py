"""How a controller tells a dead plant from a slow one (pure rules, no ROS).

Lockstep exists so that a run's result never depends on the machine, so no wall-clock timeout may
fault a plant that is alive but slow. A plant is *dead* when it has left the ROS graph: every
``/joint_states`` publisher that was there when the run started is gone. DDS removes a dead
process's participant when its lease runs out; the shipped Fast DDS profiles announce a 2-s lease
(``uarm_control/fastdds_*.xml``), so a killed plant is seen within ≈ 2 s, in both modes, whatever
the load (the lease is asserted by Fast DDS's own threads, which need no Python interpreter).

Two wall-clock checks remain, both **off by default** and meant for realtime rigs only:
``state_timeout`` (an alive plant that publishes nothing) and ``brake_answer_timeout`` (a brake
call unanswered). Their clocks (:class:`SilenceClock`) never count time during which the
supervising node itself was blocked (a long callback, a compile, a stalled machine): only the
time the node was free to hear the plant counts.

:class:`FaultReason` lists every reason a controller faults a run; ``test/test_reliability.py``
drives each one and checks what the node does then (alive, zero torque, phase 255, brakes
requested).
"""
from __future__ import annotations

import math
from collections.abc import Collection, Iterable
from enum import Enum

__all__ = ["FaultReason", "SilenceClock", "PlantWatch", "STALL"]

#: A gap between two supervision ticks longer than this (wall s) means the supervising node was
#: blocked (its own long callback, a busy machine): that gap is not counted as anyone's silence.
STALL = 0.1


class FaultReason(Enum):
    """Why a controller faults its run (the start of its ``fault_reason``)."""

    PLANT_GONE = "plant left the graph"
    """Every ``/joint_states`` publisher seen at the start of the run has left the ROS graph."""
    PLANT_SILENT = "no plant state"
    """``state_timeout`` (opt-in, realtime) of free wall time without a new state."""
    BRAKE_REFUSED = "brake request refused"
    """The plant answered a brake call with ``success = false``."""
    BRAKE_UNANSWERED = "no brake answer"
    """``brake_answer_timeout`` (opt-in) of free wall time without an answer."""
    ACTUATOR_CHANGED = "actuator changed"
    """``/uarm/actuators`` shows a motor disabled or a brake switched by someone else."""
    NONFINITE_OUTPUT = "non-finite control output"
    """The law computed a torque that is not finite (it is never published)."""
    INTERNAL_ERROR = "internal error"
    """An unexpected exception in one of the node's callbacks (logged with its traceback)."""

    def text(self, detail: str) -> str:
        """``"<reason>: <detail>"``, the fault reason a node reports."""
        return f"{self.value}: {detail}" if detail else self.value


class SilenceClock:
    """Wall time a peer has been silent, counting only time the watching node was free.

    Call :meth:`heard` when the peer speaks and :meth:`tick` from a periodic timer; a gap between
    ticks longer than ``stall`` (the node itself was blocked: its own long callback, or a busy
    machine that did not run it) is not counted, so the peer is judged only on time it could have
    been heard in.
    """

    def __init__(self, now: float, stall: float = STALL) -> None:
        if not stall > 0.0:
            raise ValueError(f"stall must be > 0, got {stall}")
        self.stall = float(stall)
        self.silent = 0.0
        self._last_tick = float(now)

    def heard(self, now: float) -> None:
        """The peer spoke at ``now``."""
        self.silent = 0.0
        self._last_tick = max(self._last_tick, float(now))

    def tick(self, now: float) -> float:
        """A supervision tick at ``now``; returns the counted silence (s)."""
        gap = float(now) - self._last_tick
        self._last_tick = float(now)
        if 0.0 < gap <= self.stall:
            self.silent += gap
        return self.silent

    def exceeds(self, limit: float) -> bool:
        """The counted silence is beyond ``limit`` (``limit`` ≤ 0 or infinite: never)."""
        return 0.0 < limit < math.inf and self.silent > limit


class PlantWatch:
    """Which ``/joint_states`` publishers the run depends on, and whether they are gone.

    :meth:`start` takes the publishers present when the run starts (their DDS endpoint ids);
    :meth:`gone` is true once none of them is in the graph any more. A publisher that appears
    later (a second plant, a test probe) is not the plant this run started with.
    """

    def __init__(self) -> None:
        self.publishers: frozenset[bytes] = frozenset()

    def start(self, publishers: Iterable[bytes]) -> None:
        self.publishers = frozenset(publishers)

    def stop(self) -> None:
        self.publishers = frozenset()

    @property
    def watching(self) -> bool:
        return bool(self.publishers)

    def gone(self, present: Collection[bytes]) -> bool:
        """True when every publisher taken at :meth:`start` is missing from ``present``."""
        return self.watching and self.publishers.isdisjoint(present)
