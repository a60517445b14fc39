"""Seed 000's Table 5 from a design file, compact (the study prints it; ``docs/design.md`` has the long form)."""
from __future__ import annotations

from typing import Any

from ... import seed000
from ...contract import H2HINF, HINF, MU

__all__ = ["table5"]


def _pair(ours: float | None, seed: float) -> str:
    return f"{'–' if ours is None else f'{ours:.3f}'} ({seed:g})"


def table5(design: dict) -> tuple[str, dict[str, Any]]:
    """Seed 000's Table 5 (γ per method and phase, μ per D-K iteration) from a design file's content,
    as markdown (ours, the seed's in brackets) and as data."""
    rows, data = [], {}
    for phase in (1, 2):
        methods = design["phases"][str(phase)]["methods"]
        seed = seed000.TABLE_5[phase]
        entry: dict[str, Any] = {}
        if HINF in methods:
            entry["hinf_gamma_opt"] = methods[HINF]["details"].get("gamma_opt", methods[HINF]["gamma"])
            entry["hinf_gamma"] = methods[HINF]["gamma"]
        if H2HINF in methods:
            entry["h2hinf_gamma"] = methods[H2HINF]["gamma"]
        if MU in methods:
            entry["mu_gammas"] = list(methods[MU]["details"].get("gammas", []))
            entry["mu_peaks"] = list(methods[MU].get("mu_peaks", []))
        data[str(phase)] = entry
        mu = entry.get("mu_gammas", [])
        cells = [f"APA, phase {phase}",
                 _pair(entry.get("hinf_gamma_opt"), seed[HINF]),
                 _pair(entry.get("h2hinf_gamma"), seed[H2HINF]),
                 _pair(mu[0] if mu else None, seed[MU][0]),
                 _pair(mu[1] if len(mu) > 1 else None, seed[MU][1]),
                 ", ".join(f"{g:.3f}" for g in mu[2:]) or "–"]
        rows.append("| " + " | ".join(cells) + " |")
    header = ("Table 5 — γ of the H∞, H2/H∞ and μ controllers: ours (seed)\n\n"
              "| configuration | H∞ γ_opt | H2/H∞ γ | μ iteration 1 | μ iteration 2 | later μ iterations |\n"
              "|---|---|---|---|---|---|")
    return header + "\n" + "\n".join(rows), data
