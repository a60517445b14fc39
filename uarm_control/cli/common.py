"""What every command-line tool shares: Ctrl-C ends it with one line and exit status 130, and any of
the package's own errors (:class:`~uarm_control.errors.UarmError`) that reaches it with one line and
exit status 2."""
from __future__ import annotations

import argparse
import functools
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, Protocol, TypeVar

from ..errors import UarmError
from ..interrupts import INTERRUPTED

__all__ = ["command", "USER_ERROR", "add_jobs_argument", "add_list_argument", "add_rig_argument",
           "add_through_arguments", "non_negative_int", "positive_int", "OLD_JOBS_FLAG"]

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


class _Options(Protocol):
    """What options are added to: a parser, or a group of one (a mutually exclusive group)."""

    def add_argument(self, *args: Any, **kwargs: Any) -> Any: ...


def add_list_argument(parser: _Options, flag: str, default: Sequence[Any] | None, *,
                      allowed: Sequence[Any] | None = None, convert: Callable[[str], Any] = str,
                      help: str = "", metavar: str = "A,B") -> None:
    """``flag`` (an option, or a positional name) taking a list as ``a,b`` or ``a b`` (every
    command's lists: INTERFACES.md), stored as a tuple; ``default`` (unless ``None`` or empty) and
    ``allowed`` stated in the help."""
    stated = [f"default: {','.join(map(str, default))}"] if default else []
    stated += [f"from {','.join(map(str, allowed))}"] if allowed is not None else []
    parser.add_argument(flag, nargs="+", action=_ListAction, allowed=allowed, convert=convert,
                        default=None if default is None else tuple(default), metavar=metavar,
                        help=f"{help + '; ' if help else ''}a list as a,b or a b"
                             + (f" ({'; '.join(stated)})" if stated else ""))


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def non_negative_int(text: str) -> int:
    """An argparse type: an integer >= 0."""
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


#: The old spelling of ``--jobs`` on ``sweep`` and ``calibrate`` (INTERFACES.md: ``sweep ... [--workers K]``).
OLD_JOBS_FLAG = "--workers"


def add_jobs_argument(parser: argparse.ArgumentParser, what: str, *, old_name: bool = False) -> None:
    """``--jobs K`` (``args.jobs``), every command's one name for its parallelism: ``what`` runs
    side by side; 0 (the default) is one per CPU core. ``old_name``: ``--workers K`` too, the same
    option under its old name."""
    flags = ["--jobs", OLD_JOBS_FLAG] if old_name else ["--jobs"]
    parser.add_argument(*flags, dest="jobs", type=non_negative_int, default=0, metavar="K",
                        help=f"{what} (default: 0 = one per CPU core)"
                             + (f"; {OLD_JOBS_FLAG}: old name of --jobs" if old_name else ""))


def rig_default_words() -> str:
    """How every ``--help`` states ``--rig``'s default (the calibrated rig), word for word."""
    from ..harness.config import DEFAULT_RIG, RIG_FILES
    return f"default: {DEFAULT_RIG}, config/{RIG_FILES[DEFAULT_RIG]}: the rig fitted to seed 000 by calibrate"


def add_rig_argument(parser: argparse.ArgumentParser, what: str) -> None:
    """``--rig`` (``args.rig``), the same option in every command that takes one (``study``,
    ``sweep``, ``calibrate``): ``what`` the rig is to the command; its default stated in the same
    words (:func:`rig_default_words`) in every ``--help``."""
    from ..harness.config import DEFAULT_RIG, RIG_FILES, RIGS
    files = {name: f"config/{RIG_FILES.get(name, RIG_FILES['default'])}" for name in RIGS}
    shown = ", ".join(f"{name} ({files[name]}{' with ideal: true' if name not in RIG_FILES else ''})"
                      for name in RIGS)
    parser.add_argument("--rig", default=DEFAULT_RIG, metavar="RIG",
                        help=f"{what}: {shown} or a plant params file ({rig_default_words()})")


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
