"""What every command-line tool shares: Ctrl-C ends it with one line and exit status 130, and any of
the package's own errors (:class:`~uarm_control.errors.UarmError`) that reaches it with one line and
exit status 2."""
from __future__ import annotations

import argparse
import functools
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from ..errors import UarmError
from ..interrupts import INTERRUPTED

__all__ = ["command", "USER_ERROR", "add_list_argument", "add_through_arguments", "positive_int"]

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


def _split(text: str) -> list[str]:
    """``"a,b[0,2]"`` → ``["a", "b[0,2]"]``: commas outside brackets separate."""
    parts, depth, current = [], 0, ""
    for char in text:
        depth += (char == "[") - (char == "]")
        if char == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += char
    return [p.strip() for p in [*parts, current] if p.strip()]


class _ListAction(argparse.Action):
    """A list option given as ``a,b``, as ``a b`` or both (``a,b c``); checked against ``allowed``."""

    def __init__(self, *args: Any, allowed: Sequence[Any] | None = None, convert: Callable[[str], Any] = str,
                 **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.allowed, self.convert = allowed, convert

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        items = []
        for text in values:
            for part in _split(str(text)):
                try:
                    item = self.convert(part)
                except ValueError:
                    parser.error(f"{option_string}: {part!r} is not a valid entry")
                if self.allowed is not None and item not in self.allowed:
                    parser.error(f"{option_string}: {part!r} is not one of {', '.join(map(str, self.allowed))} "
                                 "(a list: a,b or a b)")
                items.append(item)
        if not items:
            parser.error(f"{option_string}: give at least one entry")
        setattr(namespace, self.dest, tuple(items))


def add_list_argument(parser: argparse.ArgumentParser, flag: str, default: Sequence[Any], *,
                      allowed: Sequence[Any] | None = None, convert: Callable[[str], Any] = str,
                      help: str = "") -> None:
    """``flag`` taking a list as ``a,b`` or ``a b`` (every command's lists: INTERFACES.md), stored
    as a tuple; ``default`` and ``allowed`` stated in the help."""
    shown = ",".join(map(str, default))
    choices = f"; from {','.join(map(str, allowed))}" if allowed is not None else ""
    parser.add_argument(flag, nargs="+", action=_ListAction, allowed=allowed, convert=convert,
                        default=tuple(default), metavar="A,B",
                        help=f"{help + '; ' if help else ''}a list as a,b or a b (default: {shown}{choices})")


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def add_through_arguments(parser: argparse.ArgumentParser, where: str = "") -> None:
    """``--through direct|nodes`` and ``--check-every N`` (``sweep``, ``calibrate``: INTERFACES.md);
    ``where`` says when the self-check runs."""
    from ..harness.selfcheck import CHECK_EVERY, DIRECT, THROUGH
    at = f" {where}" if where else ""
    parser.add_argument("--through", choices=THROUGH, default=DIRECT,
                        help=f"direct: the ROS-free experiment, a seeded sample re-run through the nodes{at}, which "
                             "must agree bit for bit; nodes: every run through the nodes (default: direct)")
    parser.add_argument("--check-every", type=positive_int, default=CHECK_EVERY,
                        help=f"--through direct: re-run one run in N through the nodes, at least one per law "
                             f"(default: {CHECK_EVERY}; 1: every run)")
