"""Everything that runs at control time (pure numpy, no ROS): computed torque on the partitioned
dynamics, the robust controller and how a law is loaded, reference trajectories, the disturbances
of seed 000 and the APA experiment as a pure state machine; :mod:`.parameters` builds them from
the nodes' parameters."""
from .apa import ApaProgram, ApaSchedule, Stage
from .computed_torque import ComputedTorque, PdGains, computed_torque
from .disturbances import PROFILES as DISTURBANCE_PROFILES
from .disturbances import GatedDisturbance, disturbance_profile, tau_d1, tau_d2
from .program import BrakeRequest, ControlOutput, ControlProgram
from .robust import (
           LawSetup,
           RobustController,
           default_gains,
           load_law,
           robust_correction,
)
from .trajectory import QuinticSegment

__all__ = ["ApaProgram", "ApaSchedule", "BrakeRequest", "ControlOutput", "ControlProgram", "Stage", "ComputedTorque",
           "PdGains", "RobustController", "computed_torque", "DISTURBANCE_PROFILES", "GatedDisturbance",
           "disturbance_profile", "tau_d1", "tau_d2", "LawSetup", "default_gains", "load_law",
           "robust_correction", "QuinticSegment"]
