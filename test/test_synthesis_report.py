"""The report (``synthesis.report``): studies, figures and the markdown page, from a small real
design (both phases, the fast methods h2, hinf and mu; a few seconds)."""
import functools

import control
import matplotlib.image as mpimg
import numpy as np
import pytest
from _synthesis_common import ss_from

from uarm_control import seed000
from uarm_control.synthesis.design_file import design_to_dict
from uarm_control.synthesis.options import DesignOptions
from uarm_control.synthesis.pipeline import design_all
from uarm_control.synthesis.report import (
    SEED_TABLE5,
    make_figures,
    render_markdown,
    render_report,
    sensitivity_studies,
)
from uarm_control.synthesis.report.differences import why_differ
from uarm_control.synthesis.report.studies import KV_SWEEP
from uarm_control.synthesis.report.table5 import table5

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker.
pytestmark = pytest.mark.xdist_group("synthesis_report")

FAST = ("h2", "hinf", "mu")


@functools.cache
def _run():
    opts = DesignOptions()
    designs = design_all(opts, methods=FAST)
    data = design_to_dict(designs, opts, total_seconds=1.0)
    data["studies"] = sensitivity_studies(opts)
    return opts, designs, data


@pytest.fixture(scope="module")
def run():
    return _run()


def _table_row(md: str, first_cell: str) -> list[str]:
    """Cells of the first table row whose first cell starts with ``first_cell``."""
    for line in md.splitlines():
        if line.startswith("| " + first_cell):
            return [c.strip() for c in line.strip().strip("|").split("|")]
    raise AssertionError(f"no row {first_cell!r}")


def test_seed_table5_is_the_seed_module():
    assert SEED_TABLE5 is seed000.TABLE_5
    assert SEED_TABLE5[1]["hinf"] == 1.43 and SEED_TABLE5[2]["mu"] == [0.94, 0.92]


def test_markdown_gamma_table_has_design_and_seed_values(run):
    _, _, data = run
    md = render_markdown(data, None, "docs/design.md", "design --json x.json")
    row = _table_row(md, "H∞: γ_opt")
    g = [data["phases"][p]["methods"]["hinf"]["details"]["gamma_opt"] for p in ("1", "2")]
    assert row[1:] == [f"{g[0]:.4f}", "1.43", f"{g[1]:.4f}", "0.94"]
    # the mixed design was not run: its cells are dashes, the seed's values still shown
    row = _table_row(md, "H2/H∞: γ of the constrained channel")
    assert row[1:] == ["–", "1.05", "–", "0.999"]
    # one row per D-K iteration, with the seed's μ column next to it
    its = data["phases"]["1"]["methods"]["mu"]["details"]["iterations"]
    row = _table_row(md, "μ iteration 2")
    assert row[1].startswith(f"{its[1]['gamma']:.4f} / {its[1]['mu_peak']:.4f}")
    assert row[2] == "0.99" and row[4] == "0.92"
    assert "design --json x.json" in md and "h2hinf" not in _section(md, "## Continuous")


def _section(md: str, head: str) -> str:
    start = md.index(head)
    end = md.find("\n## ", start + 1)
    return md[start:end if end > 0 else None]


def test_markdown_loop_norms_match_an_independent_computation(run):
    """The continuous ‖·‖∞ in the loops table equals python-control's (SLICOT AB13DD) norm."""
    _, _, data = run
    md = render_markdown(data, None, "docs/design.md", "design")
    sec = _section(md, "## Continuous and sampled-data closed loops")
    for p in ("1", "2"):
        for m in FAST:
            e = data["phases"][p]["methods"][m]
            part = e["plant"]["partition"]
            CL = ss_from(e["plant"]).lft(ss_from(e["controller"]), nu=part["nu"],
                                         ny=part["ny"])
            hinf = control.system_norm(CL, "inf")
            line = next(x for x in sec.splitlines() if x.startswith(f"| {p} | {m} |"))
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            assert float(cells[3]) == pytest.approx(hinf, rel=1e-4, abs=6e-5)
            assert cells[8] == e["digital"]["route"]
            assert cells[9] == (f"{len(e['controller']['A'])} → "
                                f"{len(e['discrete_controller']['A'])}")


def test_markdown_studies_and_timings(run):
    _, _, data = run
    md = render_markdown(data, None, "docs/design.md", "design")
    st = data["studies"]
    kv = _table_row(md, "Kv |")
    assert len(kv) == 1 + len(KV_SWEEP)
    gam = _table_row(md, "γ_opt |")
    assert [float(x) for x in gam[1:]] == pytest.approx(
        [r["gamma_opt"] for r in st["kv_phase1"]], abs=6e-5)
    timing = _section(md, "## Timings")
    assert timing.count("| 1 |") == len(FAST) and timing.count("| 2 |") == len(FAST)
    assert "**1.00**" in timing                            # the total passed in


def test_studies_structure_and_facts(run):
    opts, designs, data = run
    st = data["studies"]
    assert set(st) == {"kv_phase1", "eps", "phase2_e2", "mu_exact_dscales",
                       "hinf_margin_phase2", "mixed_margin", "seconds"}
    assert [r["Kv"] for r in st["kv_phase1"]] == pytest.approx(list(KV_SWEEP))
    # the design's own gamma_opt is the study's row for the chosen Kv and eps
    row = next(r for r in st["kv_phase1"] if r["Kv"] == opts.kv_phase1)
    assert row["gamma_opt"] == pytest.approx(designs[1].methods["hinf"].details.gamma_opt,
                                             rel=2 * opts.hinf_rtol)
    eps_row = next(r for r in st["eps"] if r["eps"] == 1e-4)
    assert eps_row["phase2_gamma_opt"] == pytest.approx(
        designs[2].methods["hinf"].details.gamma_opt, rel=2 * opts.hinf_rtol)
    # the H-infinity margin study: gamma = (1 + margin) gamma_opt, closed loop below gamma
    for r in st["hinf_margin_phase2"]:
        assert r["gamma"] == pytest.approx((1 + r["margin"]) * eps_row["phase2_gamma_opt"],
                                           rel=2 * opts.hinf_rtol)
        assert r["continuous"] <= r["gamma"] * (1 + 1e-6)
    assert [r["E2_entry"] for r in st["phase2_e2"]] == [10.0, 1.0, 0.1, 0.01]
    assert {(r["phase"], r["margin"]) for r in st["mixed_margin"]} == {
        (1, 0.1), (1, 0.5), (2, 0.1), (2, 0.5)}


def test_why_differ_interpolates_kv_from_the_study():
    """Kv at which phase-1 γ_opt would equal the seed's 1.43, by linear interpolation."""
    data = dict(options=dict(kv_phase1=20.0),
                studies=dict(kv_phase1=[dict(Kv=10.0, gamma_opt=1.33),
                                        dict(Kv=20.0, gamma_opt=1.53)]),
                phases={"1": dict(methods=dict(hinf=dict(details=dict(gamma_opt=1.5)))),
                        "2": dict(methods=dict(hinf=dict(details=dict(gamma_opt=0.8))))})
    lines = why_differ(data)
    assert "Kv ≈ 15.0" in lines[0]                  # 10 + 10 (1.43 - 1.33) / 0.2
    assert "17.5 % higher" in lines[1]              # 0.94 / 0.8 - 1
    data["studies"]["kv_phase1"] = [dict(Kv=10.0, gamma_opt=1.6), dict(Kv=20.0, gamma_opt=1.7)]
    assert "Kv ≈" not in why_differ(data)[0]        # out of the studied range: no claim


def test_figures_are_png_of_the_drawn_size(run, tmp_path):
    _, designs, data = run
    files = make_figures(designs, tmp_path / "fig", 1e-3)
    names = sorted(f.name for f in files)
    assert names == sorted(f"phase{p}_{k}.png" for p in (1, 2)
                           for k in ("S", "KS", "weights", "mu"))
    for f in files:
        raw = f.read_bytes()
        assert raw[:8] == b"\x89PNG\r\n\x1a\n" and len(raw) > 10_000
        img = mpimg.imread(f)
        # figure size (in) x 110 dpi; not a blank image
        w_in, h_in = (7.5, 4.6) if f.stem.endswith(("_S", "_KS")) else (7.0, 4.0)
        assert img.shape[:2] == (round(h_in * 110), round(w_in * 110))
        assert np.std(img[..., :3]) > 0.05
    out = render_report(data, files, tmp_path / "design.md", "design")
    text = out.read_text(encoding="utf-8")
    for f in files:
        assert f"![{f.stem}](fig/{f.name})" in text      # relative to the report
    out = render_report(data, files, tmp_path / "docs" / "design.md", "design")
    assert f"![phase1_S]({files[0].parent.resolve().as_posix()}/phase1_S.png)" in \
        out.read_text(encoding="utf-8")                  # outside its directory: as given


def test_table5_puts_the_seeds_values_beside_ours():
    design = {"phases": {str(p): {"methods": {
        "hinf": {"gamma": 1.5, "details": {"gamma_opt": 1.4}},
        "h2hinf": {"gamma": 1.06},
        "mu": {"details": {"gammas": [1.41, 0.998, 0.987]}, "mu_peaks": [1.2, 0.99, 0.98]}}} for p in (1, 2)}}
    text, data = table5(design)
    assert "| APA, phase 1 | 1.400 (1.43) | 1.060 (1.05) | 1.410 (1.43) | 0.998 (0.99) | 0.987 |" in text
    assert "| APA, phase 2 | 1.400 (0.94) | 1.060 (0.999) | 1.410 (0.94) | 0.998 (0.92) | 0.987 |" in text
    assert data["1"]["mu_peaks"] == [1.2, 0.99, 0.98] and data["2"]["hinf_gamma"] == 1.5
