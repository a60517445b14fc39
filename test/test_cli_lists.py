"""Every command's lists as ``a,b`` and as ``a b`` (INTERFACES.md), checked against what exists."""
from __future__ import annotations

import argparse

import pytest

from uarm_control.cli import calibrate, design, pd_demo, score, study, sweep

#: every command's parser
PARSERS = {"study": study.build_parser, "sweep": sweep.build_parser, "calibrate": calibrate.build_parser,
           "design": design.build_parser, "score": score.build_parser, "pd_demo": pd_demo.build_parser}
#: (command, what else it needs, the option (None: positional), its dest, as a,b, as a b, the value)
CASES = [
    ("sweep", [], "--laws", "laws", ["ct,mu"], ["ct", "mu"], ("ct", "mu")),
    ("sweep", [], "--disturbances", "disturbances", ["none,td2"], ["none", "td2"], ("none", "td2")),
    ("study", [], "--laws", "laws", ["h2,hinf", "mu"], ["h2", "hinf", "mu"], ("h2", "hinf", "mu")),
    ("study", [], "--disturbances", "disturbances", ["td1,td2"], ["td1", "td2"], ("td1", "td2")),
    ("design", ["--json", "d.json"], "--methods", "methods", ["h2,mu"], ["h2", "mu"], ("h2", "mu")),
    ("design", ["--json", "d.json"], "--phases", "phases", ["1,2"], ["1", "2"], (1, 2)),
    ("calibrate", ["--output", "r.yaml"], "--bags", "bags", ["b/ct_none,b/ct_td1"], ["b/ct_none", "b/ct_td1"],
     ("b/ct_none", "b/ct_td1")),
    ("calibrate", ["--tables", "seed000", "--output", "r.yaml"], "--bounds", "bounds",
     ["friction_coulomb[0,2]=0:1,encoder_noise=1e-5:1e-3"], ["friction_coulomb[0,2]=0:1", "encoder_noise=1e-5:1e-3"],
     ("friction_coulomb[0,2]=0:1", "encoder_noise=1e-5:1e-3")),
    ("score", [], None, "bags", ["b/ct_none,b/mu_td2"], ["b/ct_none", "b/mu_td2"], ("b/ct_none", "b/mu_td2")),
]
#: lists whose entries are joined again rather than kept apart (their own test below)
JOINED = {("calibrate", "fit")}


@pytest.mark.parametrize("command, before, flag, dest, commas, spaces, want", CASES,
                         ids=[f"{c[0]}-{c[3]}" for c in CASES])
def test_a_list_is_the_same_given_with_commas_or_spaces(command, before, flag, dest, commas, spaces, want):
    parse = PARSERS[command]().parse_args
    given = [] if flag is None else [flag]
    assert getattr(parse([*before, *given, *commas]), dest) == want
    assert getattr(parse([*before, *given, *spaces]), dest) == want


def test_every_list_option_of_every_command_is_checked_above():
    """Any option of any command taking several values (``nargs``) is one of CASES (or JOINED):
    a list option added without a case here fails."""
    lists = {(name, action.dest) for name, build in PARSERS.items() for action in build()._actions
             if action.nargs in ("+", "*", argparse.REMAINDER) or (isinstance(action.nargs, int) and action.nargs > 1)}
    assert lists == {(c[0], c[3]) for c in CASES} | JOINED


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


def test_calibrates_lists_without_a_default_are_absent_unless_given():
    args = calibrate.build_parser().parse_args(["--tables", "seed000", "--output", "r.yaml"])
    assert args.bags is None and args.bounds == ()


def test_calibrates_fit_keeps_joint_lists_whole_by_either_spelling():
    parse = calibrate.build_parser().parse_args
    one = parse(["--tables", "seed000", "--output", "r.yaml", "--fit", "friction_coulomb[0,2],encoder_noise"]).fit
    two = parse(["--tables", "seed000", "--output", "r.yaml", "--fit", "friction_coulomb[0,2]", "encoder_noise"]).fit
    assert ",".join(one) == ",".join(two) == "friction_coulomb[0,2],encoder_noise"
