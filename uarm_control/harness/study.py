"""Seed 000's comparative study: design, run every law × disturbance through the nodes, record,
score, and write ``results.json``, ``report.md`` and the figures.

Each run is a :class:`StudyRun` (picklable), run by :func:`run_one` in this process or in a
worker process with a ROS domain of its own; :func:`run_study` does the whole study. The
``study`` command (``cli/study.py``) parses the options and prints.
"""
from __future__ import annotations

import json
import math
import multiprocessing
import shutil
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path
from typing import Any

from ..atomic import atomic_write_text
from ..contract import (
    APA_LAWS,
    COMPUTED_TORQUE,
    NO_DISTURBANCE,
    SEED000_DISTURBANCE_PROFILES,
    Phase,
)
from ..interrupts import ignore_interrupts
from ..recording.memory import MemoryBag
from ..scoring import BagError, format_tables, load_run, score_run
from ..scoring.bagdata import experiment_window
from ..scoring.metrics import RunScore
from ..scoring.paper_figures import plot_law_bags
from ..scoring.plots import plot_comparison, plot_run
from ..seed000 import SETPOINT_TOLERANCE_DEG, at_setpoints, final_error_deg
from ..synthesis.design_file import design_to_dict, write_design_file
from ..synthesis.pipeline import DesignOptions, design_all
from ..synthesis.report.table5 import table5
from .config import experiment_parameters
from .domain import private_domain
from .inprocess import RunSpec, recorder_factory, run_experiment
from .machine import machine
from .processes import run_in_processes

__all__ = ["MARKER", "STARTED_MARKER", "StudyOptions", "StudyRun", "StudyResult", "prepare_output", "run_design",
           "run_one", "run_all", "run_study", "setpoint_text"]

#: The file a finished study writes (its results), which also marks a folder as a study's output.
MARKER = "results.json"
#: Written first, before any other output: a study that failed or was killed midway leaves a
#: folder that the next study recognises as a study's and replaces.
STARTED_MARKER = ".uarm_study"


@dataclass(frozen=True)
class StudyOptions:
    """What to run and how (the ``study`` command's options)."""

    output: Path = Path("results")
    overwrite: bool = False
    design_file: str | None = None
    laws: tuple[str, ...] = APA_LAWS
    disturbances: tuple[str, ...] = SEED000_DISTURBANCE_PROFILES
    storage: str = "sqlite3"
    realtime: bool = False
    config: Path | None = None
    figures: bool = True
    jobs: int = 1
    command: str = "study"
    rig: str = "default"
    """The plant: ``default``, ``ideal``, ``calibrated`` or a params file (harness.config.rig_plant_parameters)."""


@dataclass(frozen=True)
class StudyRun:
    """One law × disturbance of the study (picklable: it may run in a worker process)."""

    law: str
    disturbance: str
    design_file: str
    bag: str
    storage: str
    realtime: bool
    config: str | None
    figures: bool
    rig: str = "default"

    @property
    def label(self) -> str:
        return f"{self.law}/{self.disturbance}"


@dataclass
class StudyResult:
    """What a study wrote and measured."""

    runs: list[dict[str, Any]]
    scores: list[RunScore]
    table5_text: str
    tables_text: str
    summary: str
    figures: list[Path] = field(default_factory=list)
    setpoints_text: str = ""

    @property
    def incomplete(self) -> list[dict[str, Any]]:
        """The run records that did not complete (faulted, failed, cut short)."""
        return [r for r in self.runs if not r["complete"]]


#: What a study writes into its output folder (and so what replacing one deletes).
STUDY_OUTPUTS = (MARKER, STARTED_MARKER, "report.md", "design.json", "bags", "figures")


def prepare_output(path: Path, overwrite: bool) -> Path:
    """Create the output folder and mark it as a study's (:data:`STARTED_MARKER`) before anything
    else is written. A previous study's output (it holds either marker, finished or not) is
    replaced; with ``overwrite`` the study's own files and folders (:data:`STUDY_OUTPUTS`) in any
    folder are replaced and everything else in it is kept; anything else is refused
    (``FileExistsError``). ``OSError`` when the folder cannot be made or written."""
    if path.exists() and not path.is_dir():
        raise FileExistsError(f"{path} exists and is not a folder; choose another --output")
    if path.exists() and any(path.iterdir()):
        if not (overwrite or (path / MARKER).exists() or (path / STARTED_MARKER).exists()):
            raise FileExistsError(f"{path} exists and is not a previous study's output "
                                  f"(no {MARKER}); choose another --output or pass --overwrite")
        for name in STUDY_OUTPUTS:
            target = path / name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            elif target.exists() or target.is_symlink():
                target.unlink()
    (path / "bags").mkdir(parents=True, exist_ok=True)
    atomic_write_text(path / STARTED_MARKER, "a uarm_control study writes here; the next study replaces it\n")
    return path


def run_design(out: Path, design_file: str | None, log: Callable[[str], None]) -> tuple[Path, float]:
    """The design file to use (synthesized now unless given) and the time it took (s)."""
    if design_file:
        src = Path(design_file)
        if not src.is_file():
            raise FileNotFoundError(f"design file {src} does not exist")
        return src, 0.0
    t0 = time.perf_counter()
    opts = DesignOptions()
    designs = design_all(opts, log=lambda msg: None)
    path = out / "design.json"
    write_design_file(path, design_to_dict(designs, opts, total_seconds=time.perf_counter() - t0))
    elapsed = time.perf_counter() - t0
    log(f"design: all phases and methods in {elapsed:.1f} s -> {path}")
    return path, elapsed


def _run_lockstep(run: StudyRun, bag: Path, domain: int,
                  progress: Callable[[float], None] | None) -> tuple[dict, MemoryBag | None]:
    """The run's record fields, and its bag's messages as kept in memory (scored from them: the bag's
    own content, without reading the bag back)."""
    config = Path(run.config) if run.config else None
    spec = RunSpec(experiment_parameters(run.law, run.disturbance, run.design_file, config, rig=run.rig))
    recorder = recorder_factory(bag, storage=run.storage, controller=run.law, disturbance=run.disturbance,
                                design_file="" if run.law == COMPUTED_TORQUE else run.design_file,
                                keep_in_memory=True)
    outcome = run_experiment(spec, domain_id=domain, extra_nodes=[recorder], on_progress=progress, quiet=True,
                             raise_on_fault=False)
    memory = recorder.node.close().memory if recorder.node is not None else None
    return ({"mode": "lockstep, in process", "plant_time_s": outcome.plant_time, "steps": outcome.steps,
             "final_positions_deg": [round(math.degrees(x), 4) for x in outcome.final_positions],
             "fault_reason": outcome.fault_reason if outcome.final_phase == Phase.FAULT else ""}, memory)


def _targets_deg(run: StudyRun) -> list[float]:
    """``targets_deg`` of the controller the run used (its config folder's, else the default)."""
    parameters = experiment_parameters(run.law, run.disturbance, run.design_file,
                                       Path(run.config) if run.config else None, rig=run.rig)
    return [float(t) for t in parameters.complete()[1]["targets_deg"]]


def run_one(run: StudyRun, domain: int | None = None,
            progress: Callable[[float], None] | None = None) -> tuple[dict[str, Any], RunScore | None]:
    """Run, record, score and plot one experiment; returns ``(run record, RunScore or None)``.

    Never raises for what the run did: a run that faulted, failed or left an unscorable bag gives
    a record with ``complete`` false and ``fault_reason`` saying why (its bag, if any, is kept and
    says so too: ``custom_data`` ``run_state``). Without ``domain`` the run claims a free ROS
    domain of its own (parallel workers).
    """
    if domain is None:
        with private_domain() as claimed:
            return run_one(run, claimed, progress)
    bag = Path(run.bag)
    t0 = time.perf_counter()
    record: dict[str, Any] = {"law": run.law, "disturbance": run.disturbance, "bag": str(bag)}
    recorded: Path | MemoryBag = bag
    try:
        if run.realtime:
            outcome = run_in_processes(run.law, run.disturbance, run.design_file, bag, domain_id=domain,
                                       storage=run.storage, config=Path(run.config) if run.config else None,
                                       on_progress=progress, rig=run.rig)
            outcome["fault_reason"] = ""
        else:
            outcome, memory = _run_lockstep(run, bag, domain, progress)
            recorded = memory if memory is not None else bag
    except (RuntimeError, OSError, ValueError) as error:
        outcome = {"plant_time_s": None, "fault_reason": f"{type(error).__name__}: {error}"}
    record.update({"wall_time_s": round(time.perf_counter() - t0, 3), **outcome})
    t1 = time.perf_counter()
    score: RunScore | None = None
    try:
        # scored over the experiment (first reference .. phase 3): the whole bag for a lockstep
        # run, without the idle time around a realtime one
        data = experiment_window(load_run(recorded, need_phase=True))
        score = score_run(data)
        # the seed's text as a check, read as calibrate and sweep read it: the last measured state
        # against the targets of the run's own controller parameters
        targets = _targets_deg(run)
        record["final_error_deg"] = [round(e, 4) for e in final_error_deg(targets, data.position[-1])]
    except BagError as error:
        record["fault_reason"] = record["fault_reason"] or f"unscorable bag: {error}"
    record["scoring_time_s"] = round(time.perf_counter() - t1, 3)
    record["complete"] = bool(score is not None and score.complete and not record["fault_reason"])
    if score is not None and run.figures:
        figure = bag.parent.parent / "figures" / f"{run.law}_{run.disturbance}.png"
        figure.parent.mkdir(exist_ok=True)
        plot_run(data, figure, score)
        record["figure"] = str(figure)
    return record, score


def run_all(options: StudyOptions, design: Callable[[], Path],
            on_progress: Callable[[str, float], None] | None = None,
            on_done: Callable[[dict[str, Any]], None] | None = None,
            ) -> tuple[list[dict[str, Any]], list[RunScore], list[Path]]:
    """Run every law × disturbance, ``options.jobs`` at a time; returns the run records (in (law,
    disturbance) order), the scores of those that could be scored and, with figures, each law's
    figure (the seed's Figs. 4–7), drawn as soon as that law's runs are done, beside the runs still
    going. A run that fails is reported through ``on_done`` as it finishes, like any other, and the
    others go on.

    ``design()`` returns the design file; with parallel jobs the ``ct`` runs, which need none,
    start while it is being computed. ``on_progress(label, fraction)`` reports the progress of a
    run in this process (plant time over the experiment's ``final_time``), ``on_done(record)``
    each finished run.
    """
    combos = list(product(options.laws, options.disturbances))
    final_time = float(experiment_parameters(COMPUTED_TORQUE, NO_DISTURBANCE, "", options.config)
                       .complete()[1]["final_time"])
    results: dict[int, tuple[dict[str, Any], RunScore | None]] = {}

    def study_run(index: int, design_file: Path | str) -> StudyRun:
        law, disturbance = combos[index]
        return StudyRun(law, disturbance, str(design_file), str(options.output / "bags" / f"{law}_{disturbance}"),
                        options.storage, options.realtime, str(options.config) if options.config else None,
                        options.figures, options.rig)

    left = {law: sum(1 for c in combos if c[0] == law) for law in options.laws}
    figure_jobs: list[tuple[str, Any]] = []  # per law: its figures' paths, or a future of them

    def done(index: int, result: tuple[dict[str, Any], RunScore | None],
             submit: Callable[..., Any] | None = None) -> None:
        results[index] = result
        if on_done is not None:
            on_done(result[0])
        law = combos[index][0]
        left[law] -= 1
        plotted = [r["bag"] for i, (r, _) in sorted(results.items()) if combos[i][0] == law and "figure" in r]
        if options.figures and left[law] == 0 and plotted:
            args = (plotted, options.output / "figures")
            figure_jobs.append((law, submit(plot_law_bags, *args) if submit else plot_law_bags(*args)))

    if options.jobs <= 1:
        design_file = design()
        with private_domain() as domain:
            for index in range(len(combos)):
                run = study_run(index, design_file)
                report = None if on_progress is None else (
                    lambda t, label=run.label: on_progress(label, t / final_time))
                done(index, run_one(run, domain, report))
    else:
        with ProcessPoolExecutor(max_workers=options.jobs, mp_context=multiprocessing.get_context("spawn"),
                                 initializer=ignore_interrupts) as pool:
            try:
                futures = {pool.submit(run_one, study_run(i, "")): i
                           for i, (law, _) in enumerate(combos) if law == COMPUTED_TORQUE}
                design_file = design()  # meanwhile the ct runs go on in the workers
                futures.update({pool.submit(run_one, study_run(i, design_file)): i
                                for i, (law, _) in enumerate(combos) if law != COMPUTED_TORQUE})
                for future in as_completed(futures):  # each reported as it finishes
                    index = futures[future]
                    try:
                        result = future.result()
                    except Exception as error:  # a worker that died: the run's record says so
                        law, disturbance = combos[index]
                        result = ({"law": law, "disturbance": disturbance,
                                   "bag": str(options.output / "bags" / f"{law}_{disturbance}"),
                                   "plant_time_s": None, "complete": False,
                                   "fault_reason": f"{type(error).__name__}: {error}"}, None)
                    done(index, result, pool.submit)
                figure_jobs[:] = [(law, job.result()) for law, job in figure_jobs]
            except KeyboardInterrupt:  # the workers ignore it and finish their run; nothing new starts
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    ordered = [results[i] for i in range(len(combos))]
    law_figures = [f for _, paths in sorted(figure_jobs, key=lambda job: options.laws.index(job[0])) for f in paths]
    return [r for r, _ in ordered], [s for _, s in ordered if s is not None], law_figures


def setpoint_text(runs: list[dict[str, Any]]) -> str:
    """The seed's text as a check: each run's final error (target − last measured position, °) and whether it
    is at its set-points (:func:`~uarm_control.seed000.at_setpoints`); runs without final
    positions (faulted, realtime) are listed as such."""
    tolerance = ", ".join(f"{t:g}° on joint {j + 1}" for j, t in enumerate(SETPOINT_TOLERANCE_DEG))
    lines = ["Set-points (the seed: every run ends at them; within " + tolerance + ")", "",
             "| run | final error joints 1 / 2 / 3 (°) | at the set-points |", "|---|---|---|"]
    at = 0
    for run in runs:
        error = run.get("final_error_deg") if run.get("complete") else None
        if error is None:
            lines.append(f"| {run['law']}/{run['disturbance']} | – | not measured |")
            continue
        ok = at_setpoints(error)
        at += ok
        lines.append(f"| {run['law']}/{run['disturbance']} | " + " / ".join(f"{e:+.2f}" for e in error)
                     + f" | {'yes' if ok else 'no'} |")
    lines += ["", f"{at} of {len(runs)} runs at their set-points."]
    return "\n".join(lines)


def run_study(options: StudyOptions, log: Callable[[str], None],
              on_progress: Callable[[str, float], None] | None = None,
              on_done: Callable[[dict[str, Any]], None] | None = None) -> StudyResult:
    """The whole study into ``options.output`` (prepared by :func:`prepare_output` first)."""
    wall0 = time.perf_counter()
    out = options.output
    designed: dict[str, Any] = {}

    def design() -> Path:
        designed["file"], designed["time"] = run_design(out, options.design_file, log)
        return designed["file"]

    t_runs = time.perf_counter()
    runs, scores, law_figures = run_all(options, design, on_progress, on_done)
    runs_time = time.perf_counter() - t_runs
    design_file, design_time = designed["file"], designed["time"]
    t5_text, t5_data = table5(json.loads(Path(design_file).read_text()))
    tables = format_tables(scores, paper=True)
    scoring_time = sum(r["scoring_time_s"] for r in runs)
    figures = law_figures + [Path(r["figure"]) for r in runs if "figure" in r]
    if options.figures:
        figures.append(plot_comparison(scores, out / "figures" / "comparison.png", paper=True))
    total = time.perf_counter() - wall0
    simulated = sum(r["plant_time_s"] or 0.0 for r in runs)
    summary = (f"design {design_time:.1f} s; {len(runs)} runs ({simulated:.1f} s of plant time, recorded, "
               f"scored, plotted) {options.jobs} at a time: {runs_time:.1f} s wall including the design; "
               f"study total {total:.1f} s")
    failed = [r for r in runs if not r["complete"]]
    if failed:
        summary += (f"; {len(failed)} of {len(runs)} runs did not complete: "
                    + "; ".join(f"{r['law']}/{r['disturbance']} ({r['fault_reason'] or 'cut short'})" for r in failed))
    results = {
        "study": {"command": options.command,
                  "mode": "realtime, separate processes" if options.realtime else "lockstep, in process",
                  "rig": options.rig,
                  "laws": list(options.laws), "disturbances": list(options.disturbances), "storage": options.storage,
                  "wall_time_s": round(total, 3), "design_time_s": round(design_time, 3),
                  "runs_time_s": round(runs_time, 3), "scoring_time_s": round(scoring_time, 3), "jobs": options.jobs,
                  "machine": machine()},
        "design": {"file": str(design_file), "table5": t5_data},
        "runs": runs,
        "scores": [s.record() for s in scores],
    }
    atomic_write_text(out / MARKER, json.dumps(results, indent=2) + "\n")
    setpoints = setpoint_text(runs)
    report = ["# Comparative study (seed 000)", "", f"Rig: {options.rig}.", "", summary, "", t5_text, "", tables,
              "", setpoints]
    if figures:
        report += ["", "## Figures", ""] + [f"![{f.stem}](figures/{f.name})" for f in figures]
    atomic_write_text(out / "report.md", "\n".join(report) + "\n")
    return StudyResult(runs, scores, t5_text, tables, summary, figures, setpoints)
