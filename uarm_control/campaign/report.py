"""A campaign's report: ``DIR/report.md`` and its figures under ``DIR/figures/``.

The markdown has the campaign's header (whatever the caller gives), the summary tables, the
failure rates, the seed's claims with their verdicts (:mod:`.statistics`), the sensitivity
top-5 per law and disturbance, and the figures, linked by relative paths:

figures/campaign_E_tau.png           E_τ per law, one panel per disturbance
figures/campaign_L2.png              L2² per law, one panel per disturbance
figures/campaign_sensitivity_L2.png  the top features' Spearman ρ with L2², per law and disturbance

Figures are drawn on :class:`matplotlib.figure.Figure` objects with the Agg canvas (no pyplot, no
global backend selection) and written whole (:func:`uarm_control.atomic.save_figure`); the
markdown likewise (:func:`uarm_control.atomic.atomic_write_text`).
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..atomic import atomic_write_text, save_figure
from ..figures import fixed_margins, text_width
from ..seed000 import TABLES_6_8
from .records import FAILURE_KINDS, TARGET_TOLERANCE_DEG
from .statistics import (
    CLAIMS,
    SENSITIVITY_METRICS,
    TOO_FEW,
    ClaimResult,
    cell_scores,
    disturbance_order,
    evaluate_claims,
    law_order,
    noise_threshold,
    sensitivity_ranking,
    summary_table,
)

__all__ = ["write_report", "REPORT_NAME", "FIGURES_DIR", "E_TAU_FIGURE", "L2_FIGURE", "SENSITIVITY_FIGURE",
           "TOP_FEATURES"]

REPORT_NAME = "report.md"
FIGURES_DIR = "figures"
E_TAU_FIGURE = "campaign_E_tau.png"
L2_FIGURE = "campaign_L2.png"
SENSITIVITY_FIGURE = "campaign_sensitivity_L2.png"
#: Features listed (and drawn) per law and disturbance in the sensitivity section.
TOP_FEATURES = 5

_UNITS = {"E_tau": "N·m·s", "L2_sq_deg": "°²", "L2_deg": "°"}
_TITLES = {"E_tau": "E_τ", "L2_sq_deg": "L2²", "L2_deg": "L2"}
#: Column of :data:`uarm_control.seed000.TABLES_6_8` holding each metric: the seed's one L2 number is shown
#: beside both readings, the mean square L2² and the RMS L2 (docs/assumptions.md, S1).
_SEED_COLUMN = {"E_tau": 0, "L2_sq_deg": 1, "L2_deg": 1}
#: A panel's y axis is logarithmic when its largest score exceeds its smallest by this factor.
_LOG_SPREAD = 10.0
_DPI = 110


# -- formatting ------------------------------------------------------------------------------------------
def _g(x: Any, digits: int = 3) -> str:
    """A number to ``digits`` significant digits; ``–`` for None or nan."""
    if x is None:
        return "–"
    if isinstance(x, (bool, np.bool_)):
        return str(bool(x))
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        return "–" if not math.isfinite(float(x)) else f"{float(x):.{digits}g}"
    return str(x)


def _pct(rate: float) -> str:
    return "–" if not math.isfinite(rate) else f"{100.0 * rate:.3g} %"


def _p(p: float) -> str:
    return "–" if not math.isfinite(p) else f"{p:.2g}"


def _value(value: Any) -> str:
    """A header value on one line: numbers rounded, sequences joined, mappings as ``k: v``."""
    if isinstance(value, Mapping):
        return "; ".join(f"{k}: {_value(v)}" for k, v in value.items())
    if isinstance(value, (list, tuple, np.ndarray)):
        items = list(value)
        if len(items) == 2 and all(isinstance(v, (int, float, np.number)) and not isinstance(v, bool) for v in items):
            return f"[{_g(items[0])}, {_g(items[1])}]"
        return ", ".join(_value(v) for v in items)
    return _g(value)


def _header_lines(header: Mapping[str, Any]) -> list[str]:
    """``- **key**: value``; a mapping of mappings (e.g. perturbation ranges) as a nested list."""
    lines = []
    for key, value in header.items():
        if isinstance(value, Mapping) and any(isinstance(v, (Mapping, list, tuple)) for v in value.values()):
            lines.append(f"- **{key}**:")
            lines += [f"  - {k}: {_value(v)}" for k, v in value.items()]
        else:
            lines.append(f"- **{key}**: {_value(value)}")
    return lines


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|",
            *("| " + " | ".join(row) + " |" for row in rows)]


# -- figures ---------------------------------------------------------------------------------------------------
def _box_figure(runs: Sequence[Mapping[str, Any]], metric: str, laws: list[str], disturbances: list[str],
                path: Path) -> Path | None:
    """Box plots of ``metric`` per law, one panel per disturbance, the seed's value marked; None if no
    run is scored."""
    scores = cell_scores(runs, metric)
    if not scores:
        return None
    figure = Figure(figsize=(max(4.0, 3.2 * len(disturbances)), 3.8))
    FigureCanvasAgg(figure)
    axes = np.atleast_1d(figure.subplots(1, len(disturbances), squeeze=False)[0])
    column = _SEED_COLUMN.get(metric)
    for axis, disturbance in zip(axes, disturbances):
        positions = list(range(len(laws)))
        data = [(i, scores[law, disturbance]) for i, law in enumerate(laws) if scores.get((law, disturbance))]
        if data:
            axis.boxplot([values for _, values in data], positions=[i for i, _ in data], widths=0.6,
                         flierprops=dict(markersize=3))
            values = np.concatenate([values for _, values in data])
            if values.min() > 0.0 and values.max() > _LOG_SPREAD * values.min():
                axis.set_yscale("log")
        else:
            axis.text(0.5, 0.5, "no scored run", transform=axis.transAxes, ha="center", va="center")
        if column is not None:
            seed = [(i, TABLES_6_8[law, disturbance][column]) for i, law in enumerate(laws)
                    if (law, disturbance) in TABLES_6_8]
            if seed:
                axis.plot([i for i, _ in seed], [v for _, v in seed], "x", color="tab:red", label="seed 000")
                axis.legend(fontsize=7, loc="upper right")
        axis.set_xticks(positions, laws)
        axis.set_xlim(-0.6, len(laws) - 0.4)
        axis.set_title(f"disturbance {disturbance}", fontsize=9)
        axis.grid(alpha=0.3, axis="y")
    axes[0].set_ylabel(f"{_TITLES[metric]} ({_UNITS[metric]})")
    figure.suptitle(f"{_TITLES[metric]} over the perturbed rigs", fontsize=10)
    fixed_margins(figure, left=0.75, right=0.12, bottom=0.35, top=0.55, wspace=0.5)
    return save_figure(figure, path, dpi=_DPI)


def _sensitivity_figure(entries: Sequence[Mapping[str, Any]], metric: str, laws: list[str],
                        disturbances: list[str], path: Path) -> Path | None:
    """Horizontal bars of the top features' ρ with ``metric``: rows profiles, columns laws; the
    noise band ``±2/√n`` shaded. None if there is no entry."""
    cells: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for entry in entries:
        if entry["metric"] == metric and entry["rank"] <= TOP_FEATURES:
            cells.setdefault((entry["law"], entry["disturbance"]), []).append(entry)
    if not cells:
        return None
    figure = Figure(figsize=(2.9 * len(laws) + 0.6, 1.9 * len(disturbances) + 0.6))
    FigureCanvasAgg(figure)
    axes = figure.subplots(len(disturbances), len(laws), squeeze=False, sharex=True)
    for r, disturbance in enumerate(disturbances):
        for c, law in enumerate(laws):
            axis = axes[r][c]
            cell = sorted(cells.get((law, disturbance), []), key=lambda e: e["rank"])
            axis.set_xlim(-1.0, 1.0)
            axis.axvline(0.0, color="0.3", lw=0.6)
            if cell:
                threshold = noise_threshold(cell[0]["n"])
                axis.axvspan(-threshold, threshold, color="0.85", zorder=0)
                y = np.arange(len(cell))[::-1]
                rho = np.array([e["rho"] for e in cell])
                axis.barh(y, rho, color=np.where(rho >= 0.0, "tab:red", "tab:blue"), height=0.6)
                axis.set_yticks(y, [e["feature"] for e in cell], fontsize=6)
            else:
                axis.set_yticks([])
                axis.text(0.0, 0.5, "too few samples", ha="center", va="center", fontsize=7,
                          transform=axis.get_xaxis_transform())
            axis.tick_params(axis="x", labelsize=6)
            if r == 0:
                axis.set_title(law, fontsize=9)
            if c == len(laws) - 1:
                axis.yaxis.set_label_position("right")
                axis.set_ylabel(disturbance, fontsize=8)
    figure.suptitle(f"Spearman ρ of the top features with {_TITLES[metric]} (grey: |ρ| < 2/√n, noise)",
                    fontsize=9)
    labels = text_width([e["feature"] for cell in cells.values() for e in cell], 6) + 0.1
    fixed_margins(figure, left=labels, right=0.3, bottom=0.3, top=0.5, wspace=labels, hspace=0.3)
    return save_figure(figure, path, dpi=_DPI)


# -- sections -----------------------------------------------------------------------------------------------------
def _data_lines(runs: Sequence[Mapping[str, Any]], laws: list[str], disturbances: list[str]) -> list[str]:
    samples = sorted({int(r["sample"]) for r in runs})
    walls = [float(r["wall_s"]) for r in runs if isinstance(r.get("wall_s"), (int, float))]
    lines = [f"- **runs**: {len(runs)}", f"- **samples**: {len(samples)}",
             f"- **laws**: {', '.join(laws) or '–'}", f"- **disturbances**: {', '.join(disturbances) or '–'}"]
    if walls:
        lines.append(f"- **run wall time** (s): total {_g(sum(walls))}, median {_g(float(np.median(walls)))}, "
                     f"max {_g(max(walls))}")
    return lines


def _summary_lines(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    lines = []
    for metric in ("E_tau", "L2_sq_deg", "L2_deg"):
        seed = metric in _SEED_COLUMN
        head = (["law", "disturbance", "runs", "scored", "mean", "sd", "p5", "p50", "p95"]
                + (["seed 000"] if seed else []))
        body = []
        for row in rows:
            s = row[metric]
            cells = [row["law"], row["disturbance"], str(row["n"]), str(s["n"]), _g(s["mean"]), _g(s["sd"]),
                     _g(s["p5"]), _g(s["p50"]), _g(s["p95"])]
            if seed:
                value = TABLES_6_8.get((row["law"], row["disturbance"]))
                cells.append(_g(value[_SEED_COLUMN[metric]]) if value else "–")
            body.append(cells)
        lines += ["", f"### {_TITLES[metric]} ({_UNITS[metric]})", "", *_table(head, body)]
    lines += ["", "Over the scored (not faulted) runs; sd with ddof = 1 (– : too few samples, fewer than 2), "
              "percentiles by linear interpolation. The seed's one L2 number is shown beside both readings, "
              "L2² (°², its tables' header) and L2 (°, eq. 28's RMS) (docs/assumptions.md, S1)."]
    return lines


def _failure_lines(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    kinds = list(FAILURE_KINDS)
    for row in rows:
        kinds += [k for k in row["failures"] if k not in kinds]
    body = [[row["law"], row["disturbance"], str(row["n"]), f"{row['n_failed']} ({_pct(row['failure_rate'])})",
             *(f"{row['failures'][k]['n']} ({_pct(row['failures'][k]['rate'])})" if k in row["failures"] else "0"
               for k in kinds)] for row in rows]
    return ["", *_table(["law", "disturbance", "runs", "failed", *kinds], body), "",
            "Count (share of all runs of the cell). A run may fail in several ways at once, so the kinds may add "
            "up to more than the failed runs; `fault` runs ended early and have no scores."]


def _final_error_lines(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    joints = max((len(row["final_error"]["median_abs"]) for row in rows), default=0)
    body = []
    for row in rows:
        worst = row["final_error"]["max_abs"]
        medians = row["final_error"]["median_abs"]
        body.append([row["law"], row["disturbance"], _g(worst["p50"]), _g(worst["p95"]),
                     *(_g(medians[j]) if j < len(medians) else "–" for j in range(joints))])
    head = ["law", "disturbance", "max_j abs(e_j) p50", "p95", *(f"median abs(e_{j + 1})" for j in range(joints))]
    return ["", *_table(head, body), "",
            "Final error e = target − measured position at T_f (°); the target counts as missed beyond "
            + ", ".join(f"{t:g}° on joint {j + 1}" for j, t in enumerate(TARGET_TOLERANCE_DEG)) + "."]


def _claim_lines(results: Sequence[ClaimResult]) -> list[str]:
    lines = ["", "Each claim is a set of pairwise orderings \"A < B\" on one metric, in each of its profiles. "
             "A comparison uses the samples where both runs are scored (paired: sample i is the same rig for "
             "every law); its statistic is the mean over the samples of ln(B/A) (> 0 when A is lower), with a "
             "seeded percentile bootstrap interval over the samples. With m comparisons in a claim every "
             "interval is at the **Bonferroni-corrected** two-sided level 1 − 0.05/m, so that the claim as a "
             "whole is tested at family-wise 95 %. An ordering *holds* if its interval is above 0, is "
             "*reversed* if below 0, else *undecided*; a claim *survives* if all its orderings hold, *fails* if "
             "one is reversed, else is *undecided*. Only laws and disturbances present in the data are tested. "
             "The L2 claims compare L2² (per sample ln of the L2² ratio is twice that of L2: the same verdicts).",
             "", *_table(["claim", "verdict", "comparisons m", "level", "samples", "whole claim holds in"],
                         [[r.claim.id, f"**{r.verdict}**", str(r.m), _pct(r.confidence) if r.m else "–",
                           str(r.n_samples), _pct(r.share_all)] for r in results])]
    for r in results:
        claim = r.claim
        lines += ["", f"### {claim.id}. {claim.text}: **{r.verdict}**", ""]
        if not r.m:
            lines.append(f"Not tested: its laws or profiles ({', '.join(claim.disturbances)}) are not in the data.")
            continue
        lines.append(f"Metric `{claim.metric}`; m = {r.m} comparisons, each interval at 1 − 0.05/{r.m} = "
                     f"{_pct(r.confidence)} (Bonferroni). The whole claim holds sample by sample in "
                     f"{_pct(r.share_all)} of the {r.n_samples} samples where all its runs are scored.")
        level = _pct(r.confidence)
        body = [[c.disturbance, f"{c.better} < {c.worse}", str(c.n), _g(c.ratio), _g(c.mean_log_ratio),
                 f"[{_g(c.interval[0])}, {_g(c.interval[1])}]" if c.verdict != TOO_FEW else TOO_FEW,
                 _pct(c.share_better), _p(c.p_value), c.verdict] for c in r.comparisons]
        lines += ["", *_table(["disturbance", "A < B", "pairs", "B/A (geom. mean)", "mean ln(B/A)", f"{level} interval",
                               "share A < B", "sign-test p", "verdict"], body)]
        if r.untested:
            lines += ["", "Not tested (law or disturbance absent): "
                      + ", ".join(f"{a} < {b} in {d}" for a, b, d in r.untested) + "."]
    return lines


def _sensitivity_lines(entries: Sequence[Mapping[str, Any]], rows: Sequence[Mapping[str, Any]]) -> list[str]:
    lines = ["", "Per law and disturbance, over the scored runs, the perturbed features (per-joint parameters "
             "flattened, constants and the noise seed left out) ranked by |Spearman ρ| with the score; ρ² is the "
             "share of the score's rank variance the feature explains alone. A first-order, monotone screen: it "
             "does not see interactions or non-monotone effects; chosen because ranks are robust to the heavy "
             "tails of Monte-Carlo scores and need no model. With n samples, |ρ| below about 2/√n is "
             "indistinguishable from noise (marked †); among k features about 0.05 k pass it by chance."]
    cells: dict[tuple[str, str, str], list[Mapping[str, Any]]] = {}
    for entry in entries:
        cells.setdefault((entry["law"], entry["disturbance"], entry["metric"]), []).append(entry)
    for metric in SENSITIVITY_METRICS:
        body = []
        for row in rows:
            cell = sorted(cells.get((row["law"], row["disturbance"], metric), []), key=lambda e: e["rank"])
            n = row[metric]["n"]
            threshold = noise_threshold(n)
            if cell:
                ranked = [f"`{e['feature']}` {e['rho']:+.2f}{' †' if abs(e['rho']) < threshold else ''} "
                          f"(ρ² {_g(e['rho_sq'], 2)}, p {_p(e['p_value'])})" for e in cell[:TOP_FEATURES]]
            else:
                ranked = [TOO_FEW if n < 3 else "no perturbed feature"]
            ranked += [""] * (TOP_FEATURES - len(ranked))
            body.append([row["law"], row["disturbance"], str(n), _g(threshold), *ranked])
        head = ["law", "disturbance", "n", "2/√n", *(f"#{i}" for i in range(1, TOP_FEATURES + 1))]
        lines += ["", f"### {_TITLES[metric]} ({metric})", "", *_table(head, body)]
    return lines


# -- the report ---------------------------------------------------------------------------------------------------
def write_report(runs: Iterable[Mapping[str, Any]], directory: Path | str, *,
                 header: Mapping[str, Any] | None = None) -> Path:
    """Write ``directory/report.md`` and its figures under ``directory/figures/``.

    Parameters
    ----------
    runs : iterable of dict
        The campaign's records (``uarm_control.campaign.records``); may be empty.
    directory : path-like
        Where to write (created if missing).
    header : dict, optional
        Printed first, every key as given (seed, samples, rig, perturbation ranges, wall times ...):
        numbers to 3 significant digits, sequences joined, a mapping of mappings as a nested list.

    Returns
    -------
    Path
        The markdown file.

    Notes
    -----
    Deterministic for given records (the bootstrap is seeded, :mod:`.statistics`). A figure with
    nothing to draw (no scored run; no sensitivity entry) is not written and not linked. Zero runs
    give a report that says so; statistics that need at least 2 samples say "too few samples".
    """
    runs = list(runs)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    figures = directory / FIGURES_DIR
    laws = law_order(str(r["law"]) for r in runs)
    disturbances = disturbance_order(str(r["disturbance"]) for r in runs)

    lines = ["# Monte-Carlo robustness campaign", ""]
    if header:
        lines += ["## Campaign", "", *_header_lines(header), ""]
    lines += ["## Data", "", *_data_lines(runs, laws, disturbances)]
    if not runs:
        lines += ["", "No runs: nothing to summarise."]
        path = directory / REPORT_NAME
        atomic_write_text(path, "\n".join(lines) + "\n")
        return path

    rows = summary_table(runs)
    claims = evaluate_claims(runs, CLAIMS)
    entries = sensitivity_ranking(runs)
    drawn = {
        "E_tau": _box_figure(runs, "E_tau", laws, disturbances, figures / E_TAU_FIGURE),
        "L2_sq_deg": _box_figure(runs, "L2_sq_deg", laws, disturbances, figures / L2_FIGURE),
        "sensitivity": _sensitivity_figure(entries, "L2_sq_deg", laws, disturbances, figures / SENSITIVITY_FIGURE),
    }

    def embed(key: str, caption: str) -> list[str]:
        path = drawn[key]
        return ["", f"![{caption}]({FIGURES_DIR}/{path.name})"] if path is not None else []

    lines += ["", "## Summary", *_summary_lines(rows),
              *embed("E_tau", "E_τ per law and disturbance"), *embed("L2_sq_deg", "L2² per law and disturbance")]
    lines += ["", "## Failures", *_failure_lines(rows), "", "### Where the joints ended", *_final_error_lines(rows)]
    lines += ["", "## The seed's claims", *_claim_lines(claims)]
    lines += ["", "## Sensitivity", *_sensitivity_lines(entries, rows),
              *embed("sensitivity", "Spearman ρ of the top features with L2²")]
    path = directory / REPORT_NAME
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path
