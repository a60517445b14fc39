"""The campaign's statistics against facts computed here (numpy, scipy, hand counts), never against
the module's own output."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from uarm_control.campaign import statistics as st

ROBUST = ("h2", "hinf", "h2hinf", "mu")
PROFILES = ("none", "td1", "td2")


def record(sample, law, disturbance, E_tau=1.0, L2_sq_deg=1.0, *, params=None, failure="", failed=None):
    """A record with the contract's fields; ``E_tau = None`` makes a faulted run (no scores)."""
    faulted = E_tau is None
    failure = failure or ("fault: controller died" if faulted else "")
    return {"sample": sample, "law": law, "disturbance": disturbance,
            "params": params if params is not None else {"payload_mass": 0.4 + 0.01 * sample,
                                                         "noise_seed": 1000 + sample},
            "E_tau": E_tau, "L2_deg": None if faulted or L2_sq_deg is None else math.sqrt(L2_sq_deg),
            "L2_sq_deg": None if faulted else L2_sq_deg, "final_error_deg": [0.0, 0.0, 0.0],
            "failed": bool(failure) if failed is None else failed, "failure": failure,
            "worker": "tcp://127.0.0.1:1", "wall_s": 1.0}


# -- summary ----------------------------------------------------------------------------------------------
def test_summary_statistics_equal_numpys_formulas_and_failures_the_hand_counts():
    e_tau = [1.3, 0.7, 2.9, None, 1.1, 5.0, None, 0.95, 1.8, 1.2]
    l2_sq = [4.0, 2.5, 9.0, None, 3.0, 30.0, None, 2.0, 6.0, 3.3]
    failures = ["", "target: joint2 1.2° off", "torque_limit: joint1; target: joint3 0.8° off", "",
                "", "torque_limit: joint3", "", "", "", ""]
    runs = [record(i, "hinf", "td1", e, l, failure=f) for i, (e, l, f) in enumerate(zip(e_tau, l2_sq, failures))]
    runs += [record(i, "h2", "td1", 2.0 + i) for i in range(3)]  # another cell, must not mix in
    rows = st.summary_table(runs)
    row = next(r for r in rows if (r["law"], r["disturbance"]) == ("hinf", "td1"))
    assert row["n"] == 10 and row["n_scored"] == 8
    for metric, values in (("E_tau", e_tau), ("L2_sq_deg", l2_sq),
                           ("L2_deg", [None if v is None else math.sqrt(v) for v in l2_sq])):
        x = np.array([v for v in values if v is not None])
        s = row[metric]
        assert s["n"] == 8
        assert s["mean"] == pytest.approx(x.sum() / 8)
        assert s["sd"] == pytest.approx(math.sqrt(((x - x.mean()) ** 2).sum() / 7))
        assert [s["p5"], s["p50"], s["p95"]] == pytest.approx(np.percentile(x, [5, 50, 95]))
    # by hand: failed = 2 faults + 3 with reasons; target in runs 1, 2; torque_limit in 2, 5; fault in 3, 6
    assert row["n_failed"] == 5 and row["failure_rate"] == pytest.approx(0.5)
    assert row["failures"]["target"] == {"n": 2, "rate": pytest.approx(0.2)}
    assert row["failures"]["torque_limit"] == {"n": 2, "rate": pytest.approx(0.2)}
    assert row["failures"]["fault"] == {"n": 2, "rate": pytest.approx(0.2)}
    other = next(r for r in rows if r["law"] == "h2")
    assert other["n"] == 3 and other["E_tau"]["mean"] == pytest.approx(3.0) and other["failure_rate"] == 0.0


def test_summary_rows_in_the_contracts_order_and_one_run_has_no_sd():
    runs = [record(0, law, d) for d in ("td2", "none") for law in ("mu", "ct", "hinf")]
    rows = st.summary_table(runs)
    assert [(r["law"], r["disturbance"]) for r in rows] == [
        ("ct", "none"), ("ct", "td2"), ("hinf", "none"), ("hinf", "td2"), ("mu", "none"), ("mu", "td2")]
    assert math.isnan(rows[0]["E_tau"]["sd"]) and rows[0]["E_tau"]["mean"] == 1.0
    assert st.summary_table([]) == []


def test_a_repeated_run_counts_once_its_last_record():
    runs = [record(0, "h2", "none", 1.0), record(0, "h2", "none", 3.0)]
    (row,) = st.summary_table(runs)
    assert row["n"] == 1 and row["E_tau"]["mean"] == 3.0


# -- paired comparisons ---------------------------------------------------------------------------------------
def _pair(log_ratio, *, law_a="hinf", law_b="h2", metric="E_tau", seed=0):
    """Runs where B's score is a random base and A's is B's times ``exp(-log_ratio[i])``."""
    rng = np.random.default_rng(seed)
    b = np.exp(rng.normal(0.5, 0.6, len(log_ratio)))
    a = b * np.exp(-np.asarray(log_ratio))
    runs = []
    for i in range(len(b)):
        for law, value in ((law_a, a[i]), (law_b, b[i])):
            runs.append(record(i, law, "td1", value, value) if metric == "E_tau" else record(i, law, "td1", 1.0, value))
    return runs, a, b


def test_a_clear_ordering_holds_its_interval_contains_the_true_ratio_and_the_sign_test_is_scipys():
    rng = np.random.default_rng(7)
    noise = rng.normal(0.0, 0.02, 40)
    runs, a, b = _pair(0.3 + noise - noise.mean())
    c = st.paired_comparison(runs, "E_tau", "td1", "hinf", "h2")
    assert c.verdict == st.HOLDS and c.n == 40
    assert c.mean_log_ratio == pytest.approx(np.mean(np.log(b / a)))
    assert c.interval[0] < 0.3 < c.interval[1] and c.interval[0] > 0.0
    assert c.ratio == pytest.approx(math.exp(0.3))
    assert c.share_better == 1.0
    assert c.p_value == pytest.approx(stats.binomtest(40, 40, 0.5).pvalue)
    reversed_ = st.paired_comparison(runs, "E_tau", "td1", "h2", "hinf")
    assert reversed_.verdict == st.REVERSED and reversed_.interval[1] < 0.0
    again = st.paired_comparison(list(reversed(runs)), "E_tau", "td1", "hinf", "h2")
    assert again == c  # deterministic, whatever the records' order


def test_a_noisy_ordering_counts_its_wins_and_tests_them_as_scipy_does():
    rng = np.random.default_rng(3)
    runs, a, b = _pair(0.3 + rng.normal(0.0, 0.6, 30))
    c = st.paired_comparison(runs, "E_tau", "td1", "hinf", "h2")
    wins = int(np.sum(a < b))
    assert 0 < wins < 30
    assert c.n_better == wins and c.share_better == pytest.approx(wins / 30)
    assert c.p_value == pytest.approx(stats.binomtest(wins, 30, 0.5).pvalue)
    # the percentile interval of a mean of 30 has the normal-theory width 2 z s / sqrt(n) (s with
    # ddof 0, as the bootstrap resamples the sample itself) to within its skew and resampling noise
    d = np.log(b / a)
    width = 2.0 * stats.norm.ppf(0.975) * d.std(ddof=0) / math.sqrt(len(d))
    assert c.interval[1] - c.interval[0] == pytest.approx(width, rel=0.1)
    assert (c.interval[0] + c.interval[1]) / 2 == pytest.approx(d.mean(), abs=0.1 * width)
    # a wider level gives a wider interval around the same mean
    wide = st.paired_comparison(runs, "E_tau", "td1", "hinf", "h2", confidence=0.999)
    assert wide.interval[1] - wide.interval[0] == pytest.approx(width * stats.norm.ppf(0.9995)
                                                                / stats.norm.ppf(0.975), rel=0.15)
    assert wide.interval[0] <= c.interval[0] <= c.mean_log_ratio <= c.interval[1] <= wide.interval[1]


def test_iid_scores_are_undecided():
    rng = np.random.default_rng(11)
    runs = [record(i, law, "none", float(rng.lognormal(0.0, 0.5))) for i in range(30) for law in ("hinf", "mu")]
    c = st.paired_comparison(runs, "E_tau", "none", "hinf", "mu")
    assert c.verdict == st.UNDECIDED
    assert c.interval[0] < 0.0 < c.interval[1]


def test_only_samples_where_both_runs_are_scored_are_paired():
    runs = [record(i, "hinf", "none", None if i in (1, 4) else 1.0) for i in range(8)]
    runs += [record(i, "h2", "none", None if i in (4, 6) else 2.0) for i in range(8)]
    c = st.paired_comparison(runs, "E_tau", "none", "hinf", "h2")
    assert c.n == 5 and c.samples == (0, 2, 3, 5, 7)
    assert c.mean_log_ratio == pytest.approx(math.log(2.0))
    one = st.paired_comparison(runs[:1] + runs[8:9], "E_tau", "none", "hinf", "h2")
    assert one.n == 1 and one.verdict == st.TOO_FEW
    assert st.paired_comparison([], "E_tau", "none", "hinf", "h2").verdict == st.TOO_FEW


# -- claims -----------------------------------------------------------------------------------------------------
def test_the_claims_are_the_seeds():
    by_id = {c.id: c for c in st.CLAIMS}
    expanded = {i: {(a, b, d) for d in c.disturbances for a, b in c.comparisons} for i, c in by_id.items()}
    assert by_id["C1"].metric == "E_tau"
    assert expanded["C1"] == {("hinf", other, d) for other in ("h2", "h2hinf", "mu") for d in PROFILES}
    assert expanded["C2"] == {("h2hinf", other, "none") for other in ("h2", "hinf", "mu")}
    assert expanded["C3"] == ({("mu", other, d) for other in ("h2", "hinf", "h2hinf") for d in ("td1", "td2")}
                              | {("hinf", "h2", d) for d in ("td1", "td2")})
    assert expanded["C4"] == {(other, "h2", d) for other in ("hinf", "h2hinf", "mu") for d in ("td1", "td2")}
    for claim in ("C2", "C3", "C4"):
        assert by_id[claim].metric in ("L2_sq_deg", "L2_deg")
    assert all(law in ROBUST for c in st.CLAIMS for pair in c.comparisons for law in pair)


def test_claim_1_survives_and_claim_4_fails_on_runs_made_so():
    rng = np.random.default_rng(5)
    e_level = {"hinf": 1.0, "mu": 1.6, "h2hinf": 2.0, "h2": 2.5}   # H∞ clearly least torque
    l2_level = {"h2": 1.0, "hinf": 4.0, "h2hinf": 5.0, "mu": 6.0}  # H2 clearly best, not worst
    runs = [record(i, law, d, e_level[law] * math.exp(rng.normal(0, 0.05)),
                   l2_level[law] * math.exp(rng.normal(0, 0.05)))
            for i in range(12) for law in ROBUST for d in PROFILES]
    results = {r.claim.id: r for r in st.evaluate_claims(runs)}
    c1, c4 = results["C1"], results["C4"]
    assert c1.verdict == st.SURVIVES and c1.m == 9 and c1.confidence == pytest.approx(1 - 0.05 / 9)
    assert all(c.verdict == st.HOLDS for c in c1.comparisons) and c1.share_all == 1.0 and c1.n_samples == 12
    assert c4.verdict == st.FAILS and c4.m == 6 and c4.share_all == 0.0
    assert all(c.verdict == st.REVERSED for c in c4.comparisons)
    assert all(c.confidence == pytest.approx(1 - 0.05 / 6) for c in c4.comparisons)


def test_a_claim_whose_laws_are_absent_is_not_tested_and_a_partial_one_tests_what_is_there():
    runs = [record(i, law, d, 1.0 + i) for i in range(4) for law in ("ct", "hinf") for d in PROFILES]
    results = {r.claim.id: r for r in st.evaluate_claims(runs)}
    assert all(r.verdict == st.NOT_TESTED and r.m == 0 for r in results.values())
    runs = [record(i, law, "none", value * (1 + 0.01 * i))
            for i in range(6) for law, value in (("hinf", 1.0), ("h2", 2.0))]
    c1 = st.evaluate_claim(runs, st.CLAIMS[0])
    assert c1.m == 1 and c1.verdict == st.SURVIVES and c1.confidence == pytest.approx(0.95)
    assert len(c1.untested) == 8 and ("hinf", "mu", "td2") in c1.untested


def test_the_per_sample_share_of_the_whole_claim():
    claim = st.Claim("X", "a below b and c", "E_tau", ("none",), (("a", "b"), ("a", "c")))
    n = 10
    runs = []
    for i in range(n):
        runs += [record(i, "a", "none", 1.0), record(i, "b", "none", 0.5 if i == 0 else 2.0),
                 record(i, "c", "none", 0.5 if i in (1, 2) else 3.0)]
    runs.append(record(n, "a", "none", 1.0))  # a sample without b and c: not counted
    result = st.evaluate_claim(runs, claim)
    assert result.n_samples == n and result.share_all == pytest.approx((n - 3) / n)
    assert result.m == 2


# -- sensitivity --------------------------------------------------------------------------------------------------
def test_a_monotone_feature_ranks_first_and_noise_is_small():
    n = 60
    rng = np.random.default_rng(2)
    driver = rng.uniform(0.0, 1.0, n)
    noise_feature = rng.uniform(0.0, 1.0, n)
    score = np.exp(2.0 * driver) + rng.normal(0.0, 0.01, n)
    runs = []
    for i in range(n):
        params = {"friction_coulomb": [0.05, float(driver[i]), 0.04], "payload_mass": float(noise_feature[i]),
                  "command_delay": 2, "noise_seed": int(rng.integers(0, 10**6))}
        runs.append(record(i, "mu", "td2", float(score[i]), float(-score[i] + 20.0), params=params))
    entries = st.sensitivity_ranking(runs)
    e_tau = [e for e in entries if e["metric"] == "E_tau"]
    l2 = [e for e in entries if e["metric"] == "L2_sq_deg"]
    assert {e["feature"] for e in e_tau} == {"friction_coulomb[1]", "payload_mass"}  # constants and the seed dropped
    first = e_tau[0]
    assert first["feature"] == "friction_coulomb[1]" and first["rank"] == 1 and first["rho"] > 0.95
    expected = stats.spearmanr(driver, score)
    assert first["rho"] == pytest.approx(expected.statistic) and first["p_value"] == pytest.approx(expected.pvalue)
    assert first["rho_sq"] == pytest.approx(expected.statistic ** 2) and first["n"] == n
    assert l2[0]["feature"] == "friction_coulomb[1]" and l2[0]["rho"] < -0.95
    noise = next(e for e in e_tau if e["feature"] == "payload_mass")
    assert abs(noise["rho"]) < 2.0 / math.sqrt(n)
    assert st.noise_threshold(n) == pytest.approx(2.0 / math.sqrt(n))


def test_sensitivity_skips_faulted_runs_and_too_few_samples():
    runs = [record(i, "h2", "none", None if i % 3 == 0 else 1.0 + i, params={"payload_mass": 0.1 * i})
            for i in range(9)]
    (entry, ) = [e for e in st.sensitivity_ranking(runs) if e["metric"] == "E_tau"]
    assert entry["n"] == 6 and entry["rho"] == pytest.approx(1.0)
    assert st.sensitivity_ranking(runs[:2]) == []
    assert st.sensitivity_ranking([]) == []
