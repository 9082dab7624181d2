"""The parameters of a walk: robot, gait, footsteps, planner and the closed loop, in one Config.

All parameters are frozen dataclasses validated in ``__post_init__``: a bad value raises
:class:`~ezr.errors.ConfigError` naming the parameter, the value and what is valid.
Lengths are in metres, times in seconds, masses in kilograms, angles in radians (the
few that a user writes in degrees end in ``_deg``).

One module per TOML section (:mod:`~ezr.params.robot`, :mod:`~ezr.params.gait`,
:mod:`~ezr.params.footsteps`, :mod:`~ezr.params.planner`; the closed loop's in
:mod:`ezr.params.loop`) and the aggregate (:mod:`~ezr.params.config`). The parameters
know no robot: a packaged robot's figures come from its registry entry
(``ezr.robots.config(name)``).
"""

from ezr.params.config import Config, as_config, scaled_gait, scaled_limits
from ezr.params.footsteps import FootstepsParams, StepLimits
from ezr.params.gait import GaitParams
from ezr.params.loop import SimulationParams, StabilizerParams
from ezr.params.planner import IAMR_MODES, IamrMode, PlannerParams
from ezr.params.robot import RobotParams

__all__ = [
    "IAMR_MODES",
    "Config",
    "FootstepsParams",
    "GaitParams",
    "IamrMode",
    "PlannerParams",
    "RobotParams",
    "SimulationParams",
    "StabilizerParams",
    "StepLimits",
    "as_config",
    "scaled_gait",
    "scaled_limits",
]
