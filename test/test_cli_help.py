"""The commands agree (issue 8): every ``--help`` runs; one default rig, the calibrated one, stated in
the same words wherever ``--rig`` is taken; one name for parallelism, ``--jobs`` (0 = one per CPU
core), ``--workers`` kept as its old name on ``sweep`` and ``calibrate``."""
from __future__ import annotations

import os
import re

import pytest

from uarm_control.cli import calibrate, design, pd_demo, score, study, sweep
from uarm_control.cli.common import rig_default_words
from uarm_control.harness.config import DEFAULT_RIG, RIG_FILES, rig_plant_parameters

PARSERS = {"study": study.build_parser, "sweep": sweep.build_parser, "calibrate": calibrate.build_parser,
           "design": design.build_parser, "score": score.build_parser, "pd_demo": pd_demo.build_parser}
#: what each command needs to parse
REQUIRED = {"calibrate": ["--tables", "seed000", "--output", "r.yaml"], "design": ["--json", "d.json"],
            "score": ["bag"]}
#: the commands that take --rig and --jobs (and --workers, the old name of --jobs)
TAKE_RIG = {"study", "sweep", "calibrate"}
TAKE_JOBS = {"study", "sweep", "calibrate"}
OLD_WORKERS = {"sweep", "calibrate"}


def _help(name: str) -> str:
    """The --help text with argparse's line wrapping undone."""
    return re.sub(r"\s+", " ", PARSERS[name]().format_help())


def _parse(name: str, *argv: str):
    return PARSERS[name]().parse_args([*REQUIRED.get(name, []), *argv])


@pytest.mark.parametrize("name", PARSERS)
def test_every_help_runs_and_states_the_rig_and_jobs_where_they_apply(name, capsys):
    text = _help(name)
    assert text.startswith(f"usage: {name} ")
    assert (rig_default_words() in text) == (name in TAKE_RIG) == ("--rig RIG" in text)
    assert ("--jobs K" in text and "(default: 0 = one per CPU core)" in text) == (name in TAKE_JOBS)
    assert ("--workers K" in text and "--workers: old name of --jobs" in text) == (name in OLD_WORKERS)
    with pytest.raises(SystemExit) as exit_:  # as a user runs it
        PARSERS[name]().parse_args(["--help"])
    assert exit_.value.code == 0 and capsys.readouterr().out.startswith(f"usage: {name} ")


def test_the_default_rig_is_the_calibrated_one_in_the_same_words_everywhere():
    assert DEFAULT_RIG == "calibrated" and RIG_FILES[DEFAULT_RIG] == "plant_calibrated.yaml"
    assert rig_default_words() == ("default: calibrated, config/plant_calibrated.yaml: the rig fitted to seed 000 "
                                   "by calibrate")
    calibrated = rig_plant_parameters("calibrated")
    for name in TAKE_RIG:
        args = _parse(name)
        assert args.rig == DEFAULT_RIG and rig_plant_parameters(args.rig) == calibrated, name
        assert _parse(name, "--rig", "default").rig == "default"


@pytest.mark.parametrize("name", sorted(TAKE_JOBS))
def test_jobs_is_one_option_whose_default_is_zero_and_workers_its_old_name(name, capsys):
    assert _parse(name).jobs == 0 and _parse(name, "--jobs", "3").jobs == 3
    args = _parse(name, "--workers", "2") if name in OLD_WORKERS else None
    if args is not None:
        assert args.jobs == 2 and not hasattr(args, "workers")
    else:
        with pytest.raises(SystemExit):
            _parse(name, "--workers", "2")
    with pytest.raises(SystemExit) as exit_:
        _parse(name, "--jobs", "-1")
    assert exit_.value.code == 2 and "must be >= 0" in capsys.readouterr().err


class _Stop(ValueError):
    """Raised by a stand-in once it has seen what the command hands on (each main reports a ValueError)."""


def test_jobs_zero_is_one_per_core_in_every_command(monkeypatch, tmp_path):
    """What each main makes of --jobs: 0 is one per CPU core (sweep: the LocalCluster's own
    default, ``workers=None``; calibrate: FitOptions' 0; study: one per core, at most one per run)."""
    seen: dict[str, list] = {"sweep": [], "calibrate": [], "study": []}

    def stop(name, value):
        seen[name].append(value)
        raise _Stop("stop")

    monkeypatch.setattr(sweep, "run_sweep", lambda options, log: stop("sweep", options.workers))
    for argv in ([], ["--jobs", "3"], ["--workers", "2"]):
        assert sweep.main(["--output", str(tmp_path / "sweep"), *argv]) == 2
    assert seen["sweep"] == [None, 3, 2]

    class Options(calibrate.FitOptions):  # its defaults stay (the parser reads them)
        def __init__(self, **kwargs) -> None:
            stop("calibrate", kwargs["workers"])
    monkeypatch.setattr(calibrate, "FitOptions", Options)
    for argv in ([], ["--jobs", "3"], ["--workers", "2"]):
        assert calibrate.main(["--tables", "seed000", "--fit", "friction_coulomb",
                               "--output", str(tmp_path / "r.yaml"), *argv]) == 2
    assert seen["calibrate"] == [0, 3, 2]

    monkeypatch.setattr(study, "run_study", lambda options, *a, **k: stop("study", options.jobs))
    for i, argv in enumerate(([], ["--jobs", "1"], ["--laws", "ct,h2", "--disturbances", "none"])):
        with pytest.raises(SystemExit):
            study.main(["--output", str(tmp_path / f"study{i}"), "--no-progress", *argv])
    cores = os.cpu_count() or 1
    assert seen["study"] == [min(15, cores), 1, min(2, cores)]
