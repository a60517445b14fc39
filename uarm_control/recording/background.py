"""A :class:`~uarm_control.recording.recorder.BagRecorder` on its own thread (what the node runs).

Measured here (docs/performance.md): opening a sqlite3 split costs ≈ 140 ms (rosbags creates
its schema statement by statement, each synced to disk) and closing one 50–70 ms (commit,
fsync, rename, metadata); with 1-s splits that stalled whatever thread records for ≈ 20 % of
the wall time — in one process, the lockstep loop itself. :class:`BackgroundRecorder` moves
stamping, writing and splitting to a worker thread: ``record`` only queues the bytes (and the
receive time), the worker takes what has queued every ``batch_period`` and writes it in order.

Guarantees kept: messages are stamped and written in arrival order (the plant time base depends
on it); :meth:`close` writes everything queued before it; a SIGKILL loses the open split as
before plus what is queued (at most ``batch_period`` of messages, inside the open split anyway).
"""
from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from pathlib import Path

from .recorder import BagRecorder, RecordingSummary
from .timebase import TimeBase

__all__ = ["BackgroundRecorder"]

_TICK = object()


class BackgroundRecorder:
    """Runs ``recorder`` on a worker thread; call :meth:`close` to finish the bag.

    Parameters
    ----------
    recorder
        The recorder to run (its methods are called from the worker thread only, from now on).
    batch_period
        Seconds the worker sleeps after each batch, so it takes the interpreter lock a few hundred
        times a second instead of once per message.
    on_error
        Called on the worker thread with ``(what, error)`` when a write or a split fails
        (``what``: the topic, or ``"split"``); the recording goes on.
    """

    def __init__(self, recorder: BagRecorder, *, batch_period: float = 0.005,
                 on_error: Callable[[str, Exception], None] | None = None) -> None:
        self.recorder = recorder
        self.batch_period = float(batch_period)
        self._on_error = on_error
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._summary: RecordingSummary | None = None
        self._close_error: Exception | None = None
        self._thread = threading.Thread(target=self._run, name="uarm_recorder_writer", daemon=True)
        self._thread.start()

    @property
    def path(self) -> Path:
        """The bag directory."""
        return self.recorder.path

    @property
    def time_base(self) -> TimeBase:
        """The recorder's time base (its ``last_error`` may be read and cleared from any thread)."""
        return self.recorder.time_base

    def record(self, topic: str, data: bytes | memoryview, receive_ns: int | None = None) -> None:
        """Queue one message (``receive_ns``: now, if omitted) for :meth:`BagRecorder.record`."""
        self._queue.put((topic, data, time.time_ns() if receive_ns is None else receive_ns))

    def tick(self) -> None:
        """Queue a :meth:`BagRecorder.tick` (closes the open split if due)."""
        self._queue.put(_TICK)

    def flush(self, timeout: float | None = None) -> bool:
        """Wait until everything queued so far is written; False on timeout."""
        done = threading.Event()
        self._queue.put(done)
        return done.wait(timeout)

    def close(self) -> RecordingSummary:
        """Write what is queued, close the bag, stop the worker (idempotent).

        Raises
        ------
        RecordingError
            The bag could not be closed.
        """
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        if self._close_error is not None:
            raise self._close_error
        assert self._summary is not None
        return self._summary

    def _run(self) -> None:
        get, get_nowait = self._queue.get, self._queue.get_nowait
        while True:
            batch = [get()]
            try:
                while True:
                    batch.append(get_nowait())
            except queue.Empty:
                pass
            for item in batch:
                if item is None:  # close here: the storage belongs to this thread
                    try:
                        self._summary = self.recorder.close()
                    except Exception as error:
                        self._close_error = error
                    return
                if isinstance(item, tuple):
                    self._guarded(item[0], self.recorder.record, *item)
                elif item is _TICK:
                    self._guarded("split", self.recorder.tick)
                else:
                    item.set()  # a flush barrier
            time.sleep(self.batch_period)

    def _guarded(self, what: str, call: Callable, *args) -> None:
        try:
            call(*args)
        except Exception as error:  # a recorder never dies on one message; its owner reports it
            if self._on_error is not None:
                self._on_error(what, error)
