"""What is fitted: plant parameters (or some joints of a per-joint one), their bounds and scale.

``--fit friction_coulomb[0,2],friction_coulomb[1],encoder_noise`` fits three numbers: one Coulomb
level shared by joints 1 and 3, one for joint 2, and the encoder noise. A per-joint parameter named
without joints fits one value shared by every joint — the default for identical joint modules
(:data:`PHYSICAL_FIT`). ``friction_breakaway_ratio`` is ``F_s / F_c ≥ 1``, written into
``friction_static`` after the Coulomb levels are set. Every range has its reason (:data:`BOUNDS`).
"""
from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["BOUNDS", "Bound", "BREAKAWAY_RATIO", "DERIVED", "FitParameter", "parse_fit", "PHYSICAL_FIT"]


@dataclass(frozen=True)
class Bound:
    """A parameter's search range, its scale (``log``, ``linear``, ``integer``) and why."""

    lower: float
    upper: float
    scale: str
    reason: str


#: ``F_s / F_c``: the break-away level as a multiple of the Coulomb level (a joint's static
#: friction is at least its sliding friction). Fitted instead of an absolute ``friction_static``,
#: which below ``friction_coulomb`` has no effect at all; it writes ``friction_static``.
BREAKAWAY_RATIO = "friction_breakaway_ratio"

#: Default search range per parameter (docs/assumptions.md, C2). The UArm II's three joints are
#: identical motor-and-brake modules (seed 000, §2): a 2 N·m geared DC joint.
BOUNDS: dict[str, Bound] = {
    "friction_viscous": Bound(1e-5, 0.02, "log", "a geared joint's viscous term: ≤ 1 % of 2 N·m at 1 rad/s"),
    "friction_coulomb": Bound(2e-3, 0.2, "log", "0.1–10 % of the joint's 2 N·m torque limit: geared servo joints"),
    BREAKAWAY_RATIO: Bound(1.0, 2.0, "linear", "static friction 1–2 × Coulomb (Armstrong-Hélouvry et al. 1994)"),
    "friction_static": Bound(1e-4, 0.5, "log", "absolute break-away level; below Coulomb it has no effect"),
    "friction_stribeck_velocity": Bound(1e-3, 0.1, "log", "Stribeck speeds of lubricated gears: 1e-3–0.1 rad/s"),
    "amplifier_deadzone": Bound(1e-4, 0.2, "log", "up to 10 % of the torque limit"),
    "encoder_noise": Bound(1e-6, 2e-3, "log", "electrical noise of an incremental or resolver reading"),
    "encoder_resolution": Bound(1e-4, 1e-2, "log", "600–60 000 counts per joint revolution"),
    "actuator_time_constant": Bound(1e-4, 0.05, "log", "a current-controlled DC drive's torque lag"),
    "command_delay": Bound(0, 20, "integer", "whole periods of transport delay, up to 20 ms"),
    "payload_mass": Bound(0.0, 0.1, "linear", "the seed names no payload: at most a sensor or a clamp, 0.1 kg"),
    "brake_engage_delay": Bound(0.0, 0.1, "linear", "electromagnetic brakes act in 5–100 ms"),
    "brake_release_delay": Bound(0.0, 0.1, "linear", "electromagnetic brakes act in 5–100 ms"),
    "velocity_cutoff_hz": Bound(5.0, 500.0, "log", "the velocity filter of the rig's electronics"),
}

#: Parameters written from others (applied after them): name -> the parameter they follow.
DERIVED = {BREAKAWAY_RATIO: "friction_coulomb"}

#: The default ``--fit``: one number per physical thing of three identical joint modules (their
#: friction shared), and the sensor.
PHYSICAL_FIT = ("friction_coulomb,friction_breakaway_ratio,friction_stribeck_velocity,friction_viscous,"
                "encoder_resolution,encoder_noise,payload_mass")

_SPEC = re.compile(r"^\s*([a-z_]+)\s*(?:\[([0-9,\s]+)\])?\s*$")


@dataclass(frozen=True)
class FitParameter:
    """One fitted number: plant parameter ``name`` (at ``joints`` if it is per joint)."""

    name: str
    joints: tuple[int, ...] | None
    lower: float
    upper: float
    scale: str
    reason: str = ""

    @property
    def label(self) -> str:
        return self.name if self.joints is None else f"{self.name}[{','.join(map(str, self.joints))}]"

    def to_unit(self, value: float) -> float:
        """The optimizer's coordinate of ``value`` (log10 for a log scale)."""
        value = min(max(value, self.lower), self.upper)
        return math.log10(max(value, self.lower)) if self.scale == "log" else float(value)

    def from_unit(self, x: float) -> float:
        value = 10.0 ** x if self.scale == "log" else float(x)
        return float(round(value)) if self.scale == "integer" else value

    @property
    def unit_bounds(self) -> tuple[float, float]:
        return (self.to_unit(self.lower), self.to_unit(self.upper))

    @property
    def derived(self) -> bool:
        """Whether it is written from another parameter (and so applied after the others)."""
        return self.name in DERIVED

    def current(self, plant: Mapping[str, Any]) -> float:
        """The value in a plant parameter set (the first fitted joint's for a per-joint one)."""
        if self.name == BREAKAWAY_RATIO:
            j = self.joints[0] if self.joints else 0
            coulomb = float(plant["friction_coulomb"][j])
            return max(1.0, float(plant["friction_static"][j]) / coulomb) if coulomb > 0.0 else 1.0
        value = plant[self.name]
        return float(value[self.joints[0]] if self.joints is not None else value)

    def apply(self, plant: dict[str, Any], value: float) -> None:
        """Write ``value`` into ``plant`` (in place; a break-away ratio after the Coulomb levels)."""
        if self.name == BREAKAWAY_RATIO:
            static = [float(v) for v in plant["friction_static"]]
            for j in self.joints or range(len(static)):
                static[j] = float(value) * float(plant["friction_coulomb"][j])
            plant["friction_static"] = static
            return
        if self.joints is None:
            plant[self.name] = int(value) if self.scale == "integer" else float(value)
            return
        values = [float(v) for v in plant[self.name]]
        for j in self.joints:
            values[j] = float(value)
        plant[self.name] = values


def parse_fit(spec: str, plant: Mapping[str, Any],
              bounds: Mapping[str, tuple[float, float]] | None = None) -> list[FitParameter]:
    """The parameters of ``--fit`` (comma-separated entries ``name`` or ``name[j,k]``).

    Raises
    ------
    ValueError
        An unknown or unfittable parameter, a joint out of range, a joint fitted twice.
    """
    entries, depth, current = [], 0, ""
    for ch in spec:  # split on the commas outside brackets
        depth += ch == "["
        depth -= ch == "]"
        if ch == "," and depth == 0:
            entries.append(current)
            current = ""
        else:
            current += ch
    entries.append(current)
    fitted: list[FitParameter] = []
    seen: set[str | tuple[str, int]] = set()  # NAME (one value) and (NAME, joint) entries
    for entry in (e for e in entries if e.strip()):
        match = _SPEC.match(entry)
        if not match:
            raise ValueError(f"--fit entry {entry!r} is not NAME or NAME[j,k]")
        name, joint_text = match.group(1), match.group(2)
        if name not in BOUNDS:
            raise ValueError(f"cannot fit {name!r}; fittable: {', '.join(sorted(BOUNDS))}")
        stored = DERIVED.get(name, name)
        if stored not in plant:
            raise ValueError(f"{name!r} is not a plant parameter of this rig")
        per_joint = isinstance(plant[stored], (list, tuple))
        n = len(plant[stored]) if per_joint else 0
        if joint_text is not None and not per_joint:
            raise ValueError(f"{name} is one value, not per joint: fit it as {name}")
        joints = (tuple(int(j) for j in joint_text.split(",") if j.strip()) if joint_text is not None
                  else tuple(range(n))) if per_joint else None
        for j in joints or ():
            if not 0 <= j < n:
                raise ValueError(f"{name}[{j}]: joint index out of range 0..{n - 1}")
            if (name, j) in seen:
                raise ValueError(f"{name}[{j}] is fitted twice")
            seen.add((name, j))
        if joints is None and name in seen:
            raise ValueError(f"{name} is fitted twice")
        seen.add(name)
        bound = BOUNDS[name]
        lower, upper, reason = bound.lower, bound.upper, bound.reason
        if bounds and name in bounds:
            lower, upper = bounds[name]
            reason = f"--bounds {name}={lower:g}:{upper:g}"
        if not lower < upper:
            raise ValueError(f"{name}: bounds {lower}..{upper} are empty")
        fitted.append(FitParameter(name, joints, float(lower), float(upper), bound.scale, reason))
    if not fitted:
        raise ValueError("--fit names no parameter")
    for p in fitted:
        if p.name == BREAKAWAY_RATIO and any(q.name == "friction_static" for q in fitted):
            raise ValueError(f"fit {BREAKAWAY_RATIO} or friction_static, not both (the ratio writes friction_static)")
    return fitted
