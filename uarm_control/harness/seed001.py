"""Seed 001's experiment (Chen, Lee & Feng): the four H∞ designs and Johansson's reference on the
seed's two-link arm, and the law on the UArm II in configuration AAA — every run through the nodes
in lockstep, recorded, scored and plotted (``study --seed 001``).

The cases (:mod:`uarm_control.seed001`): the true arm carries 5 kg instead of the nominal 10 kg,
square-wave disturbances of amplitude 2 act on both joints, ``q(0) = [−2, −2]``, the reference
model of eq. 6 starts at ``q_r(0) = [2, 2]``; ``johansson`` is case 1's law on the nominal arm
with no disturbance (the seed's dotted curves); ``uarm_aaa`` runs the law on the UArm II with every
motor on and no brake, quintic moves to seed 000's targets, with weights scaled to its inertia
(:func:`uarm_weights`; the seed's R = 0.04 I, made for a 10 kg·m² arm, puts the UArm's 0.01–0.25
kg·m² joints at loop poles of 100–2500 rad/s, beyond what the 1 kHz loop with its 100 Hz velocity
filter can close: measured, the torque chatters at its limit; docs/assumptions.md, E7).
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

from .. import seed000, seed001
from ..atomic import atomic_write_text
from ..contract import (
    CHEN2LINK,
    CHEN_HINF,
    CONTROLLER_NODE,
    DISTURBANCE_NODE,
    NO_DISTURBANCE,
    PLANT_NODE,
    SQUARE,
    UARM2,
)
from ..experiment import ExperimentParameters
from ..laws.parameters import QUINTIC, REFERENCE_MODEL
from ..models import build_model
from ..scoring import load_run
from ..scoring.tracking import score_tracking
from ..scoring.tracking_plots import plot_seed001_figures, plot_tracking_run
from ..synthesis.robotic_hinf import design_file_content, seed001_designs
from .config import MODEL_PLANT_FILES, node_parameters
from .domain import private_domain
from .inprocess import RunSpec, recorder_factory, run_experiment

__all__ = ["UARM_CASE", "Seed001Run", "seed001_runs", "run_case", "run_seed001"]

#: The UArm II case (configuration AAA).
UARM_CASE = "uarm_aaa"
#: The UArm II case's closed loop: ``M_0 ż̃₁ = −R⁻¹ z̃₁`` has its poles at ``ω_z`` with
#: ``R = (ω_z M_0(q(0)))⁻¹``; ``q̃̇ = −T11⁻¹T12 q̃ + …`` at ``ω_q`` with ``Q = diag(I, ω_q² I)``.
UARM_VELOCITY_POLE = 20.0   # rad/s: 30x below the velocity filter (628 rad/s), 150x below Nyquist
UARM_POSITION_POLE = 5.0    # rad/s: a quarter of it (time-scale separation)
#: γ² must exceed R's largest eigenvalue (eq. 56): twice its square root.
UARM_GAMMA_FACTOR = 2.0


def uarm_weights(model_name: str = UARM2) -> tuple[float, np.ndarray, list[float]]:
    """``(γ, R, diag Q)`` of the UArm II case from the nominal inertia at ``q = 0``."""
    model = build_model(model_name)
    R = np.linalg.inv(UARM_VELOCITY_POLE * model.mass_matrix(np.zeros(model.n)))
    gamma = UARM_GAMMA_FACTOR * math.sqrt(float(np.linalg.eigvalsh(R).max()))
    return gamma, R, [1.0] * model.n + [UARM_POSITION_POLE ** 2] * model.n


@dataclass(frozen=True)
class Seed001Run:
    """One run of the study (picklable: it may run in a worker process)."""

    case: str
    model: str
    gamma: float
    R: list
    """The control weight, nested lists."""
    parameters: ExperimentParameters
    bag: str


def _chen_parameters(case: str, design_file: str, config: Path | None) -> ExperimentParameters:
    plant = node_parameters(PLANT_NODE, config, MODEL_PLANT_FILES[CHEN2LINK])
    controller = {**node_parameters(CONTROLLER_NODE, config), "law": CHEN_HINF, "model": CHEN2LINK,
                  "design_file": design_file, "design_case": case, "reference": REFERENCE_MODEL,
                  "final_time": seed001.DURATION}
    disturbance = {**node_parameters(DISTURBANCE_NODE, config), "profile": SQUARE,
                   "joint": ",".join(plant["joint_names"]), "active_until": math.inf,
                   "square_amplitude": seed001.SQUARE_WAVE_AMPLITUDE, "square_period": seed001.SQUARE_WAVE_PERIOD}
    if case == seed001.JOHANSSON_REFERENCE_CASE:  # nominal arm, no exogenous disturbance
        plant["payload_mass"] = 0.0
        disturbance["profile"] = NO_DISTURBANCE
    return ExperimentParameters(plant=plant, controller=controller, disturbance=disturbance)


def _uarm_parameters(config: Path | None) -> ExperimentParameters:
    gamma, R, Q = uarm_weights()
    plant = {**node_parameters(PLANT_NODE, config), "configuration": "AAA", "brakes_engaged": ""}
    controller = {**node_parameters(CONTROLLER_NODE, config), "law": CHEN_HINF, "model": UARM2,
                  "design_file": "", "hinf_gamma": gamma, "hinf_R": R.ravel().tolist(), "hinf_Q": Q,
                  "reference": QUINTIC, "targets_deg": list(seed000.TARGETS_DEG),
                  "move_duration": seed000.SWITCH_TIME, "final_time": seed000.FINAL_TIME}
    disturbance = {**node_parameters(DISTURBANCE_NODE, config), "profile": NO_DISTURBANCE}
    return ExperimentParameters(plant=plant, controller=controller, disturbance=disturbance)


def seed001_runs(out: Path, design_file: Path, config: Path | None = None) -> list[Seed001Run]:
    """The runs of the study: the four cases, the Johansson reference, the UArm II case."""
    weights = {case: (gamma, r) for case, gamma, r in seed001.CASES}
    weights[seed001.JOHANSSON_REFERENCE_CASE] = weights[seed001.CASES[0][0]]
    runs = [Seed001Run(case, CHEN2LINK, gamma, (r * np.eye(2)).tolist(),
                       _chen_parameters(case, str(design_file), config), str(out / "bags" / case))
            for case, (gamma, r) in weights.items()]
    gamma, R, _ = uarm_weights()
    runs.append(Seed001Run(UARM_CASE, UARM2, gamma, R.tolist(), _uarm_parameters(config),
                           str(out / "bags" / UARM_CASE)))
    return runs


def run_case(run: Seed001Run, domain: int | None = None) -> dict[str, Any]:
    """Run, record and score one case; returns its record."""
    if domain is None:
        with private_domain() as claimed:
            return run_case(run, claimed)
    t0 = time.perf_counter()
    recorder = recorder_factory(run.bag, controller=CHEN_HINF, disturbance=run.parameters.disturbance["profile"])
    outcome = run_experiment(RunSpec(run.parameters), domain_id=domain, extra_nodes=[recorder], quiet=True)
    data = load_run(run.bag, need_phase=True)
    whole = score_tracking(data)
    final_error = np.degrees(data.reference[-1] - data.position[-1])
    steady = score_tracking(data, start_s=seed001.STEADY_WINDOW[0]) if run.model == CHEN2LINK else None
    steady_rms = None if steady is None else steady.rms_error_rad
    return {"case": run.case, "model": run.model, "gamma": None if math.isinf(run.gamma) else run.gamma,
            "R": run.R, "bag": run.bag, **{k: v for k, v in whole.record().items() if k != "T_f"},
            "T_f": whole.T_f, "rms_error_steady_rad": steady_rms,
            "steady_rms_error_rad": steady_rms,  # the earlier name of rms_error_steady_rad, kept for readers
            "final_error_deg": [round(float(x), 4) for x in final_error],
            "steps": outcome.steps, "wall_time_s": round(time.perf_counter() - t0, 3)}


def run_seed001(out: Path, *, jobs: int = 1, config: Path | None = None, figures: bool = True,
                log: Callable[[str], None] = print) -> dict[str, Any]:
    """The whole study into ``out`` (prepared: ``out/bags`` exists); returns ``results.json``'s content."""
    wall0 = time.perf_counter()
    designs = seed001_designs()
    design_file = out / "design.json"
    atomic_write_text(design_file, json.dumps(design_file_content(designs), indent=2) + "\n")
    runs = seed001_runs(out, design_file, config)
    if jobs <= 1:
        with private_domain() as domain:
            records = [run_case(run, domain) for run in runs]
    else:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            records = list(pool.map(run_case, runs))
    for record in records:
        steady = "–" if record["rms_error_steady_rad"] is None else f"{record['rms_error_steady_rad']:.4f}"
        log(f"{record['case']:<10s} rms error {record['rms_error_rad']:.4f} rad (steady {seed001.STEADY_WINDOW[0]:g}–"
            f"{seed001.STEADY_WINDOW[1]:g} s: {steady}), max {record['max_abs_error_rad']:.3f} "
            f"rad, peak torque {record['peak_torque']:.1f} N·m, E_tau {record['E_tau']:.1f} N·m·s "
            f"({record['wall_time_s']:.1f} s wall)")
    written = []
    if figures:
        chen = {r["case"]: load_run(r["bag"], need_phase=True) for r in records if r["model"] == CHEN2LINK}
        windows = {"transient": seed001.TRANSIENT_WINDOW, "steady": seed001.STEADY_WINDOW}
        written = plot_seed001_figures(chen, seed001.JOHANSSON_REFERENCE_CASE, out / "figures", windows)
        uarm = next(r for r in records if r["case"] == UARM_CASE)
        written.append(plot_tracking_run(load_run(uarm["bag"], need_phase=True), out / "figures" / f"{UARM_CASE}.png",
                                         f"{CHEN_HINF} on the UArm II, configuration AAA"))
    results = {"study": {"seed": "001", "wall_time_s": round(time.perf_counter() - wall0, 3), "jobs": jobs,
                         "machine": {"python": platform.python_version(), "platform": platform.platform()}},
               "design": {"file": str(design_file),
                          "T0": {case: d.T0.tolist() for case, d in designs.items()},
                          "printed_T0_diagonal": seed001.PRINTED_T0_DIAGONAL},
               "runs": records, "figures": [str(p) for p in written]}
    atomic_write_text(out / "results.json", json.dumps(results, indent=2) + "\n")
    return results
