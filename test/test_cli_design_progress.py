"""``design`` says what it is doing (issue 8): on stderr, one line per phase × method as each ends and
one per D-K iteration of μ as it ends, in order; ``-q`` silences them; the design file is the same."""
from __future__ import annotations

import io
import json
import re
import sys

import pytest

from uarm_control.cli import design
from uarm_control.synthesis.options import DesignOptions
from uarm_control.synthesis.pipeline import DesignProgress, design_all

#: the module fixture's two designs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("design_progress")
#: a cheap subset of the design (about 2 s): a plain method and the iterative one, phase 1 and 2
ARGV = ["--methods", "h2,mu", "--phases", "1,2", "--no-lmi"]
DONE = re.compile(r"design: phase (\d) (\w+) done (\d+\.\d) s$")
ITERATION = re.compile(r"design: phase (\d) (\w+) D-K iteration (\d+) \((continuous|direct)\): mu peak (\S+) at "
                       r"\S+ rad/s, (accepted|rejected), \d+\.\d s$")


def _without_timings(value):
    """The design file without its wall-clock seconds (the one thing two runs may differ in)."""
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items() if k not in ("seconds", "timing_s", "timings_s")}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """``design ARGV`` with its progress and with ``--quiet``: (stdout, stderr, design file) of each
    (captured here: capsys is per test)."""
    folder = tmp_path_factory.mktemp("design_progress")
    capture = pytest.MonkeyPatch()
    out = {}
    for name, extra in (("loud", []), ("quiet", ["--quiet"])):
        stdout, stderr = io.StringIO(), io.StringIO()
        capture.setattr(sys, "stdout", stdout)
        capture.setattr(sys, "stderr", stderr)
        path = folder / f"{name}.json"
        try:
            assert design.main(["--json", str(path), *ARGV, *extra]) == 0
        finally:
            capture.undo()
        out[name] = stdout.getvalue(), stderr.getvalue(), json.loads(path.read_text())
    return out


def test_the_progress_lines_come_in_order_one_per_method_and_iteration(runs):
    _, err, data = runs["loud"]
    lines = err.splitlines()
    assert lines and all(DONE.match(line) or ITERATION.match(line) for line in lines), err
    done = [DONE.match(line).groups()[:2] for line in lines if DONE.match(line)]
    assert done == [("1", "h2"), ("1", "mu"), ("2", "h2"), ("2", "mu")]  # as each ends, in the design's order
    for phase in ("1", "2"):
        mu = data["phases"][phase]["methods"]["mu"]
        shown = [m.groups() for m in map(ITERATION.match, lines) if m and m.group(1) == phase]
        continuous = [(int(i), float(peak), state == "accepted") for _, _, i, route, peak, state in shown
                      if route == "continuous"]
        # the D-K iterations of the design file, each shown as it ended
        assert continuous == [(it["index"], round(it["mu_peak"], 4), it["accepted"])
                              for it in mu["details"]["iterations"]]
        direct = [float(peak) for *_, route, peak, state in shown if route == "direct" and state == "accepted"]
        # the direct route's iterations too, where it ran (phase 2's controller is direct-discrete)
        assert direct == [round(p, 4) for p in mu["digital"].get("direct", {}).get("mu_peaks", [])]
        assert bool(direct) == (phase == "2")
        # every iteration line of a phase's mu comes after its h2 line and before its mu line
        where = {line: k for k, line in enumerate(lines)}
        first = min(where[line] for line in lines if ITERATION.match(line) and ITERATION.match(line).group(1) == phase)
        last = max(where[line] for line in lines if ITERATION.match(line) and ITERATION.match(line).group(1) == phase)
        assert where[next(line for line in lines if line.startswith(f"design: phase {phase} h2 done"))] < first
        assert last < where[next(line for line in lines if line.startswith(f"design: phase {phase} mu done"))]


def test_quiet_silences_the_progress_and_the_design_file_is_the_same(runs):
    out, err, quiet = runs["quiet"]
    assert out == "" and err == ""
    assert runs["loud"][0].count("\n") == 5  # stdout as before: one line per controller, then "wrote"
    assert _without_timings(runs["loud"][2]) == _without_timings(quiet)


def test_the_synthesis_reports_through_its_callback_and_designs_the_same():
    """The ROS-free core takes a callback (it prints nothing): the same controllers with or without it."""
    opts = DesignOptions(lmi_crosscheck=False)
    steps: list[DesignProgress] = []
    with_callback = design_all(opts, phases=(1,), methods=("mu",), on_progress=steps.append)
    without = design_all(opts, phases=(1,), methods=("mu",))
    assert steps[-1].iteration is None and steps[-1].method == "mu" and steps[-1].seconds > 0
    iterations = [s.iteration for s in steps if s.route == "continuous"]
    assert iterations == with_callback[1].methods["mu"].details.dk.iterations
    assert all(a.seconds <= b.seconds for a, b in zip(steps, steps[1:]))
    a, b = with_callback[1].methods["mu"], without[1].methods["mu"]
    assert (a.Kd.A == b.Kd.A).all() and (a.Kd.D == b.Kd.D).all() and a.gamma == b.gamma
