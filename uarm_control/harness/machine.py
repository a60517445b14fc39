"""What machine a study or sweep ran on (the ``machine`` record of their results files)."""
from __future__ import annotations

import platform

__all__ = ["machine"]


def machine() -> dict[str, str]:
    """``{python, platform, processor}`` of this machine."""
    return {"python": platform.python_version(), "platform": platform.platform(),
            "processor": platform.processor() or platform.machine()}
