"""The whole campaign (what ``sweep`` runs): N perturbed rigs × laws × disturbances on Dask,
results kept as they arrive, then the report.

Resuming: ``DIR/results.json`` holds the sweep's identity (seed, nominal rig, perturbation model,
the nodes' settings, the design) and every finished run. The same command again checks the
identity, runs only the missing ``(sample, law, disturbance)`` and keeps everything else; a run
that produced no record (timeout, worker lost) is retried then. More samples, laws or profiles
later extend the same sweep: sample i is the same rig whatever N is.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path
from typing import Any

from ..atomic import atomic_write_text
from ..contract import APA_LAWS, COMPUTED_TORQUE, CONTROLLER_NODE, DISTURBANCE_NODE, SEED000_DISTURBANCE_PROFILES, UARM2
from ..harness.config import DEFAULT_RIG, node_parameters, rig_plant_parameters
from ..harness.machine import machine
from ..harness.selfcheck import CHECK_EVERY, DIRECT, THROUGH, SelfCheckError, checked_keys
from ..progress import ProgressBar
from ..sim.parameters import plant_parameter_defaults
from ..synthesis.design_file import design_file_text, design_to_dict, read_design_file
from .perturbation import MODEL_VERSION, perturbation_table, perturbed_plant, sample_parameters
from .records import RESULTS_FILE, SweepMismatch, digest, load_results, run_key, save_results
from .task import SweepRun

__all__ = ["SweepOptions", "SweepOutcome", "run_sweep", "planned_runs", "make_design_text", "nominal_nodes",
           "sweep_run"]

DESIGN_FILE = "design.json"


@dataclass(frozen=True)
class SweepOptions:
    """The ``sweep`` command's options."""

    output: Path = Path("sweep")
    samples: int = 100
    laws: tuple[str, ...] = APA_LAWS
    disturbances: tuple[str, ...] = SEED000_DISTURBANCE_PROFILES
    seed: int = 0
    scheduler: str | None = None
    workers: int | None = None
    bags: bool = False
    through: str = DIRECT
    """``direct``: the ROS-free experiment, a seeded sample re-run through the nodes; ``nodes``: every run."""
    check_every: int = CHECK_EVERY
    """``direct``: one run in this many (at least one per law) is re-run through the nodes."""
    rig: str = DEFAULT_RIG
    config: Path | None = None
    design_file: str | None = None
    progress: bool = True
    report: bool = True
    dashboard_address: str | None = None
    """``None``: loopback port 8787 (every interface with ``UARM_NETWORK=open``)."""
    command: str = "sweep"


@dataclass
class SweepOutcome:
    """What one invocation did."""

    runs: list[dict[str, Any]]
    """Every requested run's record (finished now or before)."""
    ran: int
    kept: int
    errors: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    cluster_start_s: float = 0.0
    """Starting (or connecting to) the cluster."""
    runs_wall_s: float = 0.0
    """From the first task submitted to the last result saved."""
    workers: int = 0
    dashboard: str = ""
    report: Path | None = None


def make_design_text() -> str:
    """The nominal design of every phase and method (the study's), as design-file text."""
    from ..synthesis.pipeline import DesignOptions, design_all
    t0 = time.perf_counter()
    options = DesignOptions()
    designs = design_all(options, log=lambda message: None)
    return design_file_text(design_to_dict(designs, options, total_seconds=time.perf_counter() - t0))


def nominal_nodes(rig: str = DEFAULT_RIG, config: Path | None = None) -> tuple[dict[str, Any], dict[str, Any],
                                                                              dict[str, Any]]:
    """The nominal rig (every plant parameter), the controller's and the disturbance node's
    parameters, from the params files of ``config`` (default: the shipped ones)."""
    nominal = {**plant_parameter_defaults(UARM2), **rig_plant_parameters(rig, config)}
    return nominal, node_parameters(CONTROLLER_NODE, config), node_parameters(DISTURBANCE_NODE, config)


def sweep_run(seed: int, sample: int, law: str, disturbance: str,
              nodes: tuple[dict[str, Any], dict[str, Any], dict[str, Any]], bag: str = "",
              through: str = DIRECT, check: bool = False) -> SweepRun:
    """The run of ``(sample, law, disturbance)`` of seed ``seed``: sample ``sample``'s true rig
    around ``nodes``' nominal one (:func:`nominal_nodes`), the nominal controller with ``law``."""
    nominal, controller, disturbance_node = nodes
    params = sample_parameters(seed, sample, nominal)
    return SweepRun(sample, law, disturbance, params, perturbed_plant(nominal, params),
                    {**controller, "law": law, "design_file": ""}, {**disturbance_node, "profile": disturbance},
                    bag=bag, through=through, check=check)


def _identity(options: SweepOptions, nominal: dict, controller: dict, disturbance: dict) -> dict[str, Any]:
    return {"seed": options.seed, "rig": options.rig, "nominal_plant_sha256": digest(nominal),
            "perturbation_model": MODEL_VERSION,
            "perturbations_sha256": digest([{k: v for k, v in p.items() if k != "reason"}
                                            for p in perturbation_table()]),
            "controller_sha256": digest(controller), "disturbance_sha256": digest(disturbance)}


def planned_runs(options: SweepOptions) -> list[tuple[int, str, str]]:
    """Every requested ``(sample, law, disturbance)``, sample by sample."""
    return list(product(range(options.samples), options.laws, options.disturbances))


def _check_output(out: Path) -> None:
    if out.exists() and any(out.iterdir()) and not (out / RESULTS_FILE).exists():
        raise FileExistsError(f"{out} exists and holds no sweep ({RESULTS_FILE}); choose another --output")
    out.mkdir(parents=True, exist_ok=True)


def _design_text(options: SweepOptions, out: Path) -> str | None:
    """The design to use if it is known already (``--design-file``, or the sweep's own from before)."""
    for path in ([Path(options.design_file)] if options.design_file else []) + [out / DESIGN_FILE]:
        if path.is_file():
            read_design_file(path)  # the format's checks, with their messages
            return path.read_text(encoding="utf-8")
    if options.design_file:
        raise FileNotFoundError(f"design file {options.design_file} does not exist")
    return None


def run_sweep(options: SweepOptions, log: Callable[[str], None] = print) -> SweepOutcome:
    """Run what is missing of the sweep into ``options.output`` and write its report.

    Raises
    ------
    SweepMismatch
        ``options.output`` holds a sweep of another identity.
    SelfCheckError
        A direct run differs from the same run through the nodes (the sweep stops; what finished
        before is kept).
    FileExistsError
        ``options.output`` is a non-empty folder that holds no sweep.
    """
    if options.samples < 0:
        raise ValueError(f"--samples must be >= 0, got {options.samples}")
    if options.through not in THROUGH:
        raise ValueError(f"--through must be one of {', '.join(THROUGH)}, got {options.through!r}")
    if options.check_every < 1:
        raise ValueError(f"--check-every must be >= 1 (1 checks every run), got {options.check_every}")
    t0 = time.perf_counter()
    out = options.output
    _check_output(out)
    nominal, controller, disturbance = nominal_nodes(options.rig, options.config)
    identity = _identity(options, nominal, controller, disturbance)
    path = out / RESULTS_FILE
    header, runs = load_results(path)
    if header:
        differs = sorted(k for k in identity if header.get("identity", {}).get(k) != identity[k])
        if differs:
            raise SweepMismatch(f"{out} holds a sweep with another {', '.join(differs)}; "
                                "choose another --output (or the same options as before)")
    design_text = _design_text(options, out)
    if design_text is not None:
        if header.get("design_sha256") not in (None, digest(design_text)):
            raise SweepMismatch(f"{out}'s runs used another design than {options.design_file or DESIGN_FILE}")
        if not (out / DESIGN_FILE).is_file():
            atomic_write_text(out / DESIGN_FILE, design_text)
    header = {**header, "identity": identity, "command": options.command,
              "perturbations": perturbation_table(), "nominal_plant": nominal,
              "invocations": header.get("invocations", [])}
    if design_text is not None:
        header["design_sha256"] = digest(design_text)
    plan = planned_runs(options)
    done = {run_key(r) for r in runs}
    missing = [key for key in plan if key not in done]
    kept = len(plan) - len(missing)
    log(f"sweep: {len(plan)} runs requested ({options.samples} samples x {len(options.laws)} laws x "
        f"{len(options.disturbances)} disturbances), {kept} already done, {len(missing)} to run")
    outcome = SweepOutcome([], 0, kept)
    closing: threading.Thread | None = None
    try:
        if missing:
            closing = _run_missing(options, out, header, runs, plan, missing, design_text,
                                   (nominal, controller, disturbance), outcome, log)
        outcome.wall_s = time.perf_counter() - t0
        if missing:  # an invocation that only reports adds nothing to the record
            header["invocations"] = header["invocations"] + [_invocation(options, outcome, len(plan))]
        save_results(path, header, runs, plan)
        wanted = set(plan)
        outcome.runs = [r for r in runs if run_key(r) in wanted]
        if options.report:
            from .report import write_report
            outcome.report = write_report(outcome.runs, out, header=_report_header(options, header))
    finally:
        if closing is not None:
            closing.join()
    return outcome


def _run_missing(options: SweepOptions, out: Path, header: dict, runs: list, plan: list, missing: list,
                 design_text: str | None, nodes: tuple[dict, dict, dict],
                 outcome: SweepOutcome, log: Callable[[str], None]) -> threading.Thread:
    """Run ``missing`` on the cluster, saving the results file after each arrival; returns the thread
    that closes the cluster (it takes ≈ 0.5 s, meanwhile the report is written: join it).

    With the design given, the cluster starts while the runs are prepared (≈ 0.35 s for 60); a
    design to synthesize comes first, as no thread may run while its solvers fork."""
    from .execution import open_cluster
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="uarm_sweep_cluster") as starter:
        opening = None
        if design_text is not None or all(law == COMPUTED_TORQUE for _, law, _ in missing):
            opening = starter.submit(open_cluster, options.scheduler, options.workers, options.dashboard_address)
        try:
            tasks, design_text = _prepare(options, out, header, missing, design_text, nodes, log)
        except BaseException:
            if opening is not None and opening.exception() is None:  # started for nothing: close it
                opening.result().close()
            raise
        t0 = time.perf_counter()
        if opening is None:
            opening = starter.submit(open_cluster, options.scheduler, options.workers, options.dashboard_address)
        cluster = opening.result()
    outcome.cluster_start_s = time.perf_counter() - t0
    return _run_on(cluster, options, out, header, runs, plan, missing, tasks, design_text, outcome, log)


def _prepare(options: SweepOptions, out: Path, header: dict, missing: list, design_text: str | None,
             nodes: tuple[dict, dict, dict], log: Callable[[str], None]) -> tuple[list[SweepRun], str | None]:
    """The tasks of ``missing`` (the checked ones marked), and the design's text (synthesized now if
    none is given and a law needs one)."""
    bags = (out / "bags").resolve()
    checked = (checked_keys(missing, options.check_every, options.seed, law=lambda key: key[1])
               if options.through == DIRECT else set())
    tasks = [sweep_run(options.seed, sample, law, disturbance, nodes,
                       bag=str(bags / f"s{sample:04d}_{law}_{disturbance}") if options.bags else "",
                       through=options.through, check=(sample, law, disturbance) in checked)
             for sample, law, disturbance in missing]
    if checked:
        log(f"self-check: {len(checked)} of the {len(missing)} direct runs also through the nodes "
            f"(one in {options.check_every}, at least one per law; must agree bit for bit)")
    if design_text is None and any(law != COMPUTED_TORQUE for _, law, _ in missing):
        # before the cluster starts: the synthesis forks its solvers (synthesis.bounded), and a
        # process is forked only while it has no other threads
        t0 = time.perf_counter()
        design_text = make_design_text()
        atomic_write_text(out / DESIGN_FILE, design_text)
        header["design_sha256"] = digest(design_text)
        log(f"design: every phase and method in {time.perf_counter() - t0:.1f} s -> {out / DESIGN_FILE}")
    return tasks, design_text


def _run_on(cluster: Any, options: SweepOptions, out: Path, header: dict, runs: list, plan: list, missing: list,
            tasks: list[SweepRun], design_text: str | None, outcome: SweepOutcome,
            log: Callable[[str], None]) -> threading.Thread:
    """Run ``tasks`` on ``cluster``, saving the results file after each arrival; returns the thread
    closing the cluster (closed at once on an error)."""
    from .execution import RunError, run_on_cluster
    try:
        outcome.workers, outcome.dashboard = cluster.workers, cluster.dashboard
        log(f"dask: {options.scheduler or 'LocalCluster'} with {cluster.workers} workers"
            + (f"; dashboard {cluster.dashboard}" if cluster.dashboard else ""))
        bar = ProgressBar(len(missing), "runs", enabled=options.progress)
        t0 = time.perf_counter()
        path = out / RESULTS_FILE
        failed = 0
        for result in run_on_cluster(cluster, tasks, design_text or "",
                                     lambda run: run.law != COMPUTED_TORQUE):
            if isinstance(result, RunError):
                if isinstance(result.cause, SelfCheckError):
                    save_results(path, header, runs, plan)
                    raise SelfCheckError(f"self-check failed, sweep stopped: {result.cause}") from result.cause
                outcome.errors.append(str(result))
                log(f"run error (not kept, retried by the same command): {result}")
                bar.update(1, f"{len(outcome.errors)} errors")
                continue
            runs.append(result)
            outcome.ran += 1
            save_results(path, header, runs, plan)
            failed += bool(result["failed"])
            bar.update(1, f"{failed} failed" + (f", {len(outcome.errors)} errors" if outcome.errors else ""))
        outcome.runs_wall_s = time.perf_counter() - t0
        bar.close()
    except BaseException:
        cluster.close()
        raise
    closing = threading.Thread(target=cluster.close, name="uarm_sweep_cluster_close")
    closing.start()
    return closing


def _invocation(options: SweepOptions, outcome: SweepOutcome, requested: int) -> dict[str, Any]:
    """What one invocation did, for the results file's header."""
    return {"started_unix": round(time.time() - outcome.wall_s, 1), "wall_s": round(outcome.wall_s, 3),
            "requested": requested, "kept": outcome.kept, "ran": outcome.ran, "errors": len(outcome.errors),
            "cluster_start_s": round(outcome.cluster_start_s, 3), "runs_wall_s": round(outcome.runs_wall_s, 3),
            "workers": outcome.workers, "scheduler": options.scheduler or "LocalCluster",
            "through": options.through, "check_every": options.check_every if options.through == DIRECT else None,
            "samples": options.samples, "laws": list(options.laws), "disturbances": list(options.disturbances),
            "machine": machine()}


def _report_header(options: SweepOptions, header: dict) -> dict[str, Any]:
    """The report's campaign section: what the records themselves do not say (the data section
    counts the runs, samples, laws, profiles and wall times)."""
    return {"seed": options.seed, "rig": options.rig,
            "perturbation model": f"version {MODEL_VERSION} (docs/assumptions.md, P1-P12)",
            "invocations": "; ".join(
                f"{i['ran']} run, {i['kept']} kept, {i['errors']} errors in {i['wall_s']:.1f} s "
                f"({i.get('runs_wall_s', 0.0):.1f} s of runs) on {i['workers']} workers ({i['scheduler']})"
                for i in header["invocations"]),
            "perturbations": "; ".join(_describe(p) for p in header["perturbations"])}


def _describe(p: dict[str, Any]) -> str:
    """One perturbation in a few words: ``friction_coulomb x logU[0.5, 2] per joint``."""
    what = {"factor": "x U", "log_factor": "x logU", "periods": "in", "ratio_to": f"{p['of']} x U"}[p["kind"]]
    return f"{p['name']} {what}[{p['low']:.3g}, {p['high']:.3g}]" + (" per joint" if p["per_joint"] else "")
