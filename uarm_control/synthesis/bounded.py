"""Run a possibly non-terminating numerical routine (SLICOT via python-control) in bounded time.

SLICOT's ``SB10AD`` (``control.hinfsyn``) can loop forever on a rank-deficient plant (e.g.
``D12 = 0``).  :func:`call_with_timeout` runs the call in a forked worker process and kills it
once it has used ``timeout`` seconds of **CPU time**, raising :class:`SynthesisTimeout`;
exceptions raised in the worker are re-raised in the caller as :class:`WorkerError` with the
original message. CPU time, not wall time: on a busy machine a live computation only gets a share
of a core, and a wall-clock limit would fail a design that is merely slow (issue 19); a loop that
never ends uses CPU time at the rate of a core whatever the load.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import signal
import traceback
from collections.abc import Callable
from typing import Any

from ..errors import UarmError

__all__ = ["call_with_timeout", "SynthesisTimeout", "WorkerError"]


class SynthesisTimeout(UarmError, TimeoutError):
    """The routine did not finish within the allowed time (it was killed)."""


class WorkerError(UarmError, RuntimeError):
    """The routine raised an exception in the worker process."""


def _worker(conn, fn, args, kwargs):
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # blocked across the fork (see below)
    try:
        conn.send(("ok", fn(*args, **kwargs)))
    except BaseException as exc:  # noqa: BLE001 - forwarded to the parent
        conn.send(("err", f"{type(exc).__name__}: {exc}", traceback.format_exc()))
    finally:
        conn.close()


#: How often the worker's CPU time is read (wall s).
_POLL = 0.1
_TICKS = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def cpu_seconds(pid: int) -> float:
    """CPU time (user + system, s) process ``pid`` has used; 0 where /proc cannot tell."""
    try:
        fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / _TICKS  # utime, stime (fields 14, 15 of stat)


def call_with_timeout(fn: Callable[..., Any], *args, timeout: float = 30.0,
                      **kwargs) -> Any:
    """``fn(*args, **kwargs)`` in a forked process, killed after ``timeout`` seconds of its CPU time.

    The return value must be picklable.

    Raises
    ------
    SynthesisTimeout
        If the call does not return in time.
    WorkerError
        If the call raised (message and traceback of the worker included).
    """
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_worker, args=(child, fn, args, kwargs), daemon=True)
    # Ctrl-C is blocked across the fork: arriving there, its KeyboardInterrupt would be raised in an
    # at-fork callback (logging's lock release), where Python ignores exceptions, and the tool would
    # go on as if never interrupted (seen: 1 in 30 interrupts). Unblocked, it is raised right here.
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        proc.start()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
    pid = proc.pid
    assert pid is not None      # set by start()
    child.close()
    try:
        while not parent.poll(_POLL):
            if not proc.is_alive() and not parent.poll(0):
                raise EOFError
            if cpu_seconds(pid) > timeout:
                raise SynthesisTimeout(f"{getattr(fn, '__name__', fn)!s} did not finish within "
                                       f"{timeout:g} s of CPU time (killed); the plant is probably ill-posed")
        msg = parent.recv()
    except EOFError:
        proc.join(1.0)
        raise WorkerError(f"worker died (exit code {proc.exitcode})") from None
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join(1.0)
        parent.close()
    if msg[0] == "ok":
        return msg[1]
    raise WorkerError(f"{msg[1]}\n--- worker traceback ---\n{msg[2]}")
