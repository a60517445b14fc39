"""Robot models: the interface, the UArm II, seed 001's two-link arm, seed 004's flexible joint.

:func:`build_model` is the one place that maps a model name (the plant's ``model``
parameter) to a model instance, nominal or with the plant's model mismatch.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

from ..contract import CHEN2LINK, FLEXIBLE_JOINT, UARM2
from . import chen2link, flexible_joint, uarm2
from .base import FloatArray, RobotModel
from .partition import PartitionedDynamics, partition_terms, partitioned_dynamics
from .planar_chain import LinkParameters, PlanarChain, scaled_links, with_tip_payload

__all__ = [
    "FloatArray", "RobotModel", "PlanarChain", "LinkParameters", "scaled_links", "with_tip_payload",
    "PartitionedDynamics", "partition_terms", "partitioned_dynamics",
    "MODEL_NAMES", "build_model", "default_payload", "known_joint_names",
]

_PAYLOAD_DEFAULTS = {UARM2: uarm2.DEFAULT_PAYLOAD, CHEN2LINK: chen2link.DEFAULT_PAYLOAD, FLEXIBLE_JOINT: 0.0}
MODEL_NAMES = tuple(_PAYLOAD_DEFAULTS)


def known_joint_names() -> tuple[str, ...]:
    """Every joint name of every model, in model order (for checking a parameter before the plant is seen)."""
    names: list[str] = []
    for model in (uarm2.JOINT_NAMES, chen2link.JOINT_NAMES, flexible_joint.JOINT_NAMES):
        names += [n for n in model if n not in names]
    return tuple(names)


def default_payload(name: str) -> float:
    """The plant's default model mismatch for model ``name``, as a tip payload (kg)."""
    _check_name(name)
    return _PAYLOAD_DEFAULTS[name]


def _check_name(name: str) -> None:
    if name not in _PAYLOAD_DEFAULTS:
        raise ValueError(f"unknown model {name!r}; known models: {', '.join(MODEL_NAMES)}")


def build_model(name: str, *, payload_mass: float = 0.0, gravity: float | None = None,
                link_mass_scale: Sequence[float] | None = None,
                link_inertia_scale: Sequence[float] | None = None) -> RobotModel:
    """Instantiate model ``name``.

    Parameters
    ----------
    name:
        ``uarm2``, ``chen2link`` or ``flexible_joint``.
    payload_mass:
        Tip point mass (kg) added to the nominal parameters; 0 gives the nominal model a
        controller uses. Not defined for ``flexible_joint`` (must be 0).
    gravity:
        Override of the model's gravitational acceleration (m/s²); ``None`` keeps its default
        (0 for the horizontal UArm II, 9.8 for seed 001's vertical arm).
    link_mass_scale, link_inertia_scale:
        One factor per link on its nominal mass and central inertia (a true arm that differs
        from the nominal one, :func:`~.planar_chain.scaled_links`); ``None`` keeps them. Not
        defined for ``flexible_joint``.
    """
    _check_name(name)
    scales = {"link_mass_scale": link_mass_scale, "link_inertia_scale": link_inertia_scale}
    builders: dict[str, Callable[[], RobotModel]] = {
        UARM2: lambda: uarm2.uarm2_model(payload_mass=payload_mass, gravity=0.0 if gravity is None else gravity,
                                         **scales),
        CHEN2LINK: lambda: chen2link.chen2link_model(
            payload_mass=payload_mass, gravity=chen2link.GRAVITY if gravity is None else gravity, **scales),
        FLEXIBLE_JOINT: lambda: _flexible(payload_mass, gravity, **scales),
    }
    return builders[name]()


def _flexible(payload_mass: float, gravity: float | None, *, link_mass_scale: Sequence[float] | None,
              link_inertia_scale: Sequence[float] | None) -> RobotModel:
    for name, scale in (("link_mass_scale", link_mass_scale), ("link_inertia_scale", link_inertia_scale)):
        if scale is not None and any(float(v) != 1.0 for v in scale):
            raise ValueError(f"the flexible joint model has no links to scale; use {name} = 1")
    if payload_mass != 0.0:
        raise ValueError("the flexible joint model has no tip payload; use payload_mass = 0")
    if gravity not in (None, 0.0):
        raise ValueError("the flexible joint model has no gravity term; use gravity = 0")
    return flexible_joint.flexible_joint_model()
