"""Seed 004's study (Axelsson, Helmersson & Norrlöf): the LMI controllers K (with the robust-
stability constraint 14d) and K̂ (without) of the flexible joint, their structured-singular-value
analysis, and each controller on the nonlinear joint through the nodes in lockstep under
Fig. 7(a)'s disturbance of steps and chirps — designed, recorded, scored, plotted
(``study --seed 004``).

The controller regulates the motor position (``u = K(−q_m)``, the design file's convention);
the disturbance acts on the arm (``w_a``, profile ``steps_chirps``, assumptions F10) for the
seed's 50 s. A constant disturbance ``d`` on the arm is balanced at rest by ``u = −d`` (the arm
equation gives ``τ_s = −d``, the motor equation ``u = τ_s``), so a controller of finite DC gain
``K(1)`` leaves the stationary motor error ``q_m = d / K(1)``; the seed's claim of none needs
integral action (``K(1) = ∞``). ``results.json`` gives ``1 / K(1)`` per controller beside the
recorded mean ``q_m`` of the last 5 s, and the outcome of the mixed formulation (22) (attempted
with and without 14d; the exported controllers are problem (14)'s).
"""
from __future__ import annotations

import json
import math
import multiprocessing
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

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
from ..experiment import ExperimentParameters
from ..scoring import load_run
from ..scoring.flexible_joint import score_flexible_joint
from ..scoring.flexible_joint_plots import plot_flexible_joint_runs
from ..synthesis.seed004.analysis import design_seed004, try_mixed_formulation
from ..synthesis.seed004.design_file import finite_json, seed004_design_to_dict, write_seed004_design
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


def seed004_parameters(method: str, design_file: str, config: Path | None = None) -> ExperimentParameters:
    """The nodes' parameters of one run: the shipped flexible-joint plant, ``law:=method``,
    the ``steps_chirps`` disturbance on the arm for the whole run."""
    plant = node_parameters(PLANT_NODE, config, MODEL_PLANT_FILES[FLEXIBLE_JOINT])
    controller = {**node_parameters(CONTROLLER_NODE, config), "law": method, "model": FLEXIBLE_JOINT,
                  "design_file": design_file, "final_time": seed004.FIG7_DURATION}
    disturbance = {**node_parameters(DISTURBANCE_NODE, config), "profile": STEPS_CHIRPS,
                   "joint": FLEXIBLE_JOINT_JOINTS[0], "active_until": math.inf}
    return ExperimentParameters(plant=plant, controller=controller, disturbance=disturbance)


def seed004_runs(out: Path, design_file: Path, config: Path | None = None) -> list[Seed004Run]:
    return [Seed004Run(method, seed004_parameters(method, str(design_file), config), str(out / "bags" / method))
            for method in SEED004_METHODS]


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
    return {"method": run.method, "bag": run.bag, **score.record(), "steps": outcome.steps,
            "wall_time_s": round(time.perf_counter() - t0, 3)}


def _design_record(entry: dict) -> dict[str, Any]:
    """What results.json says of one designed controller (every norm recomputed from it)."""
    sampled = entry["sampled_controller"]
    k1 = dc_gain(entry["discrete_controller"])
    return {"gamma": entry["gamma"], "gamma_solver": entry["gamma_solver"], "order": entry["order"],
            "ssv": entry["ssv"], "exported": {"order": sampled["order"], "gamma": sampled["gamma"],
                                              "ssv": sampled["ssv"]},
            "sampled_data_stable": entry["sampled_data_stable"], "solver": entry["solver"],
            "solver_status": entry["status"], "solve_seconds": entry["seconds"],
            "dc_gain": k1, "stationary_q_m_per_N_m": (1.0 / k1) if k1 else None}


def run_seed004(out: Path, *, jobs: int = 1, config: Path | None = None, figures: bool = True,
                log: Callable[[str], None] = print) -> dict[str, Any]:
    """The whole study into ``out`` (prepared: ``out/bags`` exists); returns ``results.json``'s content."""
    wall0 = time.perf_counter()
    designs = design_seed004(seed004.W_P_SLOW_POLE_LMI, log=log)
    problem_22 = try_mixed_formulation(designs[SEED004_METHODS[0]].gp)
    for attempt in problem_22:
        log(f"problem (22), 14d {'on' if attempt['robust_lmi_14d'] else 'off'}: "
            + (f"gamma {attempt['gamma']:.4f}" if attempt["solved"] else f"not solved ({attempt['error']})")
            + f", {attempt['seconds']:.2f} s")
    dt = 1.0 / float(node_parameters(CONTROLLER_NODE, config)["rate_hz"])
    data = seed004_design_to_dict(designs, dt, seed004.W_P_SLOW_POLE_LMI)
    design_file = write_seed004_design(out / "design.json", data)
    runs = seed004_runs(out, design_file, config)
    if jobs <= 1:
        with private_domain() as domain:
            records = [run_method(run, domain) for run in runs]
    else:
        with ProcessPoolExecutor(max_workers=min(jobs, len(runs)),
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            records = list(pool.map(run_method, runs))
    for record in records:
        log(f"{record['method']:<17s} max |q_a| {record['max_abs_arm_rad']:.3f} rad, peak u {record['peak_torque']:.2f} "
            f"N·m, beyond Ψ {100 * record['high_stiffness_share_before']:.1f} % / "
            f"{100 * record['high_stiffness_share_after']:.1f} % (before / after {SPLIT_S:g} s), mean q_m last 5 s "
            f"{record['mean_motor_rad']:.4f} rad ({record['wall_time_s']:.1f} s wall)")
    written: list[Path] = []
    if figures:
        written = make_seed004_figures(designs, out / "figures")
        bags = {r["method"]: load_run(r["bag"]) for r in records}
        written.append(plot_flexible_joint_runs(bags, out / "figures" / "seed004_fig7_nonlinear.png",
                                                "Seed 004 Fig. 7: K and K̂ on the nonlinear joint, through the nodes"))
    results = {"study": {"seed": "004", "wall_time_s": round(time.perf_counter() - wall0, 3), "jobs": jobs,
                         "machine": {"python": platform.python_version(), "platform": platform.platform()}},
               "design": {"file": str(design_file), "feedback": data["feedback"], "weights": data["weights"],
                          "methods": {m: _design_record(e) for m, e in data["methods"].items()},
                          "problem_22": problem_22},
               "runs": records, "figures": [str(p) for p in written]}
    atomic_write_text(out / "results.json", json.dumps(finite_json(results), indent=2) + "\n")
    return results
