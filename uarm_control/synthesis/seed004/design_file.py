"""Seed 004's design file: writer, reader and the discrete controller (format in docs/seed004.md).

``{"format": "uarm_control-design", "format_version": 1, "seed": "004", "methods": {…},
"feedback": …}``; each method holds its generalized plant, the continuous controller, the Tustin
controller at ``dt``, the recomputed γ, H∞ and H2 norms, the RS/NP/RP peaks, solver and seconds.
Seed 000's format (:mod:`..design_file`) is not touched.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ... import seed004
from ...atomic import atomic_write_text
from ..design_file import DesignFileError
from ..discretize import c2d_tustin, c2d_zoh
from ..lti import SS, is_stable, lft_lower
from ..norms import hinf_norm
from ..reduction import modal_split
from .analysis import Seed004Design, _peaks, default_omega, mu_curves
from .plant import linearized_joint

__all__ = ["FEEDBACK", "seed004_design_to_dict", "finite_json", "write_seed004_design",
           "load_seed004_controller", "Seed004Controller", "sampled_data_stable",
           "residualize_above_nyquist"]

FEEDBACK = "u = K y, y = -q_m (regulation; e = w - q_m for tracking)"
SEED = "004"


def _ss(sys: SS) -> dict:
    return {"A": sys.A.tolist(), "B": sys.B.tolist(), "C": sys.C.tolist(),
            "D": sys.D.tolist(), **({"dt": sys.dt} if sys.dt is not None else {})}


def sampled_data_stable(Kd: SS, k: float) -> bool:
    """The ZOH joint linearised at ``k`` with ``u = K_d(−q_m)`` at ``K_d.dt``: ρ(A_cl) < 1."""
    G = c2d_zoh(linearized_joint(k), Kd.dt)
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


def _method_entry(d: Seed004Design, dt: float) -> dict:
    Kr = residualize_above_nyquist(d.K, dt)
    Kd = c2d_tustin(Kr, dt)
    w = default_omega()
    lo, hi = seed004.TABLE_1["k_low"], seed004.TABLE_1["k_high"]
    return {"generalized_plant": {**_ss(d.gp.P), "partition": d.gp.partition(),
                                  "L": d.gp.L.tolist(), "R": d.gp.R.tolist(),
                                  "state_names": list(d.gp.state_names)},
            "controller": _ss(d.K),
            "sampled_controller": {**_ss(Kr), "order": Kr.nx,
                                   "gamma": hinf_norm(lft_lower(d.gp.P, Kr, 1, 1)),
                                   "ssv": _peaks(mu_curves(d.gp, Kr, w), w),
                                   "note": "K with the modes above pi/dt residualized"},
            "discrete_controller": {**_ss(Kd), "method": "tustin of sampled_controller"},
            "sampled_data_stable": {"k_low": sampled_data_stable(Kd, lo),
                                    "k_high": sampled_data_stable(Kd, hi)},
            "gamma": d.gamma, "hinf_norm": d.gamma, "h2_norm": d.h2_norm,
            "gamma_solver": d.lmi.gamma_solver, "gamma_min_solver": d.lmi.gamma_min,
            "ssv": d.peaks, "order": d.K.nx, "robust_lmi_14d": d.lmi.robust,
            "kappa": d.lmi.kappa, "solver": d.lmi.solver, "status": d.lmi.status,
            "seconds": d.lmi.seconds}


def seed004_design_to_dict(designs: dict[str, Seed004Design], dt: float,
                           slow_pole: float | None) -> dict:
    """The design file's content."""
    return {"format": "uarm_control-design", "format_version": 1, "seed": SEED,
            "methods": {m: _method_entry(d, dt) for m, d in designs.items()},
            "feedback": FEEDBACK, "dt": dt,
            "weights": {"W_P_zeros": list(seed004.W_P_ZEROS), "W_P_gain": seed004.W_P_GAIN,
                        "W_P_poles": [seed004.W_P_POLES[0]] + [slow_pole or 0.001] * 2,
                        "M_S_dB": seed004.M_S_DB, "W_u_dB": seed004.W_U_DB,
                        "W_T_dB": seed004.W_T_DB}}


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
                            dt: float | None = None) -> Seed004Controller:
    """The discrete controller ``method`` of a seed-004 design file.

    Raises
    ------
    DesignFileError
        Missing file, not a seed-004 file, unknown method, or ``dt`` mismatch.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise DesignFileError(f"cannot read seed-004 design file {path}: {exc}") from None
    if data.get("format") != "uarm_control-design" or data.get("seed") != SEED:
        raise DesignFileError(f"{path} is not a seed-004 design file")
    e = data["methods"].get(method)
    if e is None:
        raise DesignFileError(f"method {method!r} not in {path} (has {sorted(data['methods'])})")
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
