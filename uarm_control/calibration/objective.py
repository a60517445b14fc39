"""The misfit of a candidate rig: rerun each target's experiment without ROS and compare.

Two kinds of target:

- **the seed's Tables 6–8** (:class:`TableObjective`): per cell (law, disturbance) E_τ and L2 of the
  rerun against the printed value; the loss is the mean of ``ln(ours / seed)²`` over the cells and
  both indexes (scale-free, so a factor 2 too high weighs as a factor 2 too low);
- **recorded runs** (:class:`BagObjective`): each bag's law, disturbance and design rerun on the
  candidate; the loss adds per bag the relative RMS misfit of the joint positions and of the
  efforts over time (each joint's residual apart, on the bag's one scale; both through a 25-ms
  moving average), and ``ln(σ_ours / σ_bag)²`` of the encoder-noise statistic (the robust RMS
  of the positions' second differences per joint: a noise realization cannot be matched sample
  by sample, its level can).

A candidate whose run fails (a parameter that makes no rig, an emergency stop) gets
:data:`FAILED_LOSS`. Objectives are picklable callables of the optimizer's coordinates.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import seed000
from ..experiment import ExperimentParameters, ExperimentRun, run_without_ros
from ..harness.selfcheck import DIRECT, check_agreement, checked_keys, through_nodes
from ..scoring.metrics import rms_error_deg, total_torque
from .space import FitParameter

__all__ = ["FAILED_LOSS", "RunCase", "self_check", "run_indexes", "noise_statistic", "TableObjective", "BagTarget",
           "BagObjective", "candidate_plant"]

#: The loss of a candidate whose run fails.
FAILED_LOSS = 1.0e3
#: L2 readings: the seed's printed L2 compared with our RMS (°) or with our mean square (°²).
L2_READINGS = ("deg2", "deg")


@dataclass(frozen=True)
class RunCase:
    """One experiment to rerun: its label and the controller / disturbance node parameters."""

    law: str
    disturbance: str
    controller: dict[str, Any]
    disturbance_parameters: dict[str, Any]
    through: str = DIRECT
    """``direct``: the ROS-free experiment; ``nodes``: the nodes in lockstep, recorded and read back."""

    def parameters(self, plant: Mapping[str, Any]) -> ExperimentParameters:
        """The three nodes' parameters of this run on the rig ``plant``."""
        return ExperimentParameters(plant=dict(plant), controller=dict(self.controller),
                                    disturbance=dict(self.disturbance_parameters))

    def run(self, plant: Mapping[str, Any]) -> ExperimentRun:
        """The run on ``plant``; ``RuntimeError`` if the experiment faults (either path)."""
        parameters = self.parameters(plant)
        if self.through == DIRECT:
            return run_without_ros(parameters)
        nodes = through_nodes(parameters, controller=self.law, disturbance=self.disturbance)
        if nodes.faulted or nodes.data is None:
            raise RuntimeError(f"the experiment faulted through the nodes: {nodes.outcome.fault_reason}")
        return ExperimentRun.from_run_data(nodes.data, np.radians(self.controller["targets_deg"]))


def self_check(cases: Sequence[RunCase], plant: Mapping[str, Any], every: int, seed: int,
               log: Callable[[str], None] = lambda message: None) -> list[str]:
    """Re-run a seeded sample of the direct ``cases`` on ``plant`` (the fitted rig) through the nodes:
    one in ``every`` and at least one per law (:func:`~uarm_control.harness.selfcheck.checked_keys`);
    each must equal its direct run to the bit. Returns the labels checked.

    Raises
    ------
    SelfCheckError
        A run through the nodes differs from its direct run.
    """
    by_key = {(case.law, case.disturbance): case for case in cases if case.through == DIRECT}
    chosen = sorted(checked_keys(list(by_key), every, seed, law=lambda key: key[0]))
    for law, disturbance in chosen:
        case = by_key[law, disturbance]
        label = f"{law}/{disturbance}"
        log(f"self-check: {label} through the nodes ...")
        parameters = case.parameters(plant)
        check_agreement(label, run_without_ros(parameters, stop_on_fault=True),
                        through_nodes(parameters, controller=law, disturbance=disturbance))
    return [f"{law}/{disturbance}" for law, disturbance in chosen]


def run_indexes(run: ExperimentRun) -> tuple[float, float]:
    """``(E_τ, L2_deg)`` of a ROS-free run, with the quadrature the bags are scored with."""
    stamps = run.stamps_ns
    return total_torque(stamps, run.effort), rms_error_deg(stamps, run.position, run.reference)


def noise_statistic(position: np.ndarray) -> np.ndarray:
    """Per joint: the RMS of the readings' second differences without their largest 1 % (rad) —
    it sees the sensor (noise, quantum: σ√6 for white noise) and not the motion (q̈ T² ≈ 10⁻⁵ rad),
    and the trimming keeps stick–slip jerks out. (A median would be stuck on whole encoder counts.)"""
    d2 = np.abs(np.diff(np.asarray(position, float), n=2, axis=0))
    cut = np.quantile(d2, 0.99, axis=0)
    kept = np.where(d2 <= cut, d2, 0.0)
    counts = np.maximum((d2 <= cut).sum(axis=0), 1)
    return np.sqrt((kept ** 2).sum(axis=0) / counts)


#: Samples of the moving average the time series are compared through (25 ms at 1 kHz): the
#: response to a noise realization (which no rerun can match) averages out, friction and delay
#: (10–100 ms effects) do not.
SMOOTHING_SAMPLES = 25


def smoothed(series: np.ndarray, window: int = SMOOTHING_SAMPLES) -> np.ndarray:
    """Centred moving average along time (the ends averaged over what exists)."""
    x = np.asarray(series, float)
    kernel = np.ones(window) / window
    pad = window // 2
    padded = np.pad(x, ((pad, window - 1 - pad), (0, 0)), mode="edge")
    return np.stack([np.convolve(padded[:, j], kernel, mode="valid") for j in range(x.shape[1])], axis=1)


def candidate_plant(base: Mapping[str, Any], fit: Sequence[FitParameter],
                    x: Sequence[float] | np.ndarray) -> dict[str, Any]:
    """``base`` with the fitted parameters set from the optimizer's coordinates ``x``."""
    plant = {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in base.items()}
    for parameter, coordinate in sorted(zip(fit, x), key=lambda pair: pair[0].derived):  # derived ones last
        parameter.apply(plant, parameter.from_unit(float(coordinate)))
    return plant


@dataclass
class TableObjective:
    """Misfit to printed (E_τ, L2) cells, and to the seed's text: every run at its set-points.

    The loss is the mean of the squared residuals: ``ln(ours / seed)`` per fitted cell, and per run
    of ``setpoint_cases`` and joint ``max(0, |final error| / tolerance − 1)``
    (:data:`~uarm_control.seed000.SETPOINT_TOLERANCE_DEG`): zero within the tolerance, 1 at twice it.
    """

    base_plant: dict[str, Any]
    fit: list[FitParameter]
    cases: list[RunCase]
    targets: dict[tuple[str, str], tuple[float, float]]
    l2_reading: str = "deg2"
    setpoint_cases: list[RunCase] = field(default_factory=list)
    """Runs whose final positions are targets too (the fitted cells' runs are reused)."""
    setpoint_tolerance_deg: tuple[float, ...] = seed000.SETPOINT_TOLERANCE_DEG

    def __post_init__(self) -> None:
        if self.l2_reading not in L2_READINGS:
            raise ValueError(f"l2 reading must be one of {L2_READINGS}, got {self.l2_reading!r}")

    def cells(self, plant: Mapping[str, Any], cases: Sequence[RunCase] | None = None) -> list[dict[str, Any]]:
        """``[{law, disturbance, metric, target, ours, ratio}]`` of ``cases`` (default: the fitted ones)."""
        return self.evaluate(plant, self.cases if cases is None else cases, [])[0]

    def evaluate(self, plant: Mapping[str, Any], cases: Sequence[RunCase] | None = None,
                 setpoint_cases: Sequence[RunCase] | None = None) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
        """``(cells, setpoints)``: the cells of ``cases`` and ``[{law, disturbance, final_error_deg,
        tolerance_deg, within}]`` of ``setpoint_cases`` (defaults: the objective's), each run once."""
        cases = self.cases if cases is None else cases
        setpoint_cases = self.setpoint_cases if setpoint_cases is None else setpoint_cases
        runs: dict[tuple[str, str], ExperimentRun] = {}
        for case in [*cases, *setpoint_cases]:
            if (case.law, case.disturbance) not in runs:
                runs[case.law, case.disturbance] = case.run(plant)
        cells = []
        for case in cases:
            e_tau, l2 = run_indexes(runs[case.law, case.disturbance])
            target_e, target_l2 = self.targets[(case.law, case.disturbance)]
            ours_l2 = l2 * l2 if self.l2_reading == "deg2" else l2
            for metric, target, ours in (("E_tau", target_e, e_tau), ("L2", target_l2, ours_l2)):
                cells.append({"law": case.law, "disturbance": case.disturbance, "metric": metric,
                              "target": target, "ours": ours, "ratio": ours / target})
        setpoints = []
        for case in setpoint_cases:
            error = [float(e) for e in runs[case.law, case.disturbance].final_error_deg]
            setpoints.append({"law": case.law, "disturbance": case.disturbance, "final_error_deg": error,
                              "tolerance_deg": list(self.setpoint_tolerance_deg),
                              "within": seed000.at_setpoints(error, self.setpoint_tolerance_deg)})
        return cells, setpoints

    def residuals_of(self, plant: Mapping[str, Any]) -> np.ndarray:
        """The residual vector whose mean square is the loss (FAILED_LOSS's square root where a value
        is not positive and finite)."""
        cells, setpoints = self.evaluate(plant)
        return residual_vector(cells, setpoints)

    def residuals(self, x: Sequence[float] | np.ndarray) -> np.ndarray:
        """:meth:`residuals_of` the candidate at the optimizer's coordinates ``x`` (a failed run: every
        residual ``sqrt(FAILED_LOSS)``)."""
        try:
            return self.residuals_of(candidate_plant(self.base_plant, self.fit, x))
        except (ValueError, ArithmeticError, RuntimeError):
            return np.full(2 * len(self.cases) + 3 * len(self.setpoint_cases), math.sqrt(FAILED_LOSS))

    def __call__(self, x: Sequence[float] | np.ndarray) -> float:
        return float(np.mean(self.residuals(x) ** 2))


def residual_vector(cells: Sequence[Mapping[str, Any]], setpoints: Sequence[Mapping[str, Any]] = ()) -> np.ndarray:
    """``ln(ratio)`` per cell, then ``max(0, |e| / tol − 1)`` per set-point run and joint."""
    out = []
    for cell in cells:
        ratio = cell["ratio"]
        out.append(math.log(ratio) if ratio > 0.0 and math.isfinite(ratio) else math.sqrt(FAILED_LOSS))
    for run in setpoints:
        out += [max(0.0, abs(e) / t - 1.0) if math.isfinite(e) else math.sqrt(FAILED_LOSS)
                for e, t in zip(run["final_error_deg"], run["tolerance_deg"])]
    return np.array(out)


def mean_log_ratio_squared(cells: Sequence[Mapping[str, Any]]) -> float:
    """mean of ``ln(ours / target)²`` (FAILED_LOSS if a value is not positive and finite)."""
    terms = []
    for cell in cells:
        ratio = cell["ratio"]
        if not (ratio > 0.0 and math.isfinite(ratio)):
            return FAILED_LOSS
        terms.append(math.log(ratio) ** 2)
    return float(np.mean(terms))


@dataclass
class BagTarget:
    """One recorded run as a target."""

    bag: str
    case: RunCase
    position: np.ndarray
    effort: np.ndarray
    indexes: tuple[float, float] | None = None
    """The bag's own (E_τ, L2_deg) as scored, for the report (``None``: not reported)."""
    window: int = SMOOTHING_SAMPLES
    """Samples of the moving average the series are compared through."""
    noise: np.ndarray = field(init=False)
    smoothed_position: np.ndarray = field(init=False)
    smoothed_effort: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.noise = noise_statistic(self.position)
        self.smoothed_position = smoothed(self.position, self.window)
        self.smoothed_effort = smoothed(self.effort, self.window)


@dataclass
class BagObjective:
    """Misfit to recorded runs (see the module docstring)."""

    base_plant: dict[str, Any]
    fit: list[FitParameter]
    targets: list[BagTarget]

    def terms(self, plant: Mapping[str, Any]) -> list[dict[str, Any]]:
        """Per bag ``{bag, position, effort, noise}``: the three parts of its loss. ``position`` and
        ``effort`` are the root mean square over the joints of each joint's misfit
        (``position_per_joint``, ``effort_per_joint``), all on the bag's one scale (the recorded
        motion's, the recorded efforts' RMS over every joint: a joint that barely moves is not
        blown up). The loss is the pooled misfit; the per-joint residuals let the
        identifiability analysis tell one joint's parameter from another's."""
        out = []
        for target in self.targets:
            run = target.case.run(plant)
            m = min(len(run.position), len(target.position))
            q_rec, tau_rec = target.smoothed_position[:m], target.smoothed_effort[:m]
            q_scale = max(float(np.sqrt(np.mean((q_rec - q_rec[0]) ** 2))), 1e-3)
            tau_scale = max(float(np.sqrt(np.mean(tau_rec ** 2))), 1e-3)
            position = np.sqrt(np.mean((smoothed(run.position[:m], target.window) - q_rec) ** 2, axis=0)) / q_scale
            effort = np.sqrt(np.mean((smoothed(run.effort[:m], target.window) - tau_rec) ** 2, axis=0)) / tau_scale
            ours = noise_statistic(run.position[:m])
            both = (ours > 0) & (target.noise > 0)
            noise = float(np.mean(np.log(ours[both] / target.noise[both]) ** 2)) if both.any() else 0.0
            record: dict[str, Any] = {
                "bag": target.bag, "position": float(np.sqrt(np.mean(position ** 2))),
                "effort": float(np.sqrt(np.mean(effort ** 2))), "noise": noise,
                "position_per_joint": position.tolist(), "effort_per_joint": effort.tolist(),
                "targets": [{"metric": f"noise_rad[{j}]", "target": float(t), "ours": float(o),
                             "ratio": float(o / t) if t > 0 else None}
                            for j, (t, o) in enumerate(zip(target.noise, ours))]}
            if target.indexes is not None:
                for metric, t, o in zip(("E_tau", "L2_deg"), target.indexes, run_indexes(run)):
                    record["targets"].append({"metric": metric, "target": t, "ours": o, "ratio": o / t if t else None})
            out.append(record)
        return out

    def residuals(self, x: Sequence[float] | np.ndarray) -> np.ndarray:
        """Per bag and joint the position and effort misfits over ``√n_joints``, then ``√noise``:
        the loss is their sum of squares, per bag ``position² + effort² + noise`` (a failed run:
        every residual ``sqrt(FAILED_LOSS)``)."""
        joints = self.targets[0].position.shape[1] if self.targets else 0
        size = (2 * joints + 1) * len(self.targets)
        try:
            terms = self.terms(candidate_plant(self.base_plant, self.fit, x))
        except (ValueError, ArithmeticError, RuntimeError):
            return np.full(size, math.sqrt(FAILED_LOSS))
        root = math.sqrt(joints)
        out = np.array([v for t in terms
                        for v in (*(p / root for p in t["position_per_joint"]),
                                  *(e / root for e in t["effort_per_joint"]), math.sqrt(t["noise"]))])
        return out if out.size == size and np.all(np.isfinite(out)) else np.full(size, math.sqrt(FAILED_LOSS))

    def __call__(self, x: Sequence[float] | np.ndarray) -> float:
        return float(np.sum(self.residuals(x) ** 2))
