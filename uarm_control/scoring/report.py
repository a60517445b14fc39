"""Tables like the seed's Tables 6–8, and the JSON / CSV outputs of ``score``."""
from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..atomic import atomic_write_text
from .metrics import RunScore
from .paper import DISTURBANCE_TABLES, LAW_NAMES, law_name, paper_value

#: The two readings of the seed's L2 (eq. 28 against the tables' header), both shown.
L2_UNIT_NOTE = ("L2 (°) is eq. (28)'s root-mean-square position error; L2² (°²) its square, the mean "
                "squared error. The seed defines L2 as the RMS (eq. 28) but heads its tables' column "
                "[°]², the unit of the square: each of our readings is divided by the seed's number "
                "(ratio = ours / seed), neither is chosen here (docs/assumptions.md, S1).")

#: Ratio within which a cell counts as reproduced in the fit summary (a factor 3 either way).
WITHIN_FACTOR = 3.0


@dataclass(frozen=True)
class PaperFit:
    """How our scores compare with the seed's Tables 6–8 in one reading of L2.

    Attributes
    ----------
    reading : str
        ``L2_deg`` (eq. 28's RMS, °) or ``L2_sq_deg`` (the header's [°]², the mean square).
    cells : int
        Cells compared: E_τ and L2 of every scored (law, disturbance) the seed prints.
    mean_abs_log : float
        Mean ``|ln(ours / seed)|`` over those cells (E_τ and L2 alike).
    mean_abs_log_l2 : float
        The same over the L2 cells only.
    within : int
        Cells with ``1/3 ≤ ours / seed ≤ 3``.
    """

    reading: str
    cells: int
    mean_abs_log: float
    mean_abs_log_l2: float
    within: int


def _log_ratios(scores: Sequence[RunScore], metric: str) -> list[float]:
    out = []
    for score in scores:
        value = paper_value(score.controller, score.disturbance)
        if value is not None:
            ours, seed = getattr(score, metric), value[0 if metric == "E_tau" else 1]
            out.append(math.log(ours / seed) if ours > 0 else math.inf)
    return out


def paper_fit(scores: Sequence[RunScore], reading: str) -> PaperFit | None:
    """:class:`PaperFit` of ``scores`` with the seed's L2 read as ``reading`` (``L2_deg`` or
    ``L2_sq_deg``); ``None`` when no score has a paper value."""
    if reading not in ("L2_deg", "L2_sq_deg"):
        raise ValueError(f"reading must be L2_deg or L2_sq_deg, got {reading!r}")
    e_tau, l2 = _log_ratios(scores, "E_tau"), _log_ratios(scores, reading)
    cells = e_tau + l2
    if not cells:
        return None
    bound = math.log(WITHIN_FACTOR)
    return PaperFit(reading, len(cells), sum(map(abs, cells)) / len(cells), sum(map(abs, l2)) / len(l2),
                    sum(abs(x) <= bound for x in cells))


def fit_summary(scores: Sequence[RunScore]) -> str:
    """One line per L2 reading: mean |ln(ours/seed)| and the cells within a factor 3 ("" if none)."""
    lines = []
    for reading, words in (("L2_deg", "L2 read as eq. (28)'s RMS (°)"),
                           ("L2_sq_deg", "L2 read as the header's mean square (°²)")):
        fit = paper_fit(scores, reading)
        if fit is not None:
            lines.append(f"- {words}: mean |ln(ours/seed)| {fit.mean_abs_log:.3f} over {fit.cells} cells "
                         f"(L2 cells alone {fit.mean_abs_log_l2:.3f}); {fit.within} of {fit.cells} within "
                         f"×{WITHIN_FACTOR:g}")
    return "\n".join(lines)


def _ratio(ours: float, seed: float) -> str:
    return f"{ours / seed:.2f}"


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
            header += ["paper E_τ", "paper L2", "E_τ / paper", "L2 (°) / paper", "L2² (°²) / paper"]
        header += ["T_f (s)", "bag", "complete"]
        lines = [f"{table_title(disturbance)}", "",
                 "| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
        for score in rows:
            cells = [law_name(score.controller), f"{score.E_tau:.3f}", f"{score.L2_deg:.2f}", f"{score.L2_sq_deg:.2f}"]
            if paper:
                value = paper_value(score.controller, score.disturbance)
                cells += ([f"{value[0]:.2f}", f"{value[1]:.1f}", _ratio(score.E_tau, value[0]),
                           _ratio(score.L2_deg, value[1]), _ratio(score.L2_sq_deg, value[1])]
                          if value else ["–"] * 5)
            cells += [f"{score.T_f:.3f}", Path(score.bag).name, "yes" if score.complete else "**no**"]
            lines.append("| " + " | ".join(cells) + " |")
        blocks.append("\n".join(lines))
    text = "\n\n".join(blocks)
    if paper:
        text += f"\n\n{L2_UNIT_NOTE}"
        summary = fit_summary(scores)
        if summary:
            text += f"\n\nAgainst the seed's Tables 6–8, in each reading of L2:\n\n{summary}"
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
