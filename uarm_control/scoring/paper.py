"""Look-ups into seed 000's published indexes (Tables 6–8, :mod:`uarm_control.seed000`).

Keys are the contract's labels: controller ``law`` (``h2``, ``hinf``, ``h2hinf``, ``mu``; the
seed has no row for ``ct``) and disturbance ``profile`` (``none``, ``td1``, ``td2``).
"""
from __future__ import annotations

from ..seed000 import DISTURBANCE_TABLES, LAW_NAMES
from ..seed000 import TABLES_6_8 as PAPER_VALUES

__all__ = ["DISTURBANCE_TABLES", "LAW_NAMES", "PAPER_VALUES", "law_name", "paper_value"]


def law_name(law: str | None) -> str:
    """The seed's name for a controller label (the label itself if the seed has none)."""
    if law is None:
        return "(unlabelled)"
    return LAW_NAMES.get(law, law)


def paper_value(law: str | None, disturbance: str | None) -> tuple[float, float] | None:
    """The seed's (E_τ, L2) for this run, ``None`` where it printed none."""
    if law is None or disturbance is None:
        return None
    return PAPER_VALUES.get((law, disturbance))
