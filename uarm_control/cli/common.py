"""What every command-line tool shares: Ctrl-C ends it with one line and exit status 130, and any of
the package's own errors (:class:`~uarm_control.errors.UarmError`) that reaches it with one line and
exit status 2."""
from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from typing import TypeVar

from ..errors import UarmError
from ..interrupts import INTERRUPTED

__all__ = ["command", "USER_ERROR"]

_Main = TypeVar("_Main", bound=Callable[..., int | None])
#: Exit status of a tool stopped by one of the package's errors (argparse's, for a bad option, too).
USER_ERROR = 2


def _prog(main: Callable) -> str:
    return os.path.basename(sys.argv[0]) or main.__module__.rsplit(".", 1)[-1]


def command(main: _Main) -> _Main:
    """``main(argv)`` of a console script: Ctrl-C ends it with one line ``<prog>: interrupted`` and
    exit status 130, a :class:`UarmError` with ``<prog>: error: <Type>: <message>`` and exit status
    2, never a traceback (what it has written whole stays; nothing half-written is left, every file
    being written atomically)."""
    @functools.wraps(main)
    def run(argv: list[str] | None = None) -> int | None:
        try:
            return main(argv)
        except KeyboardInterrupt:
            print(f"{_prog(main)}: interrupted", file=sys.stderr, flush=True)
            return INTERRUPTED
        except UarmError as error:
            print(f"{_prog(main)}: error: {type(error).__name__}: {error}", file=sys.stderr, flush=True)
            return USER_ERROR
    return run  # type: ignore[return-value]
