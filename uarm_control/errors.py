"""The package's own errors: every one derives from :class:`UarmError`.

Each also keeps the built-in base it had (``ValueError``, ``RuntimeError``, ``TimeoutError``, …), so a
caller that catches those still does. A command-line tool reports any ``UarmError`` that reaches it
in one line, ``<tool>: error: <Type>: <message>``, exit status 2 (:func:`uarm_control.cli.common.command`).
"""
from __future__ import annotations

__all__ = ["UarmError"]


class UarmError(Exception):
    """Base of every error the package raises on purpose (bad input, an infeasible design, …)."""
