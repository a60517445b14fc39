"""Which time stamps a recorded message's bag entry.

``plant`` (default): plant time. In lockstep the wall-clock receive time says nothing (the
plant runs as fast as its clients answer), so every entry is stamped with the plant time it
belongs to: a message's own stamp when it has one (the header of ``/joint_states`` and
``/uarm/controller/reference``, ``/clock``'s clock, the ``stamp_ns=`` label of a stamped
``/uarm/disturbance``), otherwise the latest plant time seen on the plant's own topics
(``/joint_states``, ``/clock``): a command or a phase change answers the state just
received. Realtime plants stamp with the ROS clock, so this works there too.

``receive``: wall-clock receive time (``time.time_ns()``), as ``ros2 bag record`` does.
"""
from __future__ import annotations

from typing import Protocol

from ..contract import ARRAY_STAMP_PREFIX
from .cdr import MalformedMessage, label_stamp_ns, leading_time_ns
from .topics import StampSource, TopicSpec

TIME_BASES = ("plant", "receive")


class TimeBase(Protocol):
    """Turns a received message into its bag timestamp."""

    name: str
    #: Messages whose own stamp could not be read (stamped with the fallback instead).
    fallbacks: int
    last_error: str | None

    def stamp(self, spec: TopicSpec, data: bytes | memoryview, receive_ns: int) -> int | None:
        """The bag timestamp (ns), or ``None`` if it cannot be known yet."""
        ...


class PlantTimeBase:
    """Plant time: a message's own stamp, else the latest plant time (see the module doc)."""

    name = "plant"

    def __init__(self) -> None:
        #: Latest stamp seen on a topic with ``plant_clock`` (``None`` before the first).
        self.latest_ns: int | None = None
        self.fallbacks = 0
        self.last_error: str | None = None

    def stamp(self, spec: TopicSpec, data: bytes | memoryview, receive_ns: int) -> int | None:
        """The plant time of ``data`` on ``spec``; ``None`` while no plant time is known.

        A stamp that cannot be read (malformed bytes) falls back to the latest plant time
        and is counted in :attr:`fallbacks`; it never raises.
        """
        del receive_ns
        try:
            if spec.stamp is StampSource.HEADER:
                stamp = leading_time_ns(data)
                if spec.plant_clock:
                    self.latest_ns = stamp
                return stamp
            if spec.stamp is StampSource.LABEL:
                labelled = label_stamp_ns(data, ARRAY_STAMP_PREFIX)
                if labelled is not None:
                    return labelled
        except MalformedMessage as error:
            self.fallbacks += 1
            self.last_error = f"{spec.name}: {error}"
        return self.latest_ns


class ReceiveTimeBase:
    """Wall-clock receive time."""

    name = "receive"

    def __init__(self) -> None:
        self.fallbacks = 0
        self.last_error: str | None = None

    def stamp(self, spec: TopicSpec, data: bytes | memoryview, receive_ns: int) -> int | None:
        """``receive_ns``."""
        del spec, data
        return receive_ns


def make_time_base(name: str) -> PlantTimeBase | ReceiveTimeBase:
    """``plant`` or ``receive``.

    Raises
    ------
    ValueError
        Any other name.
    """
    if name == "plant":
        return PlantTimeBase()
    if name == "receive":
        return ReceiveTimeBase()
    raise ValueError(f"time_base must be one of {TIME_BASES}, got {name!r}")
