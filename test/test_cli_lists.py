"""Every command's lists as ``a,b`` and as ``a b`` (INTERFACES.md), checked against what exists."""
from __future__ import annotations

import pytest

from uarm_control.cli import calibrate, design, study, sweep

CASES = [
    (sweep.build_parser, [], "laws", ["ct,mu"], ["ct", "mu"], ("ct", "mu")),
    (sweep.build_parser, [], "disturbances", ["none,td2"], ["none", "td2"], ("none", "td2")),
    (study.build_parser, [], "laws", ["h2,hinf", "mu"], ["h2", "hinf", "mu"], ("h2", "hinf", "mu")),
    (study.build_parser, [], "disturbances", ["td1,td2"], ["td1", "td2"], ("td1", "td2")),
    (design.build_parser, ["--json", "d.json"], "methods", ["h2,mu"], ["h2", "mu"], ("h2", "mu")),
    (design.build_parser, ["--json", "d.json"], "phases", ["1,2"], ["1", "2"], (1, 2)),
]


@pytest.mark.parametrize("parser, before, name, commas, spaces, want", CASES,
                         ids=[f"{c[0].__module__.rsplit('.', 1)[-1]}-{c[2]}" for c in CASES])
def test_a_list_is_the_same_given_with_commas_or_spaces(parser, before, name, commas, spaces, want):
    flag = f"--{name}"
    assert getattr(parser().parse_args([*before, flag, *commas]), name) == want
    assert getattr(parser().parse_args([*before, flag, *spaces]), name) == want


def test_a_wrong_entry_is_refused_with_what_is_allowed(capsys):
    with pytest.raises(SystemExit) as exit_:
        sweep.build_parser().parse_args(["--laws", "ct,pid"])
    assert exit_.value.code == 2
    assert "'pid' is not one of ct, h2, hinf, h2hinf, mu (a list: a,b or a b)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        design.build_parser().parse_args(["--json", "d.json", "--phases", "1,x"])


def test_the_defaults_are_every_law_and_disturbance():
    args = sweep.build_parser().parse_args([])
    assert args.laws == ("ct", "h2", "hinf", "h2hinf", "mu") and args.disturbances == ("none", "td1", "td2")
    assert study.build_parser().parse_args([]).laws == args.laws


def test_calibrates_fit_keeps_joint_lists_whole_by_either_spelling():
    parse = calibrate.build_parser().parse_args
    one = parse(["--tables", "seed000", "--output", "r.yaml", "--fit", "friction_coulomb[0,2],encoder_noise"]).fit
    two = parse(["--tables", "seed000", "--output", "r.yaml", "--fit", "friction_coulomb[0,2]", "encoder_noise"]).fit
    assert ",".join(one) == ",".join(two) == "friction_coulomb[0,2],encoder_noise"
