"""Tables like the seed's Tables 6–8, and the JSON / CSV outputs of ``score``."""
from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path

from ..atomic import atomic_write_text
from .metrics import RunScore
from .paper import DISTURBANCE_TABLES, LAW_NAMES, law_name, paper_value

#: Why the L2 column says ° where the seed says [°]².
L2_UNIT_NOTE = ("L2 is eq. (28)'s root-mean-square position error, in degrees, and L2² its square, the "
                "mean squared error in °²; the seed's tables head their L2 column [°]², and their values "
                "fit a mean square (docs/assumptions.md, S1): compare the paper's L2 with L2² (°²).")


def _group_key(disturbance: str | None) -> tuple[int, str]:
    order = list(DISTURBANCE_TABLES)
    if disturbance in DISTURBANCE_TABLES:
        return order.index(disturbance), disturbance
    return len(order) + (disturbance is None), disturbance or ""


def _row_key(score: RunScore) -> tuple[int, str, str]:
    order = list(LAW_NAMES)
    law = score.controller or ""
    return (order.index(law) if law in order else len(order)), law, score.bag


def grouped(scores: Sequence[RunScore]) -> list[tuple[str | None, list[RunScore]]]:
    """Scores grouped by disturbance (none, td1, td2, others, unlabelled), rows in the seed's order."""
    groups: dict[str | None, list[RunScore]] = {}
    for score in scores:
        groups.setdefault(score.disturbance, []).append(score)
    return [(key, sorted(groups[key], key=_row_key)) for key in sorted(groups, key=_group_key)]


def table_title(disturbance: str | None) -> str:
    """``Table 7. Performance indexes – disturbance τd1, eq. (26)`` (seed's numbering)."""
    if disturbance in DISTURBANCE_TABLES:
        number, caption = DISTURBANCE_TABLES[disturbance]
        return f"{number}. Performance indexes – {caption}"
    return f"Performance indexes – disturbance {disturbance!r}" if disturbance else \
        "Performance indexes – bags without a disturbance label"


def format_tables(scores: Sequence[RunScore], *, paper: bool = False) -> str:
    """Markdown tables, one per disturbance, rows per controller.

    Parameters
    ----------
    scores
        One per bag.
    paper
        Add the seed's values beside ours (and the note on L2's unit).

    Returns
    -------
    str
    """
    blocks = []
    for disturbance, rows in grouped(scores):
        header = ["Configuration", "E_τ (N·m·s)", "L2 (°)", "L2² (°²)"]
        if paper:
            header += ["paper E_τ", "paper L2"]
        header += ["T_f (s)", "bag", "complete"]
        lines = [f"{table_title(disturbance)}", "",
                 "| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
        for score in rows:
            cells = [law_name(score.controller), f"{score.E_tau:.3f}", f"{score.L2_deg:.2f}", f"{score.L2_sq_deg:.2f}"]
            if paper:
                value = paper_value(score.controller, score.disturbance)
                cells += [f"{value[0]:.2f}", f"{value[1]:.1f}"] if value else ["–", "–"]
            cells += [f"{score.T_f:.3f}", Path(score.bag).name, "yes" if score.complete else "**no**"]
            lines.append("| " + " | ".join(cells) + " |")
        blocks.append("\n".join(lines))
    text = "\n\n".join(blocks)
    if paper:
        text += f"\n\n{L2_UNIT_NOTE}"
    return text + "\n"


def records(scores: Sequence[RunScore]) -> list[dict[str, object]]:
    """The contract's records, one per bag."""
    return [score.record() for score in scores]


def write_json(path: Path | str, scores: Sequence[RunScore]) -> None:
    """``[{bag, controller, disturbance, E_tau, L2_deg, L2_sq_deg, T_f}, ...]`` to ``path`` (atomically)."""
    atomic_write_text(path, json.dumps(records(scores), indent=2) + "\n")


def write_csv(path: Path | str, scores: Sequence[RunScore], *, paper: bool = False) -> None:
    """The records as CSV (plus ``paper_E_tau``, ``paper_L2_deg`` with ``paper``), atomically."""
    fields = ["bag", "controller", "disturbance", "E_tau", "L2_deg", "L2_sq_deg", "T_f", "complete"]
    if paper:
        fields += ["paper_E_tau", "paper_L2_deg"]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for score in scores:
        row = {k: ("" if v is None else v) for k, v in score.record().items()}
        if paper:
            value = paper_value(score.controller, score.disturbance)
            row["paper_E_tau"], row["paper_L2_deg"] = value if value else ("", "")
        writer.writerow(row)
    atomic_write_text(path, buffer.getvalue())
