"""What is fitted: plant parameters (or some joints of a per-joint one), their bounds and scale.

``--fit friction_coulomb[0,2],friction_coulomb[1],encoder_noise`` fits three numbers: one Coulomb
level shared by joints 1 and 3, one for joint 2, and the encoder noise. A per-joint parameter named
without joints fits one value shared by every joint.
"""
from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["BOUNDS", "FitParameter", "parse_fit"]

#: Default search range per parameter: (lower, upper, scale) with scale "log", "linear" or "integer".
#: Ranges span what small geared servo joints and their encoders measure (docs/assumptions.md, C2).
BOUNDS: dict[str, tuple[float, float, str]] = {
    "friction_viscous": (1e-5, 0.05, "log"),
    "friction_coulomb": (1e-4, 0.3, "log"),
    "friction_static": (1e-4, 0.5, "log"),
    "friction_stribeck_velocity": (1e-3, 0.5, "log"),
    "amplifier_deadzone": (1e-4, 0.2, "log"),
    "encoder_noise": (1e-6, 2e-3, "log"),
    "encoder_resolution": (1e-5, 1e-2, "log"),
    "actuator_time_constant": (1e-4, 0.05, "log"),
    "command_delay": (0, 20, "integer"),
    "payload_mass": (0.0, 0.5, "linear"),
    "brake_engage_delay": (0.0, 0.1, "linear"),
    "brake_release_delay": (0.0, 0.1, "linear"),
    "velocity_cutoff_hz": (5.0, 500.0, "log"),
}

_SPEC = re.compile(r"^\s*([a-z_]+)\s*(?:\[([0-9,\s]+)\])?\s*$")


@dataclass(frozen=True)
class FitParameter:
    """One fitted number: plant parameter ``name`` (at ``joints`` if it is per joint)."""

    name: str
    joints: tuple[int, ...] | None
    lower: float
    upper: float
    scale: str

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

    def current(self, plant: Mapping[str, Any]) -> float:
        """The value in a plant parameter set (the first fitted joint's for a per-joint one)."""
        value = plant[self.name]
        return float(value[self.joints[0]] if self.joints is not None else value)

    def apply(self, plant: dict[str, Any], value: float) -> None:
        """Write ``value`` into ``plant`` (in place)."""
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
        if name not in plant:
            raise ValueError(f"{name!r} is not a plant parameter of this rig")
        per_joint = isinstance(plant[name], (list, tuple))
        n = len(plant[name]) if per_joint else 0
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
        lower, upper, scale = BOUNDS[name]
        if bounds and name in bounds:
            lower, upper = bounds[name]
        if not lower < upper:
            raise ValueError(f"{name}: bounds {lower}..{upper} are empty")
        fitted.append(FitParameter(name, joints, float(lower), float(upper), scale))
    if not fitted:
        raise ValueError("--fit names no parameter")
    return fitted
