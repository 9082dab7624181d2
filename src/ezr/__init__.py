"""ezr: biped walking patterns by Eulerian ZMP Resolution.

Plan a walk whose single supports solve the ZMP equations with the intrinsic angular
momentum rate change (IAMR) about the CoM (Ugurlu & Kawamura, ICRA 2010), turn it into
joint motion for a biped (MARI-3-class, Unitree G1, Talos), and check it in MuJoCo::

    from ezr import robots, walk

    config = robots.config("mari3").replace(gait={"steps": 6})
    done = walk.run(config)            # plan -> multibody check -> MuJoCo -> metrics
    print(done.metrics["fell"], done.check["rms_x_m"])

The public names:

* :class:`Config` (and :func:`load_config` for a TOML file), :mod:`ezr.robots`
  (``robots.config(name)``: a packaged robot's defaults);
* :func:`plan`: the pattern alone (a one-body IAMR mode needs numpy, scipy and numba
  only; ``multibody`` adds the robot's model); :class:`Pattern` and
  :func:`load_pattern`;
* :mod:`ezr.walk`: one walk end to end (``walk.run``, ``walk.plan``, ``walk.simulate``);
  :func:`compare`: the same walk in several IAMR modes, written to a folder;
* the errors, all :class:`EzrError`.
"""

import os as _os

# Offscreen rendering (videos, snapshots) needs MuJoCo's OpenGL platform chosen before
# MuJoCo is imported; without a display, EGL renders on the CPU.
if not (_os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY")):
    _os.environ.setdefault("MUJOCO_GL", "egl")

from typing import TYPE_CHECKING

from ezr import robots
from ezr._version import __version__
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

if TYPE_CHECKING:
    from ezr import walk
    from ezr.pipeline import plan
    from ezr.workflows import compare

#: Load a ``pattern.npz`` (:meth:`Pattern.load`).
load_pattern = Pattern.load

#: Names imported when first used (PEP 562): the planner and its numba kernels, MuJoCo's
#: walk and the comparison cost a command that does not use them (``ezr robots``,
#: ``ezr --help``) 0.3 s of imports.
_LAZY = {"plan": ("ezr.pipeline", "plan"), "compare": ("ezr.workflows", "compare"),
         "walk": ("ezr.walk", None)}  # fmt: skip


def __getattr__(name: str) -> object:
    import importlib

    if name not in _LAZY:
        raise AttributeError(f"module 'ezr' has no attribute {name!r}")
    module, attribute = _LAZY[name]
    value = importlib.import_module(module)
    return value if attribute is None else getattr(value, attribute)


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
    "compare",
    "config_from_dict",
    "load_config",
    "load_pattern",
    "plan",
    "robots",
    "walk",
]
