"""Robots: the registry of packaged bipeds, their MuJoCo models, IK and whole-body dynamics.

The registry (:mod:`~ezr.robots.registry`, re-exported here) imports no MuJoCo; the
model (:mod:`~ezr.robots.model`), the CoM-based IK (:mod:`~ezr.robots.ik`), MuJoCo's
inverse dynamics (:mod:`~ezr.robots.multibody`) and the compiled centroidal dynamics
(:mod:`~ezr.robots.centroidal`) are imported where they are used.
"""

from ezr.robots.port_spec import Sole, UrdfPort
from ezr.robots.registry import ROBOTS, Robot, config, get_robot, robot_names

__all__ = ["ROBOTS", "Robot", "Sole", "UrdfPort", "config", "get_robot", "robot_names"]
