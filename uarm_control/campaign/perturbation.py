"""The perturbation model: a seeded distribution of the true rig around the calibrated one.

Each :class:`Perturbation` draws one plant parameter (``uarm_plant``'s names, :mod:`..sim.parameters`)
of the *true* rig; the controllers keep the nominal model and the nominal design. Sample ``i`` of
seed ``s`` is a function of ``(s, i)`` alone: every parameter has its own generator,
``numpy.random.SeedSequence(s, spawn_key=(i, crc32(name)))``, so a sample does not depend on how
many samples a sweep has, on the order the runs execute in, or on the other parameters' draws.
The ranges and their reasons: ``docs/assumptions.md``, P1–P12.
"""
from __future__ import annotations

import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = ["Perturbation", "PERTURBATIONS", "NOISE_SEED", "MODEL_VERSION", "perturbation_table",
           "sample_parameters", "perturbed_plant"]

#: Bumped whenever a range or the sampling changes: a sweep refuses to resume another version's runs.
MODEL_VERSION = 1
#: The encoder noise's seed differs per sample (a rig's noise is part of the rig that was built).
NOISE_SEED = "noise_seed"

#: How a value is drawn: ``factor`` (nominal x U[low, high]), ``log_factor`` (nominal x
#: exp(U[ln low, ln high])), ``periods`` (a whole number in [low, high], not relative),
#: ``ratio_to`` (``of`` x U[low, high], ``of`` being another perturbed parameter's drawn value).
KINDS = ("factor", "log_factor", "periods", "ratio_to")


@dataclass(frozen=True)
class Perturbation:
    """One plant parameter of the true rig and how it varies around the calibrated value."""

    name: str
    kind: str
    low: float
    high: float
    per_joint: bool = False
    of: str = ""
    """``ratio_to``: the parameter this one is a ratio of (drawn before it)."""
    reason: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"{self.name}: kind must be one of {KINDS}, got {self.kind!r}")
        if not (self.low <= self.high) or (self.kind in ("factor", "log_factor", "ratio_to") and self.low <= 0.0):
            raise ValueError(f"{self.name}: needs 0 < low <= high (factors) or low <= high, "
                             f"got {self.low}, {self.high}")
        if (self.kind == "ratio_to") != bool(self.of):
            raise ValueError(f"{self.name}: 'of' is for kind ratio_to only")

    def draw(self, rng: np.random.Generator, nominal: Any, drawn: Mapping[str, Any]) -> Any:
        """This parameter's value in one sample (a list per joint if :attr:`per_joint`)."""
        if self.kind == "ratio_to":
            base = np.asarray(drawn[self.of], dtype=float)
            values = base * rng.uniform(self.low, self.high, base.shape)
        else:
            nominal_values = np.asarray(nominal, dtype=float)
            shape = nominal_values.shape if self.per_joint else ()
            if self.kind == "factor":
                values = nominal_values * rng.uniform(self.low, self.high, shape)
            elif self.kind == "log_factor":
                values = nominal_values * np.exp(rng.uniform(math.log(self.low), math.log(self.high), shape))
            else:  # periods
                return int(rng.integers(int(self.low), int(self.high) + 1))
        return [float(v) for v in values] if self.per_joint else float(values)


#: The true rig's perturbed parameters, drawn in this order (``ratio_to`` after its ``of``).
PERTURBATIONS: tuple[Perturbation, ...] = (
    Perturbation("link_mass_scale", "factor", 0.9, 1.1, per_joint=True,
                 reason="P1: link masses of a machined, wired link known to about ±10 % (Table 1 gives no tolerance)"),
    Perturbation("link_inertia_scale", "factor", 0.8, 1.2, per_joint=True,
                 reason="P2: central inertias, computed from CAD or a pendulum test, ±20 %"),
    Perturbation("payload_mass", "factor", 0.7, 1.3,
                 reason="P3: the identified payload (0.059 kg) ±30 %: the users' 'payload 30 % off'"),
    Perturbation("friction_coulomb", "log_factor", 0.5, 2.0, per_joint=True,
                 reason="P4: Coulomb friction of geared joints halves or doubles with temperature, lubrication, wear"),
    Perturbation("friction_static", "ratio_to", 1.0, 2.0, per_joint=True, of="friction_coulomb",
                 reason="P5: break-away over sliding friction 1-2 (servo measurements 1.2-3:1; identified 1.55)"),
    Perturbation("encoder_resolution", "log_factor", 2.0 / 3.0, 1.5,
                 reason="P6: the identified effective quantum (16 400 counts/rev) within x1.5 either way"),
    Perturbation("encoder_noise", "log_factor", 0.5, 2.0,
                 reason="P7: encoder noise within x2 of the identified level (cabling, drive PWM)"),
    Perturbation("command_delay", "periods", 0, 3,
                 reason="P8: 0-3 ms between command and amplifier (bus and drive latency of a PC-controlled rig)"),
    Perturbation("brake_engage_delay", "factor", 0.5, 1.5,
                 reason="P9: electromagnetic brake engagement 7.5-22.5 ms (coil and air gap spread)"),
    Perturbation("brake_release_delay", "factor", 0.5, 1.5,
                 reason="P10: brake release 5-15 ms"),
    Perturbation("torque_limit", "factor", 0.9, 1.1, per_joint=True,
                 reason="P11: amplifier current limit and motor constant within ±10 %"),
)


def _generator(seed: int, sample: int, name: str) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(sample), zlib.crc32(name.encode()))))


def sample_parameters(seed: int, sample: int, nominal: Mapping[str, Any],
                      perturbations: Sequence[Perturbation] = PERTURBATIONS) -> dict[str, Any]:
    """The perturbed plant parameters of sample ``sample`` of seed ``seed`` (the record's ``params``).

    Parameters
    ----------
    seed, sample
        Non-negative integers; the result depends on them, ``nominal`` and ``perturbations`` only.
    nominal
        Every plant parameter of the calibrated rig (its params file over the defaults,
        :func:`..sim.parameters.plant_parameter_defaults`).

    Returns
    -------
    dict
        ``{name: value}`` of every perturbed parameter (one float per joint where per joint),
        plus :data:`NOISE_SEED`, the sample's encoder-noise seed.
    """
    if seed < 0 or sample < 0:
        raise ValueError(f"seed and sample must be >= 0, got {seed}, {sample}")
    drawn: dict[str, Any] = {}
    for perturbation in perturbations:
        if perturbation.name not in nominal:
            raise KeyError(f"the nominal rig has no parameter {perturbation.name!r} (pass every plant parameter)")
        drawn[perturbation.name] = perturbation.draw(_generator(seed, sample, perturbation.name),
                                                     nominal[perturbation.name], drawn)
    drawn[NOISE_SEED] = int(_generator(seed, sample, NOISE_SEED).integers(0, 2**31 - 1))
    return drawn


def perturbed_plant(nominal: Mapping[str, Any], params: Mapping[str, Any]) -> dict[str, Any]:
    """The true rig's full plant parameters: ``nominal`` with the sample's ``params``."""
    unknown = set(params) - set(nominal)
    if unknown:
        raise KeyError(f"perturbed parameters the plant does not have: {sorted(unknown)}")
    return {**nominal, **params}


def perturbation_table(perturbations: Sequence[Perturbation] = PERTURBATIONS) -> list[dict[str, Any]]:
    """The model as data (the results file's header and the report)."""
    return [asdict(p) for p in perturbations]
