"""Seed 004's design file: writer, reader and the discrete controller (format in docs/seed004.md).

``{"format": "uarm_control-design", "format_version": 1, "seed": "004", "methods": {…},
"problem_22": {"attempts": […], "methods": {…}}, "feedback": …}``; each method (problem (14)'s
under ``methods``, problem (22)'s under ``problem_22.methods``) holds its generalized plant, the
continuous controller, the exported order-6 controller and its Tustin image at ``dt``, the
recomputed γ, H∞ and H2 norms, the SSV peaks (complex and real δ), solver and seconds.
Seed 000's format (:mod:`..design_file`) is not touched.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
import scipy.linalg as sla

from ... import seed004
from ...atomic import atomic_write_text
from ..design_file import DesignFileError
from ..discretize import c2d_tustin, c2d_zoh
from ..lti import SS, is_stable, lft_lower
from ..reduction import balanced_residualization, modal_split
from .analysis import Seed004Design, default_omega, loop_norms, ssv_peaks
from .lmi import LmiResult
from .plant import generalized_plant, linearized_joint

__all__ = ["FEEDBACK", "PROBLEMS", "seed004_design_to_dict", "finite_json", "write_seed004_design",
           "load_seed004_controller", "Seed004Controller", "sampled_data_stable",
           "residualize_above_nyquist", "exported_controller", "ExportedController", "problem_22_file_content",
           "designs_from_file"]

FEEDBACK = "u = K y, y = -q_m (regulation; e = w - q_m for tracking)"
SEED = "004"
#: the problems a design file can hold: (14) under ``methods``, (22) under ``problem_22.methods``
PROBLEMS = ("14", "22")


def _ss(sys: SS) -> dict:
    return {"A": sys.A.tolist(), "B": sys.B.tolist(), "C": sys.C.tolist(),
            "D": sys.D.tolist(), **({"dt": sys.dt} if sys.dt is not None else {})}


def sampled_data_stable(Kd: SS, k: float) -> bool:
    """The ZOH joint linearised at ``k`` with ``u = K_d(−q_m)`` at ``K_d.dt``: ρ(A_cl) < 1."""
    G = c2d_zoh(linearized_joint(k), cast(float, Kd.dt))     # Kd is discrete
    P = SS(G.A, G.B, -G.C, np.zeros((1, 1)), Kd.dt)     # y = −q_m
    return is_stable(lft_lower(P, Kd, 1, 1))


def residualize_above_nyquist(K: SS, dt: float) -> SS:
    """``K`` with its modes faster than ``π/dt`` residualized (``ẋ_f = 0``; DC gain kept).

    The full-order ``K`` has a real pole near −9.5·10³ rad/s and ``D_K ≈ −27``; its Tustin
    image at 1 ms destabilises the sampled loop (a pole at ``z ≈ −1.2``). Residualizing that
    mode gives order 6 (the seed's ``n_K``) and a sampled loop that is stable (docs/seed004.md).
    """
    Ks, Kf = modal_split(K, np.pi / dt)
    if Kf.nx == 0:
        return K
    return SS(Ks.A, Ks.B, Ks.C, Ks.D + Kf.D - Kf.C @ np.linalg.solve(Kf.A, Kf.B))


@dataclass(frozen=True)
class ExportedController:
    """The exported continuous controller and how it was obtained from ``K = K̃ W_I``."""

    K: SS
    removed_fast: int
    """Modes above ``π/dt`` residualized."""
    removed_cancelled: int
    """States of ``K_z`` removed by balanced residualization (the cancellations of ``W_I``'s zeros)."""
    bound: float
    """A-priori bound ``2 Σ σ_i`` of the removed Hankel singular values of ``K_z``."""
    band_hsv: tuple[float, ...]
    """The Hankel singular values of ``K_z`` (after the fast modes)."""


def exported_controller(K_tilde: SS, W_I: SS | None, dt: float) -> ExportedController:
    """The controller the design file exports from ``K = K̃ W_I``: ``W_I``'s states kept exactly,
    ``K̃``'s modes above ``π/dt`` residualized (:func:`residualize_above_nyquist`) and the ``n(W_I)``
    near pole–zero cancellations removed.

    ``K̃`` is full order for the synthesis plant, whose ``W_I`` states are shared; ``K = K̃ W_I`` then
    has ``n(W_I)`` more states than a full-order controller of ``augw``'s plant, and ``K̃`` cancels
    ``W_I``'s zeros (−5, −15) with poles of its own (measured within 0.3 %). With ``K̃``'s states
    shifted by the solution ``X`` of ``Ã X − X A_I = B̃ C_I``, ``K = K_I + K_z``: ``K_I`` has
    ``W_I``'s ``(A_I, B_I)`` untouched (a double pole at −0.001, a Jordan block any similarity
    would perturb by ~√ε: 0.5 % of K(0) measured), ``K_z`` has ``K̃``'s poles. ``K_z`` loses its modes
    above ``π/dt`` and then, by balanced residualization, its ``n(W_I)`` smallest Hankel singular
    values (the cancelled modes, DC gain kept).
    """
    if W_I is None or W_I.nx == 0:
        Kr = residualize_above_nyquist(K_tilde, dt)
        return ExportedController(Kr, K_tilde.nx - Kr.nx, 0, 0.0, ())
    At, Bt, Ct, Dt = K_tilde.A, K_tilde.B, K_tilde.C, K_tilde.D
    X = sla.solve_sylvester(At, -W_I.A, Bt @ W_I.C)
    K_I = SS(W_I.A, W_I.B, Dt @ W_I.C - Ct @ X, np.zeros_like(Dt))
    K_z = SS(At, Bt @ W_I.D + X @ W_I.B, Ct, Dt @ W_I.D)
    K_zr = residualize_above_nyquist(K_z, dt)
    removed_fast = K_z.nx - K_zr.nx
    n_cancel = min(W_I.nx, K_zr.nx)
    Kb, hsv, bound = balanced_residualization(K_zr, K_zr.nx - n_cancel)
    Ke = SS(np.block([[K_I.A, np.zeros((K_I.nx, Kb.nx))], [np.zeros((Kb.nx, K_I.nx)), Kb.A]]),
            np.vstack([K_I.B, Kb.B]), np.hstack([K_I.C, Kb.C]), Kb.D)
    return ExportedController(Ke, removed_fast, n_cancel, bound, tuple(float(x) for x in hsv))


def _controller_record(d: Seed004Design, K: SS, w: np.ndarray) -> dict:
    """γ, the rows' norms and the SSV peaks of a controller ``K`` on ``d``'s plant."""
    gamma, rows = loop_norms(d.gp, K)
    return {"gamma": gamma, "ssv": ssv_peaks(d.gp, K, w), "channels": rows}


def _method_entry(d: Seed004Design, dt: float) -> dict:
    ex = exported_controller(d.lmi.K_tilde, d.gp.weights.W_I, dt)
    Kr = ex.K
    Kd = c2d_tustin(Kr, dt)
    w = default_omega()
    lo, hi = seed004.TABLE_1["k_low"], seed004.TABLE_1["k_high"]
    return {"generalized_plant": {**_ss(d.gp.P), "partition": d.gp.partition(),
                                  "L": d.gp.L.tolist(), "R": d.gp.R.tolist(),
                                  "state_names": list(d.gp.state_names)},
            "controller": _ss(d.K), "controller_tilde": _ss(d.lmi.K_tilde),
            "sampled_controller": {**_ss(Kr), "order": Kr.nx, **_controller_record(d, Kr, w),
                                   "removed_fast": ex.removed_fast, "removed_cancelled": ex.removed_cancelled,
                                   "reduction_bound": ex.bound, "band_hsv": list(ex.band_hsv),
                                   "note": "K with the modes above pi/dt and the cancellations of W_I's zeros "
                                           "residualized"},
            "discrete_controller": {**_ss(Kd), "method": "tustin of sampled_controller"},
            "sampled_data_stable": {"k_low": sampled_data_stable(Kd, lo),
                                    "k_high": sampled_data_stable(Kd, hi)},
            "gamma": d.gamma, "hinf_norm": d.gamma, "h2_norm": d.h2_norm, "channels": d.channels,
            "gamma_solver": d.lmi.gamma_solver, "gamma_min_solver": d.lmi.gamma_min,
            "ssv": d.peaks, "order": d.K.nx, "robust_lmi_14d": d.lmi.robust, "problem": d.problem,
            "formulation": d.lmi.formulation, "kappa": d.lmi.kappa, "solver": d.lmi.solver,
            "status": d.lmi.status, "max_pole_real": d.lmi.max_pole_real, "seconds": d.lmi.seconds}


def seed004_design_to_dict(designs: dict[str, Seed004Design], dt: float,
                           slow_pole: float | None = None,
                           problem_22: tuple[list[dict], dict[str, Seed004Design]] | None = None) -> dict:
    """The design file's content: problem (14)'s ``designs`` under ``methods`` and, if given,
    problem (22)'s ``(attempts, designs)`` (:func:`.analysis.design_problem_22`) under
    ``problem_22``."""
    data = {"format": "uarm_control-design", "format_version": 1, "seed": SEED,
            "methods": {m: _method_entry(d, dt) for m, d in designs.items()},
            "feedback": FEEDBACK, "dt": dt,
            "weights": {"W_P_zeros": list(seed004.W_P_ZEROS), "W_P_gain": seed004.W_P_GAIN,
                        "W_P_poles": [seed004.W_P_POLES[0]] + [slow_pole or seed004.W_P_POLES[1]] * 2,
                        "M_S_dB": seed004.M_S_DB, "W_u_dB": seed004.W_U_DB,
                        "W_T_dB": seed004.W_T_DB}}
    if problem_22 is not None:
        attempts, solved = problem_22
        data["problem_22"] = {"attempts": attempts,
                              "methods": {m: _method_entry(d, dt) for m, d in solved.items()}}
    return data


def _ss_from(d: dict) -> SS:
    return SS(np.asarray(d["A"], float), np.asarray(d["B"], float), np.asarray(d["C"], float),
              np.asarray(d["D"], float))


def _design_from_entry(method: str, e: dict, gp) -> Seed004Design:
    lmi = LmiResult(K=_ss_from(e["controller"]), K_tilde=_ss_from(e["controller_tilde"]),
                    max_pole_real=e["max_pole_real"], gamma_solver=e["gamma_solver"],
                    gamma_min=e["gamma_min_solver"], status=e["status"], solver=e["solver"],
                    seconds=e["seconds"], robust=e["robust_lmi_14d"], formulation=e["formulation"],
                    kappa=e["kappa"])
    return Seed004Design(method, gp, lmi, gamma=e["gamma"], h2_norm=e["h2_norm"], channels=e["channels"],
                         peaks=e["ssv"], problem=e["problem"])


def designs_from_file(data: dict) -> tuple[dict[str, Seed004Design], tuple[list[dict], dict[str, Seed004Design]]]:
    """Problem (14)'s designs and problem (22)'s ``(attempts, designs)`` back from a design file's
    content (:func:`seed004_design_to_dict`), on the seed's generalized plant.

    Raises
    ------
    DesignFileError
        Not a seed-004 file of this format, or its plant is not the seed's.
    """
    if data.get("format") != "uarm_control-design" or data.get("seed") != SEED or "problem_22" not in data:
        raise DesignFileError("not a seed-004 design file with problem (22) (design --seed 004 --json PATH)")
    gp = generalized_plant()
    try:
        for e in [*data["methods"].values(), *data["problem_22"]["methods"].values()]:
            if not np.allclose(np.asarray(e["generalized_plant"]["A"], float), gp.P.A, rtol=1e-12, atol=1e-12):
                raise DesignFileError("the design file's generalized plant is not the seed's")
        d14 = {m: _design_from_entry(m, e, gp) for m, e in data["methods"].items()}
        d22 = {m: _design_from_entry(m, e, gp) for m, e in data["problem_22"]["methods"].items()}
    except (KeyError, ValueError, TypeError) as exc:
        raise DesignFileError(f"incomplete seed-004 design file: {exc}") from None
    return d14, (data["problem_22"]["attempts"], d22)


def problem_22_file_content(data: dict) -> dict:
    """A design file whose ``methods`` are problem (22)'s (for the laws, which read ``methods``)."""
    out = {k: v for k, v in data.items() if k != "problem_22"}
    out["methods"] = data["problem_22"]["methods"]
    out["problem"] = "22"
    return out


def finite_json(o):
    """``o`` with every non-finite float replaced by ``None`` (JSON has no inf or NaN)."""
    if isinstance(o, dict):
        return {k: finite_json(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [finite_json(v) for v in o]
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def write_seed004_design(path: str | os.PathLike, data: dict) -> Path:
    """Write ``data`` atomically as JSON (non-finite numbers → ``null``)."""
    path = Path(path)
    atomic_write_text(path, json.dumps(finite_json(data), indent=1) + "\n")
    return path


@dataclass(frozen=True)
class Seed004Controller:
    """``x[k+1] = A x[k] + B y[k]``, ``u[k] = C x[k] + D y[k]``; ``y = −q_m`` (rad), ``u`` the
    motor torque (N·m) (``y = w − q_m`` when tracking a reference ``w``)."""

    method: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    gamma: float

    def initial_state(self) -> np.ndarray:
        """``x[0] = 0``."""
        return np.zeros(self.A.shape[0])

    def step(self, x: np.ndarray, y) -> tuple[np.ndarray, np.ndarray]:
        """One sample: ``(u[k], x[k+1])``."""
        y = np.asarray(y, float).reshape(1)
        return self.C @ x + self.D @ y, self.A @ x + self.B @ y


def load_seed004_controller(path: str | os.PathLike, method: str,
                            dt: float | None = None, problem: str = "14") -> Seed004Controller:
    """The discrete controller ``method`` of problem ``problem`` (``"14"``/``"22"``) of a seed-004
    design file.

    Raises
    ------
    DesignFileError
        Missing file, not a seed-004 file, unknown problem or method, or ``dt`` mismatch.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise DesignFileError(f"cannot read seed-004 design file {path}: {exc}") from None
    if data.get("format") != "uarm_control-design" or data.get("seed") != SEED:
        raise DesignFileError(f"{path} is not a seed-004 design file")
    if problem not in PROBLEMS:
        raise DesignFileError(f"problem must be one of {PROBLEMS}, got {problem!r}")
    methods = data["methods"] if problem == "14" else data.get("problem_22", {}).get("methods", {})
    e = methods.get(method)
    if e is None:
        raise DesignFileError(f"method {method!r} of problem ({problem}) not in {path} (has {sorted(methods)})")
    K = e["discrete_controller"]
    if dt is not None and not math.isclose(float(K["dt"]), dt, rel_tol=1e-9):
        raise DesignFileError(f"{method!r} was discretised for dt = {K['dt']} s, not {dt} s: "
                              f"run 'design --seed 004 --dt {dt}'")
    n = len(K["A"])
    A = np.asarray(K["A"], float).reshape(n, n)
    return Seed004Controller(method, A, np.asarray(K["B"], float).reshape(n, 1),
                             np.asarray(K["C"], float).reshape(1, n),
                             np.asarray(K["D"], float).reshape(1, 1), float(K["dt"]),
                             float(e["gamma"]))
