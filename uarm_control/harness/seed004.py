"""Seed 004's study (Axelsson, Helmersson & Norrlöf): the LMI controllers K (with the robust-
stability constraint 14d) and K̂ (without) of the flexible joint, their structured-singular-value
analysis, and each controller on the nonlinear joint through the nodes in lockstep under
Fig. 7(a)'s disturbance of steps and chirps — designed, recorded, scored, plotted
(``study --seed 004``).

The controller regulates the motor position (``u = K(−q_m)``, the design file's convention);
the disturbance acts on the arm (``w_a``, profile ``steps_chirps``, assumptions F10) for the
seed's 50 s. A constant disturbance ``d`` on the arm is balanced at rest by ``u = −d`` (the arm
equation gives ``τ_s = −d``, the motor equation ``u = τ_s``), so a controller of finite DC gain
``K(1)`` leaves the stationary motor error ``q_m = d / K(1)`` after its slowest poles have settled
(the seed's W_P puts a double pole at −0.001 into K: ≈ 10³ s); ``results.json`` gives ``1 / K(1)``
per controller beside the recorded mean ``q_m`` of the last 5 s. Problem (22)'s two controllers
(with and without 14d) are designed, written to ``design_22.json`` under the same method names
(``law:=lmi_hinf design_file:=DIR/design_22.json`` runs them through the nodes), run on the same
nonlinear joint by the ROS-free experiment — what the nodes compute bit for bit
(``test/test_harness_seed004.py``), at a fraction of the time — scored the same way and recorded
in ``design.problem_22``.
"""
from __future__ import annotations

import json
import math
import multiprocessing
import platform
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import seed004
from ..atomic import atomic_write_text
from ..contract import (
    CONTROLLER_NODE,
    DISTURBANCE_NODE,
    FLEXIBLE_JOINT,
    FLEXIBLE_JOINT_JOINTS,
    PLANT_NODE,
    SEED004_METHODS,
    STEPS_CHIRPS,
)
from ..experiment import ExperimentParameters, run_without_ros
from ..scoring import load_run
from ..scoring.bagdata import RunData
from ..scoring.flexible_joint import score_flexible_joint
from ..scoring.flexible_joint_plots import plot_flexible_joint_runs
from ..synthesis.design_file import DesignFileError
from ..synthesis.seed004.analysis import design_problem_22, design_seed004
from ..synthesis.seed004.design_file import (
    designs_from_file,
    finite_json,
    problem_22_file_content,
    seed004_design_to_dict,
    write_seed004_design,
)
from ..synthesis.seed004.figures import make_seed004_figures
from .config import MODEL_PLANT_FILES, node_parameters
from .domain import private_domain
from .inprocess import RunSpec, recorder_factory, run_experiment

__all__ = ["STATIONARY_WINDOW_S", "SPLIT_S", "Seed004Run", "seed004_runs", "run_method", "run_seed004",
           "dc_gain"]

#: The last 5 s of the 50-s run: the stationary motor error is the mean q_m there.
STATIONARY_WINDOW_S = (seed004.FIG7_DURATION - 5.0, seed004.FIG7_DURATION)
#: Fig. 7's two halves: small disturbances (low stiffness) before, the constant 4 N·m (high) after.
SPLIT_S = 25.0


@dataclass(frozen=True)
class Seed004Run:
    """One nonlinear run (picklable: it may run in a worker process)."""

    method: str
    parameters: ExperimentParameters
    bag: str
    problem: str = "14"


def seed004_parameters(method: str, design_file: str, config: Path | None = None) -> ExperimentParameters:
    """The nodes' parameters of one run: the shipped flexible-joint plant, ``law:=method``,
    the ``steps_chirps`` disturbance on the arm for the whole run."""
    plant = node_parameters(PLANT_NODE, config, MODEL_PLANT_FILES[FLEXIBLE_JOINT])
    controller = {**node_parameters(CONTROLLER_NODE, config), "law": method, "model": FLEXIBLE_JOINT,
                  "design_file": design_file, "final_time": seed004.FIG7_DURATION}
    disturbance = {**node_parameters(DISTURBANCE_NODE, config), "profile": STEPS_CHIRPS,
                   "joint": FLEXIBLE_JOINT_JOINTS[0], "active_until": math.inf}
    return ExperimentParameters(plant=plant, controller=controller, disturbance=disturbance)


def seed004_runs(out: Path, design_file: Path, config: Path | None = None, problem: str = "14",
                 methods: tuple[str, ...] = SEED004_METHODS) -> list[Seed004Run]:
    """One run per method of ``design_file`` (problem (22)'s: ROS-free, no bag)."""
    return [Seed004Run(method, seed004_parameters(method, str(design_file), config),
                       str(out / "bags" / method) if problem == "14" else "", problem)
            for method in methods]


def dc_gain(controller: dict) -> float:
    """``K(1) = C (I − A)⁻¹ B + D`` of a design file's ``discrete_controller`` (SISO)."""
    A, B, C, D = (np.atleast_2d(np.asarray(controller[k], float)) for k in "ABCD")
    return float((C @ np.linalg.solve(np.eye(A.shape[0]) - A, B) + D)[0, 0])


def run_method(run: Seed004Run, domain: int | None = None) -> dict[str, Any]:
    """Run, record and score one controller on the nonlinear joint; returns its record."""
    if domain is None:
        with private_domain() as claimed:
            return run_method(run, claimed)
    t0 = time.perf_counter()
    recorder = recorder_factory(run.bag, controller=run.method, disturbance=STEPS_CHIRPS)
    outcome = run_experiment(RunSpec(run.parameters), domain_id=domain, extra_nodes=[recorder], quiet=True)
    score = score_flexible_joint(load_run(run.bag), split_s=SPLIT_S, stationary_window_s=STATIONARY_WINDOW_S)
    return {"method": run.method, "problem": run.problem, "bag": run.bag, **score.record(), "steps": outcome.steps,
            "wall_time_s": round(time.perf_counter() - t0, 3)}


def run_method_direct(run: Seed004Run) -> tuple[dict[str, Any], RunData]:
    """The same run by the ROS-free experiment (no bag): its record and its samples."""
    t0 = time.perf_counter()
    bare = run_without_ros(run.parameters)
    data = bare.run_data(f"<ROS-free {run.method}>")
    score = score_flexible_joint(data, split_s=SPLIT_S, stationary_window_s=STATIONARY_WINDOW_S)
    record = {"method": run.method, "problem": run.problem, "bag": None, "through": "ROS-free experiment",
              **score.record(), "steps": len(bare.time) - 1, "wall_time_s": round(time.perf_counter() - t0, 3)}
    return record, data


def _execute(run: Seed004Run) -> tuple[dict[str, Any], RunData | None]:
    """Problem (14)'s runs through the nodes (a bag), problem (22)'s ROS-free."""
    if run.bag:
        return run_method(run), None
    return run_method_direct(run)


def _design_record(entry: dict) -> dict[str, Any]:
    """What results.json says of one designed controller (every norm recomputed from it)."""
    sampled = entry["sampled_controller"]
    k1 = dc_gain(entry["discrete_controller"])
    return {"gamma": entry["gamma"], "gamma_solver": entry["gamma_solver"],
            "gamma_min_solver": entry["gamma_min_solver"], "channels": entry["channels"], "order": entry["order"],
            "ssv": entry["ssv"], "exported": {"order": sampled["order"], "gamma": sampled["gamma"],
                                              "channels": sampled["channels"], "ssv": sampled["ssv"],
                                              "reduction_bound": sampled["reduction_bound"]},
            "sampled_data_stable": entry["sampled_data_stable"], "solver": entry["solver"],
            "solver_status": entry["status"], "solve_seconds": entry["seconds"],
            "dc_gain": k1, "stationary_q_m_per_N_m": (1.0 / k1) if k1 else None}


def _run_all(runs: list[Seed004Run], jobs: int) -> list[tuple[dict[str, Any], RunData | None]]:
    if jobs <= 1:
        return [_execute(run) for run in runs]
    with ProcessPoolExecutor(max_workers=min(jobs, len(runs)),
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(_execute, runs))


def _log_run(record: dict, log: Callable[[str], None]) -> None:
    log(f"{record['method']:<17s} ({record['problem']}) max |q_a| {record['max_abs_arm_rad']:.3f} rad, "
        f"peak u {record['peak_torque']:.2f} N·m, beyond Ψ {100 * record['high_stiffness_share_before']:.1f} % / "
        f"{100 * record['high_stiffness_share_after']:.1f} % (before / after {SPLIT_S:g} s), mean q_m "
        f"{STATIONARY_WINDOW_S[0]:g}–{STATIONARY_WINDOW_S[1]:g} s {record['mean_motor_rad']:.4f} rad "
        f"({record['wall_time_s']:.1f} s wall)")


def run_seed004(out: Path, *, jobs: int = 1, config: Path | None = None, figures: bool = True,
                log: Callable[[str], None] = print, design_file: str | Path | None = None) -> dict[str, Any]:
    """The whole study into ``out`` (prepared: ``out/bags`` exists); returns ``results.json``'s content.

    ``design_file``: reuse a ``design --seed 004`` file (at the controller's rate) instead of designing.

    Raises
    ------
    DesignFileError
        ``design_file`` unreadable, not a seed-004 file, or for another control period.
    """
    wall0 = time.perf_counter()
    dt = 1.0 / float(node_parameters(CONTROLLER_NODE, config)["rate_hz"])
    if design_file is None:
        designs = design_seed004(log=log)
        problem_22 = design_problem_22(designs[SEED004_METHODS[0]].gp, log=log)
        data = seed004_design_to_dict(designs, dt, None, problem_22)
    else:
        try:
            data = json.loads(Path(design_file).read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise DesignFileError(f"cannot read seed-004 design file {design_file}: {exc}") from None
        designs, problem_22 = designs_from_file(data)
        if not math.isclose(float(data["dt"]), dt, rel_tol=1e-9):
            raise DesignFileError(f"{design_file} was discretised for dt = {data['dt']} s, the controller runs at "
                                  f"{dt} s: run 'design --seed 004 --dt {dt}'")
        log(f"reusing the designs of {design_file}")
    design_file = write_seed004_design(out / "design.json", data)
    solved_22 = tuple(m for m in SEED004_METHODS if m in data["problem_22"]["methods"])
    runs = seed004_runs(out, design_file, config)
    if solved_22:
        design_22 = write_seed004_design(out / "design_22.json", problem_22_file_content(data))
        runs += seed004_runs(out, design_22, config, problem="22", methods=solved_22)
    outcomes = _run_all(runs, jobs)
    records = [record for record, _ in outcomes]
    samples_22 = {record["method"]: samples for record, samples in outcomes if samples is not None}
    for record in records:
        _log_run(record, log)
    runs_14 = [r for r in records if r["problem"] == "14"]
    attempts = []
    for attempt in problem_22[0]:
        entry = data["problem_22"]["methods"].get(attempt["method"])
        run = next((r for r in records if r["problem"] == "22" and r["method"] == attempt["method"]), None)
        attempts.append({**attempt, **({"design": _design_record(entry)} if entry else {}), "run": run})
    written: list[Path] = []
    if figures:
        written = make_seed004_figures(designs, out / "figures", problem_22[1])
        bags = {r["method"]: load_run(r["bag"]) for r in runs_14}
        written.append(plot_flexible_joint_runs(bags, out / "figures" / "seed004_fig7_nonlinear.png",
                                                "Seed 004 Fig. 7: K and K̂ of problem (14) on the nonlinear joint, "
                                                "through the nodes"))
        if samples_22:
            written.append(plot_flexible_joint_runs(samples_22, out / "figures" / "seed004_fig7_problem22.png",
                                                    "Seed 004: K and K̂ of problem (22) on the nonlinear joint "
                                                    "(ROS-free experiment)"))
    results = {"study": {"seed": "004", "wall_time_s": round(time.perf_counter() - wall0, 3), "jobs": jobs,
                         "machine": {"python": platform.python_version(), "platform": platform.platform()}},
               "design": {"file": str(design_file), "feedback": data["feedback"], "weights": data["weights"],
                          "methods": {m: _design_record(e) for m, e in data["methods"].items()},
                          "problem_22": attempts},
               "runs": runs_14, "figures": [str(p) for p in written]}
    atomic_write_text(out / "results.json", json.dumps(finite_json(results), indent=2) + "\n")
    return results
