"""ezr: biped walking patterns by Eulerian ZMP Resolution.

Plan a straight walk whose single supports solve the ZMP equations with the intrinsic
angular momentum rate change (IAMR) about the CoM (Ugurlu & Kawamura, ICRA 2010), turn
it into joint motion for a biped (MARI-3-class, Unitree G1, Talos), and check it in
MuJoCo::

    from ezr import Config, plan
    pattern = plan(Config().replace(gait={"steps": 6}))
    pattern.save("out/pattern.npz")

Planning in a one-body IAMR mode (``euler``, ``euler_inertia_rate``, ``zero``) needs
numpy, scipy and numba only; the ``multibody`` mode, the robot models, the inverse
kinematics and the simulation import MuJoCo where they are used.
"""

__version__ = "0.1.0"

from ezr.config_file import config_from_dict, load_config
from ezr.errors import (
    ConfigError,
    ConvergenceError,
    EzrError,
    KinematicsError,
    PatternError,
    SimulationError,
)
from ezr.params import IAMR_MODES, Config, GaitParams, PlannerParams, RobotParams
from ezr.pattern import Pattern
from ezr.pipeline import plan

__all__ = [
    "IAMR_MODES",
    "Config",
    "ConfigError",
    "ConvergenceError",
    "EzrError",
    "GaitParams",
    "KinematicsError",
    "Pattern",
    "PatternError",
    "PlannerParams",
    "RobotParams",
    "SimulationError",
    "__version__",
    "config_from_dict",
    "load_config",
    "plan",
]
