"""Helpers shared by the markdown sections: number formatting and method look-up."""
from __future__ import annotations

from ... import seed000

__all__ = ["SEED_TABLE5", "fmt", "method_entry"]

#: Seed 000, Table 5 (γ values as printed): :data:`uarm_control.seed000.TABLE_5`
SEED_TABLE5 = seed000.TABLE_5


def fmt(x, spec: str = "{:.4f}") -> str:
    """``x`` formatted with ``spec``; ``–`` for ``None``; strings unchanged."""
    if x is None:
        return "–"
    if isinstance(x, str):
        return x
    return spec.format(x)


def method_entry(data: dict, phase: int, method: str) -> dict | None:
    """The design-file entry of ``method`` in ``phase`` (``None`` if not designed)."""
    return data["phases"][str(phase)]["methods"].get(method)
