"""The campaign's report: report.md names what the data hold and links figures that are PNG files;
empty and one-sample campaigns do not break it."""
from __future__ import annotations

import math
import re

import numpy as np

from uarm_control.campaign.report import write_report

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
LAWS = ("hinf", "h2", "mu")
PROFILES = ("none", "td1")


def record(sample, law, disturbance, E_tau, L2_sq_deg, params):
    faulted = E_tau is None
    return {"sample": sample, "law": law, "disturbance": disturbance, "params": params,
            "E_tau": E_tau, "L2_deg": None if faulted else math.sqrt(L2_sq_deg),
            "L2_sq_deg": None if faulted else L2_sq_deg,
            "final_error_deg": [0.0, 0.1, 0.0], "failed": faulted, "failure": "fault: plant died" if faulted else "",
            "worker": "tcp://127.0.0.1:2", "wall_s": 2.5}


def campaign(samples=6, faulted=((1, "mu", "td1"), (4, "h2", "none"))):
    rng = np.random.default_rng(4)
    runs = []
    for i in range(samples):
        params = {"payload_mass": float(rng.uniform(0.3, 0.6)),
                  "friction_coulomb": [float(v) for v in rng.uniform(0, 0.1, 3)],
                  "command_delay": 2, "noise_seed": int(rng.integers(0, 10**6))}
        for law in LAWS:
            for d in PROFILES:
                bad = (i, law, d) in faulted
                scale = {"hinf": 1.0, "h2": 2.0, "mu": 1.3}[law]
                runs.append(record(i, law, d, None if bad else scale * (1 + params["payload_mass"]),
                                   None if bad else 3.0 * scale * float(rng.lognormal(0, 0.3)), params))
    return runs


def linked_files(report):
    return re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report.read_text(encoding="utf-8"))


def test_the_report_names_every_law_and_disturbance_and_links_png_figures(tmp_path):
    header = {"seed": 7, "samples": 6, "rig": "uarm2", "perturbation ranges": {"payload_mass": [0.3, 0.6]},
              "wall time (s)": 12.345}
    path = write_report(campaign(), tmp_path / "out", header=header)
    assert path == tmp_path / "out" / "report.md"
    text = path.read_text(encoding="utf-8")
    for name in (*LAWS, *PROFILES, "seed", "rig", "uarm2", "perturbation ranges", "payload_mass", "wall time (s)"):
        assert name in text, name
    assert "td2" not in text.split("## Data")[1].split("## Summary")[0]  # only what the data hold
    links = linked_files(path)
    assert len(links) >= 2
    for link in links:
        assert not link.startswith("/")  # relative
        figure = path.parent / link
        assert figure.is_file(), link
        assert figure.read_bytes()[:8] == PNG_SIGNATURE, link
    assert {"figures/campaign_E_tau.png", "figures/campaign_L2.png"} <= set(links)
    again = write_report(campaign(), tmp_path / "again", header=header)
    assert again.read_text(encoding="utf-8") == text  # deterministic


def test_zero_runs_and_one_sample_do_not_crash(tmp_path):
    empty = write_report([], tmp_path / "empty")
    text = empty.read_text(encoding="utf-8")
    assert "- **runs**: 0\n" in text and "- **samples**: 0\n" in text and "No runs: nothing to summarise." in text
    for link in linked_files(empty):
        assert (empty.parent / link).is_file()
    one = write_report(campaign(samples=1, faulted=()), tmp_path / "one")
    text = one.read_text(encoding="utf-8")
    assert "too few samples" in text
    for link in linked_files(one):
        assert (one.parent / link).read_bytes()[:8] == PNG_SIGNATURE


def test_the_seeds_l2_stands_beside_both_readings(tmp_path):
    """issue 20.3: the seed prints one L2 per cell (Table 6, H2: 4.9); the summary shows it beside L2² (°²)
    and beside L2 (°), the two readings of it."""
    text = write_report(campaign(), tmp_path / "out", header={}).read_text(encoding="utf-8")
    for title in ("### L2² (°²)", "### L2 (°)"):
        section = text.split(title)[1].split("###")[0]
        assert "seed 000" in section.splitlines()[2]
        row = next(line for line in section.splitlines() if line.startswith("| h2 | none |"))
        assert row.rstrip(" |").endswith("4.9"), row
