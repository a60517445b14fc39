"""The design file of ``INTERFACES.md`` (``design --json PATH``): writer, reader, typed loader.

Layout (JSON, matrices as nested lists, row-major)::

    {
      "format": "uarm_control-design", "format_version": 1,
      "dt": 0.001, "sign_convention": {...}, "versions": {...}, "options": {...},
      "timings_s": {...},
      "phases": {
        "1": {"phase": 1, "controlled_joints": ["joint2"], "actuated_joints": ["joint1"],
              "parameters": {Kp, Kv, Ms, wb, eps, Mu, wbc, eps1, ...},
              "plant": {A, B, C, D, partition}, "discrete_plant": {A, B, C, D, dt, partition},
              "methods": {
                "h2" | "hinf" | "h2hinf" | "mu": {
                  "plant": {A, B, C, D, partition},          # generalized plant used
                  "controller": {A, B, C, D},                # continuous controller
                  "discrete_controller": {A, B, C, D, dt},   # the one the node runs
                  "gamma": float | null,                     # null for h2
                  "hinf_norm": float, "h2_norm": float,      # achieved, sampled-data loop
                  "mu_peaks": [...],                         # mu only
                  "continuous": {...}, "sampled_data": {...}, "digital": {...},
                  "details": {...}, "synthesis_plant": {...}, "timing_s": {...}}}},
        "2": {...}}}

The controller loads its controllers with :func:`load_discrete_controller`, which checks the file
and returns a :class:`DiscreteController` of plain numpy matrices; the law runs it with
:class:`uarm_control.laws.robust.DiscreteControllerRunner`.
"""
# Size (~450 lines, over the ~400 guideline): the design file's format is kept in one module as the
# architecture asks — writer, reader, validator, the typed loader of the controllers it holds and
# the check that each stabilizes its stored plant.
from __future__ import annotations

import json
import math
import os
import platform
from dataclasses import asdict, dataclass, field
from importlib.metadata import version
from pathlib import Path

import numpy as np

from ..atomic import atomic_write_text
from ..contract import H2, H2HINF, MU, UARM_JOINTS
from ..errors import UarmError
from .lti import SS, lft_lower

__all__ = ["FORMAT", "FORMAT_VERSION", "SIGN_CONVENTION", "DesignFileError",
           "design_to_dict", "design_file_text", "write_design_file", "read_design_file", "validate_design",
           "DiscreteController", "load_discrete_controller", "design_gains",
           "available_controllers", "CONTRACT_METHOD_KEYS", "PHASE_JOINTS"]

FORMAT = "uarm_control-design"
FORMAT_VERSION = 1

#: keys every method entry carries (INTERFACES.md, "Design file")
CONTRACT_METHOD_KEYS = ("plant", "controller", "discrete_controller", "gamma", "hinf_norm",
                        "h2_norm")

#: joints whose error is measured (``controlled``) and joints that get torques (``actuated``)
J1, J2, J3 = UARM_JOINTS
PHASE_JOINTS = {1: dict(controlled=[J2], actuated=[J1]),
                2: dict(controlled=[J1, J3], actuated=[J1, J3])}

SIGN_CONVENTION = {
    "y": "controller input: tracking error of the controlled joints, y = e = q_d - q (rad), "
         "in the order of 'controlled_joints' (the plant also adds w2 to it)",
    "u": "controller output: enters the error dynamics as e_ddot = -Kp e - Kv e_dot + u (+ w1)",
    "loop": "u = K y, positive feedback (closed loop F_l(P, K) = P11 + P12 K (I - P22 K)^-1 "
            "P21, no minus sign)",
    "computed_torque": "with tau' = qdd_d + Kv e_dot + Kp e + v (seed 000 eq. 5 plus the "
                       "robust term) the ideal loop gives e_ddot = -Kp e - Kv e_dot - v, so the "
                       "robust term is v = -u",
    "discrete_update": "x[k+1] = A x[k] + B y[k]; u[k] = C x[k] + D y[k]; y[k] sampled at t_k, "
                       "u[k] applied (zero-order hold) on [t_k, t_k + dt); x[0] = 0",
}


class DesignFileError(UarmError, ValueError):
    """The design file is missing, malformed or does not follow the contract."""


def _f(x):
    """JSON-safe float (inf/nan become strings, numpy scalars become floats)."""
    if x is None:
        return None
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else str(x)
    return x


def _clean(obj):
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    return _f(obj)


def _versions() -> dict:
    out: dict[str, str | None] = {"python": platform.python_version()}
    for mod in ("numpy", "scipy", "control", "slycot", "cvxpy"):
        try:
            out[mod] = __import__(mod).__version__
        except Exception:  # noqa: BLE001 - informative only
            out[mod] = None
    try:
        out["uarm_control"] = version("uarm_control")
    except Exception:  # noqa: BLE001
        out["uarm_control"] = "source tree"
    return out


def _ssd(sys, dt=None) -> dict:
    d = {k: np.asarray(getattr(sys, k), float).tolist() for k in "ABCD"}
    if dt is not None:
        d["dt"] = float(dt)
    return d


def _method_entry(md, pdict: dict) -> dict:
    """The design file's entry of one :class:`~uarm_control.synthesis.pipeline.MethodDesign`."""
    m, sd = md.method, md.sampled
    entry = dict(
        method=m, phase=md.phase,
        plant=pdict,
        controller=_ssd(md.K),
        discrete_controller=_ssd(md.Kd, md.Kd.dt),
        gamma=md.exported_gamma,
        hinf_norm=sd.hinf,
        h2_norm=sd.h2,
        continuous=dict(md.continuous.as_dict(), gamma=md.gamma),
        sampled_data=dict(stable=sd.stable, spectral_radius=sd.spectral_radius,
                          hinf_norm=sd.hinf, hinf_frequency=sd.hinf_frequency, h2_norm=sd.h2,
                          plant="discrete_plant of this phase",
                          h2_definition="sqrt(sum_{k>=1} ||g_k||_F^2 / dt), g_k the "
                                        "closed-loop pulse response (strictly proper "
                                        "part, ZOH-held unit white noise)"),
        digital=md.digital.as_dict(), details=md.details.as_dict(),
        synthesis_plant=md.synthesis_plant.as_dict(),
        timing_s=md.seconds.as_dict(),
        norm_definitions=dict(
            hinf_norm="sup over frequency of the largest singular value of the "
                      "closed loop w = [w1, w2] -> z = [z1, z2]",
            h2_norm="H2 norm of the strictly proper part of the closed loop (the "
                    "full H2 norm is infinite: W_e has a direct feedthrough)"))
    if m == MU:
        if md.digital.route == "direct-discrete":
            entry["mu_peaks"] = md.digital.direct.details.mu_peaks
        else:
            entry["mu_peaks"] = md.details.mu_peaks
        entry["continuous"]["mu_peaks"] = md.details.mu_peaks
    if m == H2HINF:
        entry["gamma_channel"] = md.details.gamma_channel
    return entry


def design_to_dict(designs: dict, opts, total_seconds: float | None = None) -> dict:
    """JSON-ready dictionary of :func:`~uarm_control.synthesis.pipeline.design_all` results."""
    phases = {}
    timings: dict[str, dict] = {}
    for ph, pd in designs.items():
        plant = pd.plant
        dplant = pd.discrete_plant
        pdict = dict(A=plant.A.tolist(), B=plant.B.tolist(), C=plant.C.tolist(),
                     D=plant.D.tolist(), partition=plant.partition(),
                     state_names=list(plant.state_names),
                     inputs=[f"w1_{i+1}" for i in range(plant.nw1)]
                     + [f"w2_{i+1}" for i in range(plant.nw2)]
                     + [f"u_{i+1}" for i in range(plant.nu)],
                     outputs=[f"z1_{i+1}" for i in range(plant.nz1)]
                     + [f"z2_{i+1}" for i in range(plant.nz2)]
                     + [f"y_{i+1}" for i in range(plant.ny)])
        ddict = dict(A=dplant.A.tolist(), B=dplant.B.tolist(), C=dplant.C.tolist(),
                     D=dplant.D.tolist(), dt=float(dplant.dt), partition=dplant.partition(),
                     state_names=list(dplant.state_names),
                     note="W_Delta residualised to W_Delta(0) = 1/M_u, then zero-order hold "
                          "on all inputs")
        methods = {}
        timings[str(ph)] = {}
        for m, md in pd.methods.items():
            entry = _method_entry(md, pdict)
            methods[m] = entry
            timings[str(ph)][m] = md.seconds.as_dict()
        phases[str(ph)] = dict(
            phase=ph, n=plant.nu,
            controlled_joints=PHASE_JOINTS[ph]["controlled"],
            actuated_joints=PHASE_JOINTS[ph]["actuated"],
            parameters=pd.params.as_dict(),
            weights=dict(
                W_e="diag(F_e), F_e(s) = (s/Ms + wb)/(s + wb eps)",
                W_Delta="diag(F_Delta), F_Delta(s) = (s + wbc/Mu)/(eps1 s + wbc)",
                realisation="controllable canonical (B = 1) per channel"),
            plant=pdict, discrete_plant=ddict, methods=methods, notes=pd.notes,
            seconds=pd.seconds)
    out = dict(format=FORMAT, format_version=FORMAT_VERSION,
               generator="uarm_control.cli.design", dt=float(opts.dt),
               sign_convention=SIGN_CONVENTION, options=asdict(opts), versions=_versions(),
               timings_s=dict(per_method=timings, total=total_seconds), phases=phases)
    return _clean(out)


def design_file_text(data: dict) -> str:
    """The design file's text of ``data`` (see :func:`design_to_dict`), validated first."""
    validate_design(data)
    return json.dumps(data, indent=1, allow_nan=False) + "\n"


def write_design_file(path: str | os.PathLike, data: dict) -> Path:
    """Write ``data`` (see :func:`design_to_dict`) atomically (:func:`~uarm_control.atomic.atomic_write_text`).

    A reader never sees a half-written file; on any error the previous file is untouched.
    """
    path = Path(path)
    text = design_file_text(data)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text)
    return path


def validate_design(data: dict) -> None:
    """Check the contract keys and matrix shapes; raise :class:`DesignFileError` if not met."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise DesignFileError(f"not a {FORMAT} file (format = "
                              f"{data.get('format') if isinstance(data, dict) else None!r})")
    if data.get("format_version") != FORMAT_VERSION:
        raise DesignFileError(f"unsupported format_version {data.get('format_version')!r}")
    phases = data.get("phases")
    if not isinstance(phases, dict) or not phases:
        raise DesignFileError("no phases in the design file")
    for ph, pdat in phases.items():
        for m, e in pdat.get("methods", {}).items():
            where = f"phase {ph}, method {m}"
            missing = [k for k in CONTRACT_METHOD_KEYS if k not in e]
            if m == MU and "mu_peaks" not in e:
                missing.append("mu_peaks")
            if missing:
                raise DesignFileError(f"{where}: missing keys {missing}")
            for key in ("controller", "discrete_controller", "plant"):
                _check_ss(e[key], f"{where}, {key}")
            if "dt" not in e["discrete_controller"]:
                raise DesignFileError(f"{where}: discrete_controller has no dt")
            if "partition" not in e["plant"]:
                raise DesignFileError(f"{where}: plant has no partition sizes")
            part = e["plant"]["partition"]
            K = e["discrete_controller"]
            nyk = len(K["D"][0])
            nuk = len(K["D"])
            if nyk != part["ny"] or nuk != part["nu"]:
                raise DesignFileError(f"{where}: controller is {nuk}x{nyk}, plant needs "
                                      f"{part['nu']}x{part['ny']}")
            if m == H2 and e["gamma"] is not None:
                raise DesignFileError(f"{where}: gamma must be null for h2")


def _check_ss(d: dict, where: str) -> None:
    for k in "ABCD":
        if k not in d:
            raise DesignFileError(f"{where}: missing matrix {k}")
    try:
        D = np.asarray(d["D"], float)
        if D.ndim != 2:
            raise DesignFileError(f"{where}: D must be a matrix")
        p, m = D.shape
        n = len(d["A"])
        A, B, C = _mat(d["A"], (n, n)), _mat(d["B"], (n, m)), _mat(d["C"], (p, n))
    except (ValueError, TypeError) as exc:
        raise DesignFileError(f"{where}: inconsistent dimensions ({exc})") from None
    if not all(np.isfinite(M).all() for M in (A, B, C, D)):
        raise DesignFileError(f"{where}: non-finite entries")


def read_design_file(path: str | os.PathLike) -> dict:
    """Read and validate a design file.

    Raises
    ------
    DesignFileError
        File missing, not JSON, or not following the contract.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DesignFileError(f"design file {path} does not exist (run 'design --json "
                              f"{path}')") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DesignFileError(f"design file {path} cannot be read: {exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DesignFileError(f"design file {path} is not valid JSON: {exc}") from None
    validate_design(data)
    return data


def _mat(rows, shape) -> np.ndarray:
    if shape[0] == 0 or shape[1] == 0:
        return np.zeros(shape)
    return np.asarray(rows, float).reshape(shape)


@dataclass(frozen=True)
class DiscreteController:
    """A discrete controller of the design file, ready to run.

    ``x[k+1] = A x[k] + B y[k]``, ``u[k] = C x[k] + D y[k]`` with ``y = e = q_d − q`` (rad) of
    :attr:`controlled_joints` and ``u`` entering as ``ë = −Kp e − Kv ė + u``; the computed-torque
    correction is ``v = −u`` (``τ' = q̈_d + Kv ė + Kp e + v``).
    """

    phase: int
    method: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    Kp: np.ndarray
    Kv: np.ndarray
    controlled_joints: tuple[str, ...]
    actuated_joints: tuple[str, ...]
    gamma: float | None
    hinf_norm: float
    h2_norm: float
    info: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def order(self) -> int:
        """Number of controller states."""
        return self.A.shape[0]

    @property
    def n(self) -> int:
        """Number of controlled joints."""
        return self.D.shape[1]

    def initial_state(self) -> np.ndarray:
        """``x[0] = 0``."""
        return np.zeros(self.order)

    def step(self, x: np.ndarray, y) -> tuple[np.ndarray, np.ndarray]:
        """One sample: ``(u[k], x[k+1])`` from ``x[k]`` and ``y[k]``."""
        y = np.asarray(y, float).reshape(self.n)
        u = self.C @ x + self.D @ y
        return u, self.A @ x + self.B @ y


def _check_closed_loop(pdat: dict, A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, dt: float,
                       phase: int, method: str) -> None:
    """Refuse a controller that does not stabilize the discrete design plant stored beside it."""
    stored = pdat.get("discrete_plant")
    if not stored:
        return  # an older file without it: the node's own checks remain
    part = stored["partition"]
    ny, nu, nx = int(part["ny"]), int(part["nu"]), int(part.get("nx", len(stored["A"])))
    nw = len(stored["B"][0]) - nu if stored["B"] else 0
    nz = len(stored["C"]) - ny
    P = SS(_mat(stored["A"], (nx, nx)), _mat(stored["B"], (nx, nw + nu)), _mat(stored["C"], (nz + ny, nx)),
           _mat(stored["D"], (nz + ny, nw + nu)), float(stored.get("dt", dt)))
    K = SS(A, B, C, D, dt)
    try:
        loop = lft_lower(P, K, ny, nu)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise DesignFileError(f"controller {method!r} phase {phase}: cannot close the loop with the stored "
                              f"plant: {exc}") from None
    radius = float(np.max(np.abs(np.linalg.eigvals(loop.A)))) if loop.A.size else 0.0
    if not radius < 1.0:
        raise DesignFileError(f"controller {method!r} phase {phase} does not stabilize its stored discrete plant "
                              f"(closed-loop spectral radius {radius:.4g} >= 1): refusing to run it")


def design_gains(path: str | os.PathLike) -> dict[int, tuple[list[float], list[float]]]:
    """``{phase: (Kp, Kv)}``: the computed-torque gains each phase's controllers were designed for.

    Raises
    ------
    DesignFileError
        As :func:`read_design_file`.
    """
    phases = read_design_file(path)["phases"]
    return {int(ph): (p["parameters"]["Kp"], p["parameters"]["Kv"]) for ph, p in sorted(phases.items())}


def available_controllers(path: str | os.PathLike) -> list[tuple[int, str]]:
    """``(phase, method)`` pairs present in a design file."""
    data = read_design_file(path)
    return [(int(ph), m) for ph, p in sorted(data["phases"].items())
            for m in p.get("methods", {})]


def load_discrete_controller(path: str | os.PathLike | dict, phase: int, method: str,
                             dt: float | None = None) -> DiscreteController:
    """Load the discrete controller of ``phase`` and ``method`` from a design file.

    Parameters
    ----------
    path : path or dict
        Design file (or its already-read content).
    phase : {1, 2}
    method : {'h2', 'hinf', 'h2hinf', 'mu'}
    dt : float, optional
        Expected control period; a mismatch raises (the controller is only valid at its own
        sampling period).

    Raises
    ------
    DesignFileError
        Missing phase/method, bad matrices, or ``dt`` mismatch.
    """
    data = path if isinstance(path, dict) else read_design_file(path)
    if isinstance(path, dict):
        validate_design(data)
    pdat = data["phases"].get(str(phase))
    if pdat is None:
        raise DesignFileError(f"phase {phase} not in the design file (has {sorted(data['phases'])})")
    e = pdat["methods"].get(method)
    if e is None:
        raise DesignFileError(f"method {method!r} not designed for phase {phase} (has {sorted(pdat['methods'])})")
    K = e["discrete_controller"]
    D = np.asarray(K["D"], float)
    n = len(K["A"])
    A = _mat(K["A"], (n, n))
    B = _mat(K["B"], (n, D.shape[1]))
    C = _mat(K["C"], (D.shape[0], n))
    kdt = float(K["dt"])
    if dt is not None and not math.isclose(kdt, dt, rel_tol=1e-9):
        raise DesignFileError(f"controller {method!r} phase {phase} was designed for "
                              f"dt = {kdt} s, the node runs at {dt} s: run "
                              f"'design --dt {dt}'")
    _check_closed_loop(pdat, A, B, C, D, kdt, phase, method)
    par = pdat["parameters"]
    g = e["gamma"]
    return DiscreteController(
        phase=int(phase), method=method, A=A, B=B, C=C, D=D, dt=kdt,
        Kp=np.asarray(par["Kp"], float), Kv=np.asarray(par["Kv"], float),
        controlled_joints=tuple(pdat["controlled_joints"]),
        actuated_joints=tuple(pdat["actuated_joints"]),
        gamma=None if g is None else float(g), hinf_norm=float(e["hinf_norm"]),
        h2_norm=float(e["h2_norm"]),
        info=dict(sign_convention=data.get("sign_convention"), route=e["digital"]["route"]))
