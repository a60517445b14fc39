"""``score`` on synthetic bags whose E_τ and L2 are known in closed form; its errors and outputs."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from bag_factory import clock, float_array, joint_state, phase, write_bag

from uarm_control.cli.score import main as score_main
from uarm_control.scoring import (
    L2_UNIT_NOTE,
    BagError,
    format_tables,
    load_run,
    rms_error_deg,
    score_bags,
    score_run,
    total_torque,
)
from uarm_control.scoring.bagdata import experiment_window, receive_to_plant_time
from uarm_control.scoring.plots import phase_changes

#: Module-scoped fixtures: every test of this file on one pytest-xdist worker.
pytestmark = pytest.mark.xdist_group("scoring")

NAMES = ["joint1", "joint2", "joint3"]
H_NS = 1_000_000  # 1 kHz
N = 5000  # samples k = 0..N: T_f = 5 s
K = 500  # phase 1: k = 1..K (joint 2 referenced)
M = 100  # no reference for the last M samples
P = N - M - K  # phase 2: k = K+1..N-M (joints 1 and 3 referenced)
A, C = 0.7, 0.03  # torque amplitudes (N·m, N·m/s²)
EA, EB, EC = 0.02, 0.01, 0.004  # error slopes / amplitudes (rad/s, rad, rad)


def closed_form(last: int = N) -> tuple[float, float, float]:
    """E_τ, L2 (°) and T_f of :func:`synthetic_entries` over samples 1..``last``, summed in closed
    form (``last = N - M``: the experiment window, up to phase 3)."""
    h, x = H_NS * 1e-9, math.pi / N
    # Σ_{k=1..L} sin(kx) = sin(Lx/2) sin((L+1)x/2) / sin(x/2) (= cot(π/2N) for L = N);  Σ k² = L(L+1)(2L+1)/6
    sines = math.sin(last * x / 2) * math.sin((last + 1) * x / 2) / math.sin(x / 2)
    e_tau = h * (A * sines + C * h * h * last * (last + 1) * (2 * last + 1) / 6)
    # phase 1: e2 = EA·t_k; phase 2: e1 = EB sin(π m/P), Σ_{m=1..P} sin² = P/2, e3 = EC constant; then 0
    assert last >= N - M
    integral = EA ** 2 * h ** 3 * K * (K + 1) * (2 * K + 1) / 6 + h * EB ** 2 * P / 2 + h * P * EC ** 2
    return e_tau, math.degrees(math.sqrt(integral / (last * h))), last * h


def synthetic_entries(*, republish_every: int = 97) -> list[tuple[str, int, bytes]]:
    """A 5-s run at 1 kHz: torques and errors whose rectangle sums have closed forms.

    Sample 0 carries a huge torque and error, which the rule must not count (it belongs to the
    period before the recording). Every ``republish_every``-th state is recorded twice, as a
    waiting lockstep plant does. /clock and commands ride along and must be ignored.
    """
    entries: list[tuple[str, int, bytes]] = [("/uarm/controller/phase", 0, phase(1))]
    for k in range(N + 1):
        stamp = k * H_NS
        t = k * 1e-9 * H_NS
        q = [0.3 * math.sin(k / 37.0), 0.2 + 0.1 * math.cos(k / 53.0), -0.1 * math.sin(k / 71.0)]
        tau = [A * math.sin(math.pi * k / N), 0.0, -C * t * t] if k else [99.0, 99.0, 99.0]
        state = joint_state(stamp, NAMES, q, [0.0, 0.0, 0.0], tau)
        entries += [("/clock", stamp, clock(stamp)), ("/joint_states", stamp, state)]
        if k % republish_every == 0:
            entries.append(("/joint_states", stamp, state))
        if k == 0:
            entries.append(("/uarm/controller/reference", stamp, joint_state(stamp, ["joint2"], [q[1] + 10.0])))
        elif k <= K:
            entries.append(("/uarm/controller/reference", stamp, joint_state(stamp, ["joint2"], [q[1] + EA * t])))
        elif k <= N - M:
            m = k - K
            ref = [q[0] + EB * math.sin(math.pi * m / P), q[2] + EC]
            entries.append(("/uarm/controller/reference", stamp, joint_state(stamp, ["joint1", "joint3"], ref)))
        if k == K:
            entries.append(("/uarm/controller/phase", stamp, phase(2)))
        if k == N - M:
            entries.append(("/uarm/controller/phase", stamp, phase(3)))
        entries.append(("/effort_controller/commands", stamp, float_array([0.1, 0.0, 0.2])))
    return entries


LABELS = {"controller": "mu", "disturbance": "td1"}


@pytest.fixture(scope="module")
def synthetic_bags(tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("scoring")
    entries = synthetic_entries()
    return {storage: write_bag(base / f"mu_td1_{storage}", entries, storage=storage, custom_data=LABELS)
            for storage in ("sqlite3", "mcap")}


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_scores_match_closed_form(synthetic_bags, storage):
    e_tau, l2_deg, t_f = closed_form()
    run = load_run(synthetic_bags[storage], need_phase=True)
    score = score_run(run)
    assert run.stamps_ns.size == N + 1 and run.joint_names == NAMES
    assert score.E_tau == pytest.approx(e_tau, rel=1e-9)
    assert score.L2_deg == pytest.approx(l2_deg, rel=1e-9)
    assert score.T_f == pytest.approx(t_f, rel=1e-12)
    assert score.missing_periods == 0 and score.complete
    assert score.record() == {"bag": str(synthetic_bags[storage]), "controller": "mu", "disturbance": "td1",
                              "E_tau": score.E_tau, "L2_deg": score.L2_deg, "L2_sq_deg": score.L2_sq_deg,
                              "T_f": score.T_f, "complete": True}
    assert score.L2_sq_deg == pytest.approx(l2_deg ** 2, rel=1e-9)  # the mean square, deg²
    assert phase_changes(run) == [(K * 1e-3, 2), ((N - M) * 1e-3, 3)]


def test_zero_order_hold_torque_on_an_uneven_grid():
    """A constant torque over jittered periods integrates to |τ|·T_f exactly."""
    rng = np.random.default_rng(5)
    stamps = np.concatenate([[0], np.cumsum(rng.integers(500_000, 1_500_000, size=3000))])
    effort = np.tile([0.25, 0.0, -0.5], (stamps.size, 1))
    assert total_torque(stamps, effort) == pytest.approx(0.75 * stamps[-1] * 1e-9, rel=1e-12)


def test_l2_of_a_constant_error_is_that_error():
    stamps = np.arange(0, 2001) * H_NS
    position = np.zeros((stamps.size, 2))
    reference = np.full_like(position, np.nan)
    reference[:, 1] = math.radians(3.0)
    assert rms_error_deg(stamps, position, reference) == pytest.approx(3.0, rel=1e-12)


def test_receive_time_phase_changes_land_on_plant_time():
    arrivals = [(1000 + 10 * k, k * H_NS) for k in range(5)]  # receive time, plant stamp
    assert receive_to_plant_time([(995, 1), (1021, 2), (5000, 3)], arrivals) == [(0, 1), (2 * H_NS, 2),
                                                                                (4 * H_NS, 3)]


def _short_run(tmp_path: Path, name: str, *, drop: str | None = None, state=None,
               extra: list[tuple[str, int, bytes]] | None = None) -> Path:
    entries = [("/uarm/controller/phase", 0, phase(1))]
    for k in range(11):
        data = state(k) if state is not None else joint_state(k * H_NS, NAMES, [0.0, 0.1, 0.0], None, [0.1, 0, 0])
        entries.append(("/joint_states", k * H_NS, data))
        entries.append(("/uarm/controller/reference", k * H_NS, joint_state(k * H_NS, ["joint2"], [0.2])))
    entries += extra or []
    entries = [e for e in entries if e[0] != drop]
    return write_bag(tmp_path / name, entries, custom_data={"controller": "h2", "disturbance": "none"})


@pytest.mark.parametrize("topic", ["/joint_states", "/uarm/controller/reference"])
def test_missing_topic_is_named(tmp_path, topic, capsys):
    bag = _short_run(tmp_path, "missing", drop=topic)
    with pytest.raises(BagError, match=f"no messages on {topic}"):
        load_run(bag)
    assert score_main([str(bag)]) == 2
    assert topic in capsys.readouterr().err


def test_plot_needs_the_phase_topic(tmp_path, capsys):
    bag = _short_run(tmp_path, "nophase", drop="/uarm/controller/phase")
    assert score_bags([bag])[0].L2_deg == pytest.approx(math.degrees(0.1))  # scoring alone is fine
    assert score_main([str(bag), "--plot", str(tmp_path / "figs")]) == 2
    assert "/uarm/controller/phase" in capsys.readouterr().err
    assert not (tmp_path / "figs").exists()


def _truncated(k: int) -> bytes:
    return joint_state(k * H_NS, NAMES, [0.0] * 3, None, [0.0] * 3)[:30]


@pytest.mark.parametrize("state, message", [
    (_truncated, "malformed sensor_msgs/msg/JointState on /joint_states"),
    (lambda k: joint_state(k * H_NS, NAMES, [0.0] * 3, None, [0.0] * 2), "effort at stamp 0 ns has 2 entries"),
    (lambda k: joint_state(k * H_NS, NAMES, [0.0] * 3, None, [0.0, math.nan, 0.0]), "non-finite"),
])
def test_malformed_joint_states_are_errors(tmp_path, state, message):
    bag = _short_run(tmp_path, "bad", state=state)
    with pytest.raises(BagError, match=message):
        load_run(bag)


def test_a_cdr_encapsulation_other_than_plain_cdr_is_named(tmp_path):
    """Parameter-list CDR (00 03), which neither our reader nor rosbags' deserializer reads."""
    def marked(k: int) -> bytes:
        data = joint_state(k * H_NS, NAMES, [0.0] * 3, None, [0.1, 0, 0])
        return data[:1] + b"\x03" + data[2:] if k == 4 else data
    with pytest.raises(BagError, match="malformed sensor_msgs/msg/JointState on /joint_states at bag time "
                                       "4000000 ns: CDR encapsulation 0003 is not plain CDR"):
        load_run(_short_run(tmp_path, "pl_cdr", state=marked))


def test_a_topic_recorded_with_another_type_is_named(tmp_path):
    from uarm_control.recording.topics import CONTRACT_TOPICS, TopicSpec
    topics = [TopicSpec(t.name, "std_msgs/msg/Float64MultiArray") if t.name == "/uarm/controller/reference" else t
              for t in CONTRACT_TOPICS]
    entries = [("/joint_states", k * H_NS, joint_state(k * H_NS, NAMES, [0.0] * 3, None, [0.0] * 3)) for k in range(3)]
    entries += [("/uarm/controller/reference", k * H_NS, float_array([0.2])) for k in range(3)]
    bag = write_bag(tmp_path / "typed", entries, topics=topics)
    with pytest.raises(BagError, match="/uarm/controller/reference is recorded as std_msgs/msg/Float64MultiArray, "
                                       "the contract's type is sensor_msgs/msg/JointState"):
        load_run(bag)


def test_two_runs_in_one_bag_are_an_error(tmp_path):
    reset = [("/joint_states", 3 * H_NS, joint_state(3 * H_NS, NAMES, [0.5, 0.0, 0.0], None, [0.0] * 3))]
    with pytest.raises(BagError, match="more than one run"):
        load_run(_short_run(tmp_path, "tworuns", extra=reset))


def test_reference_to_an_unknown_joint_is_an_error(tmp_path):
    extra = [("/uarm/controller/reference", 20 * H_NS, joint_state(20 * H_NS, ["elbow"], [0.0]))]
    extra.append(("/joint_states", 20 * H_NS, joint_state(20 * H_NS, NAMES, [0.0] * 3, None, [0.0] * 3)))
    with pytest.raises(BagError, match="'elbow'"):
        load_run(_short_run(tmp_path, "elbow", extra=extra))


def test_not_a_bag(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="not a readable rosbag2 bag"):
        load_run(tmp_path / "empty")


def test_cli_writes_table_json_csv_and_figures(synthetic_bags, tmp_path, capsys):
    other = _short_run(tmp_path, "h2_none")
    out = tmp_path / "out"
    out.mkdir()
    argv = [str(synthetic_bags["sqlite3"]), str(other), "--paper", "--json", str(out / "scores.json"),
            "--csv", str(out / "scores.csv"), "--plot", str(out / "figures")]
    assert score_main(argv) == 0
    printed = capsys.readouterr().out
    assert "Table 6. Performance indexes – without disturbance" in printed
    assert "Table 7. Performance indexes – disturbance τd1" in printed
    assert "| μ-synthesis |" in printed and "| 1.20 | 4.6 |" in printed and "| 1.78 | 4.9 |" in printed
    assert L2_UNIT_NOTE in printed
    records = json.loads((out / "scores.json").read_text())
    assert [set(r) for r in records] == [{"bag", "controller", "disturbance", "E_tau", "L2_deg", "L2_sq_deg", "T_f",
                                          "complete"}] * 2
    e_tau, l2_deg, t_f = closed_form(N - M)  # score crops to the experiment: first reference .. phase 3
    assert records[0]["E_tau"] == pytest.approx(e_tau, rel=1e-9) and records[0]["L2_deg"] == pytest.approx(l2_deg)
    rows = list(csv.DictReader((out / "scores.csv").open()))
    assert rows[1]["controller"] == "h2" and rows[1]["paper_E_tau"] == "1.78"
    assert float(rows[0]["T_f"]) == pytest.approx(t_f)
    figures = sorted(p.name for p in (out / "figures").iterdir())
    # per run, per controller (law_<law>.png, its runs overlaid like the seed's Figs. 4-7), the comparison
    assert figures == ["comparison.png", "h2_none.png", "law_h2.png", "law_mu.png", "mu_td1_sqlite3.png"]
    for name in figures:
        assert (out / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out.iterdir()) == ["figures", "scores.csv", "scores.json"]  # no temp files


def test_tables_without_paper_values_have_no_paper_columns(synthetic_bags):
    text = format_tables(score_bags([synthetic_bags["mcap"]]))
    assert "paper" not in text and "| μ-synthesis |" in text


def test_score_crops_a_recording_to_its_experiment_in_both_modes(tmp_path, capsys):
    """Idle samples before the first reference and after phase 3 are not scored, as the study
    scores runs; E_τ counts the experiment's periods only. The same for a lockstep bag (with
    /clock): a controller that holds after T_f (hold_after_done) went on past it (issue 19: T_f
    6.1 s and 7.0 s where the experiment is 5 s)."""
    entries = [("/uarm/controller/phase", 0, phase(0))]
    for k in range(31):
        stamp = k * H_NS
        entries.append(("/joint_states", stamp, joint_state(stamp, NAMES, [0.0, 0.1, 0.0], None, [1.0, 0, 0])))
        if 10 <= k <= 20:
            entries.append(("/uarm/controller/reference", stamp, joint_state(stamp, ["joint2"], [0.2])))
    entries += [("/uarm/controller/phase", 10 * H_NS, phase(1)), ("/uarm/controller/phase", 20 * H_NS, phase(3))]
    bag = write_bag(tmp_path / "realtime", entries, custom_data={"controller": "h2", "disturbance": "none"})
    out = tmp_path / "scores.json"
    assert score_main([str(bag), "--json", str(out)]) == 0
    record = json.loads(out.read_text())[0]
    assert record["T_f"] == pytest.approx(10 * H_NS * 1e-9)
    assert record["E_tau"] == pytest.approx(10 * H_NS * 1e-9 * 1.0)
    assert record["L2_deg"] == pytest.approx(math.degrees(0.1))
    lockstep = write_bag(tmp_path / "lockstep", entries + [("/clock", 0, clock(0))],
                         custom_data={"controller": "h2", "disturbance": "none"})
    assert score_main([str(lockstep), "--json", str(out)]) == 0
    assert json.loads(out.read_text())[0] == {**record, "bag": str(lockstep)}


@pytest.mark.parametrize("last_phase, complete", [(None, False), (3, True), (255, False)])
def test_a_run_that_did_not_finish_is_flagged_in_its_record_and_its_table(tmp_path, capsys, last_phase, complete):
    """issue 19: a faulted or cut-short run's bag was scored as an ordinary row. ``complete`` is
    false unless the run reached phase 3 and never faulted (and the recorder closed the bag)."""
    extra = [] if last_phase is None else [("/uarm/controller/phase", 10 * H_NS, phase(last_phase))]
    bag = _short_run(tmp_path, f"run_{last_phase}", extra=extra)
    out = tmp_path / "scores.json"
    assert score_main([str(bag), "--json", str(out)]) == 0
    captured = capsys.readouterr()
    assert json.loads(out.read_text())[0]["complete"] is complete
    assert ("| yes |" if complete else "| **no** |") in captured.out
    assert ("never reached phase 3" in captured.err) is not complete


def test_the_window_ends_at_the_reference_that_says_phase_3_whatever_the_phase_topic_says(tmp_path):
    """The references carry their phase (frame_id ``phase=<n>``, stamped with the state they answer):
    the window is exact even when the unstamped phase message was recorded a step early or late."""
    entries = []
    for k in range(31):
        stamp = k * H_NS
        entries.append(("/joint_states", stamp, joint_state(stamp, NAMES, [0.0, 0.1, 0.0], None, [1.0, 0, 0])))
        said = 1 if k < 20 else 3
        entries.append(("/uarm/controller/reference", stamp,
                        joint_state(stamp, ["joint2"], [0.2], frame_id=f"phase={said}")))
    entries += [("/uarm/controller/phase", 0, phase(1)), ("/uarm/controller/phase", 18 * H_NS, phase(3))]
    run = experiment_window(load_run(write_bag(tmp_path / "early_phase", entries)))
    assert run.stamps_ns[-1] == 20 * H_NS and run.run_finished and score_run(run).T_f == pytest.approx(0.020)


def test_cli_readings_print_the_contract_scores_beside_the_other_readings(synthetic_bags, capsys):
    """``score --readings`` (issue 20.3): its first E_τ and L2 columns are the contract's record, here
    the closed form over the experiment window; the JSON record keeps its fields."""
    assert score_main([str(synthetic_bags["sqlite3"]), "--readings"]) == 0
    printed = capsys.readouterr().out
    e_tau, l2_deg, _ = closed_form(N - M)
    row = next(line for line in printed.splitlines() if line.startswith("| μ-synthesis | td1 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[2]) == pytest.approx(e_tau, abs=5e-4)
    assert float(cells[7]) == pytest.approx(l2_deg, abs=5e-4)
    assert float(cells[8]) == pytest.approx(l2_deg ** 2, abs=5e-4)
    # 4 s into the 4.9-s window: the torque of samples 1..4000 only (the closed form's sum up to 4000)
    h, x = H_NS * 1e-9, math.pi / N
    sines = math.sin(4000 * x / 2) * math.sin(4001 * x / 2) / math.sin(x / 2)
    assert float(cells[5]) == pytest.approx(h * (A * sines + C * h * h * 4000 * 4001 * 8001 / 6), abs=5e-4)


def test_fixed_margins_place_the_axes_at_the_inches_given():
    """``figures.fixed_margins`` (the figures' layout instead of tight_layout): the grid's outer edges
    at the given inches from the figure's edges, the gaps between axes as given; margins that leave
    no room are refused."""
    from matplotlib.figure import Figure

    from uarm_control.figures import fixed_margins, text_width
    figure = Figure(figsize=(10.0, 6.0))
    axes = figure.subplots(2, 3)
    fixed_margins(figure, left=0.8, right=0.2, bottom=0.5, top=0.6, wspace=0.4, hspace=0.3)
    boxes = [[axis.get_position().transformed(figure.transFigure) for axis in row] for row in axes]
    dpi = figure.dpi
    assert boxes[0][0].x0 / dpi == pytest.approx(0.8) and 10.0 - boxes[0][2].x1 / dpi == pytest.approx(0.2)
    assert boxes[1][0].y0 / dpi == pytest.approx(0.5) and 6.0 - boxes[0][0].y1 / dpi == pytest.approx(0.6)
    assert (boxes[0][1].x0 - boxes[0][0].x1) / dpi == pytest.approx(0.4)
    assert (boxes[0][0].y0 - boxes[1][0].y1) / dpi == pytest.approx(0.3)
    with pytest.raises(ValueError, match="no room"):
        fixed_margins(figure, left=5.0, right=5.0, bottom=0.5, top=0.5)
    # the label estimate is an upper bound of what matplotlib draws for lowercase names
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    renderer = FigureCanvasAgg(figure).get_renderer()
    for name in ("friction_coulomb[1]", "actuator_time_constant", "q3 reference"):
        drawn = figure.text(0, 0, name, fontsize=6).get_window_extent(renderer).width / dpi
        assert drawn <= text_width([name], 6) <= 1.6 * drawn
