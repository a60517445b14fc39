"""Ctrl-C in tools that run work in worker processes (no rclpy).

Ctrl-C reaches the whole process group. Only the tool itself handles it (it cancels what is
queued and exits with :data:`INTERRUPTED`); its worker processes ignore it
(:func:`ignore_interrupts` as their initializer), finish the run they are on and print nothing.
"""
from __future__ import annotations

import signal

__all__ = ["INTERRUPTED", "ignore_interrupts"]

#: Exit status of a tool stopped by Ctrl-C (128 + SIGINT), as a shell reports it.
INTERRUPTED = 128 + signal.SIGINT


def ignore_interrupts() -> None:
    """Worker-process initializer: ignore SIGINT (the parent tool handles it)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
