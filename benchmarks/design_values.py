"""Our own values in seed 000's designs, each against an alternative, measured on Tables 5-8 (issue 20.1;
docs/assumptions.md, *Our own values in the designs*).

``python benchmarks/design_values.py --output DIR [--rig calibrated] [--only NAME ...] [--jobs 2]``

For the baseline (every default) and each alternative of :data:`ALTERNATIVES`: design in this process
(an alternative that is no design option patches the reading for its design only), write
``DIR/<name>/design.json``, run ``study --design-file`` on the laws whose exported discrete controller
differs from the baseline's (the other laws' runs are the baseline's: same controller, same lockstep
rig, bit for bit) and collect Table 5, the gain σ̄(K(e^{jω dt})) of every exported controller at
1 and 100 rad/s, and the 24 cells of Tables 6-8 with the fit to the seed in both L2 readings. Writes
``DIR/design_values.json`` and prints a markdown summary. Asserts nothing.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from uarm_control import seed000
from uarm_control.scoring import RunScore, paper_fit
from uarm_control.synthesis import generalized_plant
from uarm_control.synthesis.design_file import design_to_dict, write_design_file
from uarm_control.synthesis.options import DesignOptions
from uarm_control.synthesis.pipeline import design_all
from uarm_control.synthesis.report.table5 import table5

ROBUST = ("h2", "hinf", "h2hinf", "mu")


@contextlib.contextmanager
def _patched(target: object, name: str, value: object) -> Iterator[None]:
    old = getattr(target, name)
    setattr(target, name, value)
    try:
        yield
    finally:
        setattr(target, name, old)


def _observable(realisation: Callable) -> Callable:
    """A first-order weight in observable canonical form (C = 1, B = c b) instead of B = 1."""
    def weight(*args: float) -> tuple[np.ndarray, ...]:
        a, b, c, d = realisation(*args)
        return a, c @ b, np.ones_like(c), d
    return weight


def _observable_weights() -> contextlib.AbstractContextManager:
    stack = contextlib.ExitStack()
    stack.enter_context(_patched(generalized_plant, "performance_weight_ss",
                                 _observable(generalized_plant.performance_weight_ss)))
    stack.enter_context(_patched(generalized_plant, "uncertainty_weight_ss",
                                 _observable(generalized_plant.uncertainty_weight_ss)))
    return stack


def _garbled_e1(value: float) -> Callable[[], contextlib.AbstractContextManager]:
    entries = seed000.E1_PHASE2_ENTRIES + ((0, 5, value),)
    return lambda: _patched(seed000, "E1_PHASE2_ENTRIES", entries)


#: ``name: (what is changed, DesignOptions overrides, patch or None)``.
ALTERNATIVES: dict[str, tuple[str, dict, Callable[[], contextlib.AbstractContextManager] | None]] = {
    "baseline": ("every default", {}, None),
    "e2_0.01": ("phase-2 E2 magnitude 0.01 (the reading before issue 20)", {"phase2_e2": 0.01}, None),
    "e2_1": ("phase-2 E2 magnitude 1", {"phase2_e2": 1.0}, None),
    "mixed_margin_0.1": ("mixed design at 1.1 gamma_opt of its channel", {"mixed_margin": 0.1}, None),
    "hinf_margin_0.001": ("central H-inf controller at 1.001 gamma_opt", {"hinf_margin": 0.001}, None),
    "hinf_margin_0.1": ("central H-inf controller at 1.1 gamma_opt", {"hinf_margin": 0.1}, None),
    "kv_phase1_10": ("phase-1 Kv 10 (lost in Table 2)", {"kv_phase1": 10.0}, None),
    "eps_0.01": ("epsilon = 0.01 (Table 3's '0.01' under 'eps (%)' read as a number)", {"eps": 0.01}, None),
    "mu_iter_2": ("D-K iteration stopped at 2 iterations (the seed's Table 5 shows 2)", {"mu_max_iter": 2}, None),
    "mu_exact_d": ("exact pointwise D-scales (no regularisation towards 1)", {"mu_dscale_rel": 0.0}, None),
    "mu_grid_140": ("mu frequency grid of 140 points instead of 280", {"mu_grid": (1e-6, 1e8, 140)}, None),
    "no_direct": ("reduction + Tustin always (no direct discrete design)", {"sd_tolerance": 1e9}, None),
    "prewarp_1000": ("Tustin pre-warped at 1000 rad/s", {"prewarp": 1000.0}, None),
    "e1_garbled_-1": ("phase-2 E1 garbled entry (row 1, column 6) read as -1", {}, _garbled_e1(-1.0)),
    "e1_garbled_-1000": ("phase-2 E1 garbled entry read as -1000", {}, _garbled_e1(-1000.0)),
    "weights_observable": ("weights in observable canonical form (C = 1) instead of B = 1", {}, _observable_weights),
}


def _gain(K: dict, w: float) -> float:
    n, D = len(K["A"]), np.atleast_2d(np.asarray(K["D"], float))
    if not n:
        return float(np.linalg.norm(D, 2))
    A = np.asarray(K["A"], float).reshape(n, n)
    B, C = np.asarray(K["B"], float).reshape(n, D.shape[1]), np.asarray(K["C"], float).reshape(D.shape[0], n)
    z = np.exp(1j * w * K["dt"])
    return float(np.linalg.norm(C @ np.linalg.solve(z * np.eye(n) - A, B) + D, 2))


def _changed_laws(design: dict, baseline: dict | None) -> list[str]:
    if baseline is None:
        return list(ROBUST)
    changed = []
    for law in ROBUST:
        for ph in ("1", "2"):
            a = design["phases"][ph]["methods"][law]["discrete_controller"]
            b = baseline["phases"][ph]["methods"][law]["discrete_controller"]
            if any(not np.array_equal(np.asarray(a[k]), np.asarray(b[k])) for k in "ABCD"):
                changed.append(law)
                break
    return changed


def _study(design_file: Path, laws: list[str], out: Path, rig: str, jobs: int) -> dict:
    cmd = [sys.executable, "-m", "uarm_control.cli.study", "--design-file", str(design_file), "--rig", rig,
           "--output", str(out), "--no-figures", "--no-progress", "--jobs", str(jobs), "--laws", *laws]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return json.loads((out / "results.json").read_text())


def run(name: str, out: Path, rig: str, jobs: int, baseline: dict | None) -> dict:
    what, overrides, patch = ALTERNATIVES[name]
    folder = out / name
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    opts = DesignOptions(**overrides)
    try:
        with patch() if patch else contextlib.nullcontext():
            data = design_to_dict(design_all(opts, log=lambda m: None), opts,
                                  total_seconds=time.perf_counter() - t0)
    except Exception as error:  # the design itself is the finding (e.g. a realisation it cannot solve in)
        if baseline is None:
            raise
        return {"name": name, "what": what, "error": f"{type(error).__name__}: {error}",
                "seconds": time.perf_counter() - t0}
    write_design_file(folder / "design.json", data)
    changed = _changed_laws(data, baseline["design"] if baseline else None)
    cells: dict[str, dict] = {}
    finals: dict[str, list] = {}
    if changed:
        results = _study(folder / "design.json", changed, folder / "study", rig, jobs)
        cells = {f"{s['controller']}/{s['disturbance']}": {k: s[k] for k in ("E_tau", "L2_deg", "L2_sq_deg")}
                 for s in results["scores"]}
        finals = {f"{r['law']}/{r['disturbance']}": r.get("final_positions_deg") for r in results["runs"]}
    if baseline is not None:
        cells = {**baseline["cells"], **cells}
        finals = {**baseline["final_positions_deg"], **finals}
    gains = {f"{law}/{ph}": [_gain(data["phases"][ph]["methods"][law]["discrete_controller"], w) for w in (1.0, 100.0)]
             for law in ROBUST for ph in ("1", "2")}
    return {"name": name, "what": what, "overrides": {k: list(v) if isinstance(v, tuple) else v
                                                      for k, v in overrides.items()},
            "changed_laws": changed, "table5": table5(data)[1], "gain_1_100": gains, "cells": cells,
            "final_positions_deg": finals, "fit": _fit(cells), "design": data, "seconds": time.perf_counter() - t0}


def _fit(cells: dict) -> dict:
    scores = [RunScore(bag=key, controller=key.split("/")[0], disturbance=key.split("/")[1], E_tau=v["E_tau"],
                       L2_deg=v["L2_deg"], T_f=5.0, samples=0, missing_periods=0, complete=True)
              for key, v in cells.items()]
    out = {}
    for reading in ("L2_deg", "L2_sq_deg"):
        fit = paper_fit(scores, reading)
        if fit is not None:
            out[reading] = {"mean_abs_log": fit.mean_abs_log, "mean_abs_log_l2": fit.mean_abs_log_l2,
                            "within_x3": fit.within, "cells": fit.cells}
    return out


def summary(rows: list[dict]) -> str:
    lines = ["| alternative | laws rerun | H∞ γ_opt p1 / p2 | H2/H∞ γ p1 / p2 | μ it. 1, 2 p2 | |K(j1)| h2hinf p1 / p2 "
             "| fit ° (mean \\|ln\\|, ×3) | fit °² | h2hinf L2 ° none/td1/td2 |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['name']} | design failed: {r['error']} | | | | | | | |")
            continue
        t5, g, f = r["table5"], r["gain_1_100"], r["fit"]
        mu2 = t5["2"]["mu_gammas"]
        l2 = " / ".join(f"{r['cells'][f'h2hinf/{d}']['L2_deg']:.2f}" for d in ("none", "td1", "td2"))
        lines.append(
            f"| {r['name']} | {','.join(r['changed_laws']) or '–'} | {t5['1']['hinf_gamma_opt']:.4f} / "
            f"{t5['2']['hinf_gamma_opt']:.4f} | {t5['1']['h2hinf_gamma']:.4f} / {t5['2']['h2hinf_gamma']:.4f} | "
            f"{mu2[0]:.4f}, {mu2[1]:.4f} | {g['h2hinf/1'][0]:.1f} / {g['h2hinf/2'][0]:.1f} | "
            f"{f['L2_deg']['mean_abs_log']:.3f}, {f['L2_deg']['within_x3']} | "
            f"{f['L2_sq_deg']['mean_abs_log']:.3f}, {f['L2_sq_deg']['within_x3']} | {l2} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--output", type=Path, required=True)
    p.add_argument("--rig", default="calibrated")
    p.add_argument("--only", nargs="+", choices=list(ALTERNATIVES), help="alternatives to run (the baseline always)")
    p.add_argument("--jobs", type=int, default=2)
    args = p.parse_args(argv)
    names = [n for n in ALTERNATIVES if n != "baseline" and (not args.only or n in args.only)]
    rows = [run("baseline", args.output, args.rig, args.jobs, None)]
    for name in names:
        rows.append(run(name, args.output, args.rig, args.jobs, rows[0]))
        print(f"{name}: {rows[-1]['seconds']:.0f} s, reran {rows[-1].get('changed_laws', rows[-1].get('error'))}",
              file=sys.stderr, flush=True)
        slim = [{k: v for k, v in r.items() if k != "design"} for r in rows]
        (args.output / "design_values.json").write_text(json.dumps(slim, indent=1) + "\n")
    print(summary(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
