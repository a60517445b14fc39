"""The *Why the numbers differ from Table 5* paragraphs, every number taken from the design-file
dictionary (and its ``studies``) and the seed's Table 5."""
from __future__ import annotations

import numpy as np

from ...contract import H2HINF, HINF, MU
from .common import SEED_TABLE5

__all__ = ["why_differ"]


def _hinf(data: dict, g1: float, g2: float, st: dict) -> list[str]:
    txt = (f"* **H∞, phase 1.** γ_opt = {g1:.4f} with the chosen Kv = "
           f"{data['options']['kv_phase1']:g} (seed {SEED_TABLE5[1][HINF]}). γ_opt grows "
           "monotonically with the missing Kv (table above)")
    kv = st.get("kv_phase1")
    if kv:
        ks = np.array([r["Kv"] for r in kv])
        gs = np.array([r["gamma_opt"] for r in kv])
        if gs.min() <= SEED_TABLE5[1][HINF] <= gs.max():
            kstar = float(np.interp(SEED_TABLE5[1][HINF], gs, ks))
            txt += (f"; the seed's value would correspond to Kv ≈ {kstar:.1f}, which is not "
                    "used, to avoid tuning to the table")
    out = [txt + "."]
    txt = (f"* **H∞, phase 2.** γ_opt = {g2:.4f} with the printed gains, vs "
           f"{SEED_TABLE5[2][HINF]} in the seed ({100 * (SEED_TABLE5[2][HINF] / g2 - 1):.1f} % "
           "higher). γ_opt does not depend on the state-space realisation, and the two "
           "readings of ε give")
    if st.get("eps"):
        txt += " " + " and ".join(f"{r['phase2_gamma_opt']:.4f} (ε = {r['eps']:g})"
                                  for r in st["eps"])
    txt += (". The bisection here is to 1e-4 and agrees with SLICOT SB10AD (test suite), so "
            "the difference is not numerical; the seed's phase-2 plant must differ from the "
            "printed data in a way the text does not record. The printed data are kept.")
    out.append(txt)
    return out


def _mixed_phase1(e: dict) -> str:
    d1 = e["details"]
    return (f"* **H2/H∞, phase 1.** γ = {e['continuous']['gamma']:.4f} = "
            f"(1 + {d1['margin']:g}) × γ_opt of the constrained channel "
            f"({d1['gamma_opt_channel']:.4f}); the seed reports "
            f"{SEED_TABLE5[1][H2HINF]}. The coupled equations are singular at the "
            "channel optimum, so a margin is needed, as for the H∞ central controller.")


def _mixed_phase2(e: dict, st: dict, e2: float | None) -> str:
    d2 = e["details"]
    used = "" if e2 is None else f" with the E2 entry e = {e2:g}"
    txt = (f"* **H2/H∞, phase 2.** γ = {e['continuous']['gamma']:.4f}{used} "
           f"(channel optimum {d2['gamma_opt_channel']:.4f}); the seed reports "
           f"{SEED_TABLE5[2][H2HINF]}.")
    e2s = st.get("phase2_e2")
    if e2s:
        lo = min(r["gamma_opt_channel"] for r in e2s)
        near = min(e2s, key=lambda r: abs(np.log(r["gamma_opt_channel"] / SEED_TABLE5[2][H2HINF])))
        txt += (f" Over the E2 magnitudes of the table the channel optimum never goes below "
                f"{lo:.4f}, so {SEED_TABLE5[2][H2HINF]} is out of reach with the printed "
                f"E1; the magnitude nearest to it ({near['E2_entry']:g}, γ_opt "
                f"{near['gamma_opt_channel']:.4f}) is not used: the design follows the printed "
                "10 and a reading is never picked from a table the results are compared with "
                "(docs/assumptions.md, O4).")
    return txt


def _mu(p: str, e: dict, st: dict) -> str:
    its = e[MU]["details"]["iterations"]
    seed = SEED_TABLE5[int(p)][MU]
    txt = (f"* **μ, phase {p}.** Iteration 1 is the H∞ design (γ = {its[0]['gamma']:.4f}, "
           f"seed {seed[0]}); iteration 2 reaches γ = {its[1]['gamma']:.4f} / μ = "
           f"{its[1]['mu_peak']:.4f} (seed {seed[1]})" if len(its) > 1 else
           f"* **μ, phase {p}.** only one iteration")
    ex = [r for r in st.get("mu_exact_dscales", []) if str(r["phase"]) == p]
    if ex:
        txt += (". With the exact pointwise D-scales instead of the ones regularised "
                "towards the identity the peaks would be "
                + ", ".join(f"{x:.4f}" for x in ex[0]["mu_peaks"])
                + f", but that controller has ‖F_l(P, K)‖∞ = {ex[0]['hinf_norm_on_P']:.2f} "
                f"(vs {e[MU]['continuous']['hinf_norm']:.2f} here): it exploits the "
                "frequencies where μ does not depend on d with a very large high-frequency "
                "gain (see assumptions)")
    return txt + ". MATLAB `dkit`'s fitting choices in the seed are not recorded."


def why_differ(data: dict) -> list[str]:
    """The *Why the numbers differ* paragraphs (one markdown bullet each)."""
    ph = data["phases"]
    st = data.get("studies") or {}
    out = []
    e1, e2 = ph.get("1", {}).get("methods", {}), ph.get("2", {}).get("methods", {})
    if HINF in e1 and HINF in e2:
        out += _hinf(data, e1[HINF]["details"]["gamma_opt"],
                     e2[HINF]["details"]["gamma_opt"], st)
    if H2HINF in e1:
        out.append(_mixed_phase1(e1[H2HINF]))
    if H2HINF in e2:
        out.append(_mixed_phase2(e2[H2HINF], st, (data.get("options") or {}).get("phase2_e2")))
    for p, e in (("1", e1), ("2", e2)):
        if MU in e:
            out.append(_mu(p, e, st))
    return out
