"""A one-line text progress bar on stderr (``calibrate``'s evaluations, ``sweep``'s runs)."""
from __future__ import annotations

import sys
import time

__all__ = ["ProgressBar"]


class ProgressBar:
    """``[#####.....] done/total unit, extra, elapsed``, redrawn in place on a terminal and one
    line per update otherwise (logs stay readable)."""

    def __init__(self, total: int, unit: str, *, enabled: bool = True, width: int = 30) -> None:
        self.total, self.unit, self.enabled, self.width = total, unit, enabled, width
        self.done = 0
        self.t0 = time.perf_counter()

    def update(self, count: int = 1, extra: str = "") -> None:
        """Count ``count`` more finished items and redraw (``extra`` is shown after the count)."""
        self.done += count
        if not self.enabled:
            return
        share = min(1.0, self.done / max(1, self.total))
        filled = int(self.width * share)
        text = (f"[{'#' * filled}{'.' * (self.width - filled)}] {self.done}/{self.total} {self.unit}"
                f"{', ' + extra if extra else ''}, {time.perf_counter() - self.t0:.0f} s")
        end = "\r" if sys.stderr.isatty() else "\n"
        sys.stderr.write(text + end)
        sys.stderr.flush()

    def close(self) -> None:
        """End the line of an in-place bar."""
        if self.enabled and sys.stderr.isatty():
            sys.stderr.write("\n")
            sys.stderr.flush()
