"""What every command-line tool shares: Ctrl-C ends it with one line and exit status 130."""
from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from typing import TypeVar

from ..interrupts import INTERRUPTED

__all__ = ["command"]

_Main = TypeVar("_Main", bound=Callable[..., int | None])


def command(main: _Main) -> _Main:
    """``main(argv)`` of a console script: Ctrl-C ends it with one line ``<prog>: interrupted`` and
    exit status 130, never a traceback (what it has written whole stays; nothing half-written is
    left, every file being written atomically)."""
    @functools.wraps(main)
    def run(argv: list[str] | None = None) -> int | None:
        try:
            return main(argv)
        except KeyboardInterrupt:
            prog = os.path.basename(sys.argv[0]) or main.__module__.rsplit(".", 1)[-1]
            print(f"{prog}: interrupted", file=sys.stderr, flush=True)
            return INTERRUPTED
    return run  # type: ignore[return-value]
