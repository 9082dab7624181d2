"""Compiling a robot's IK kernels beside the planner's, on a command's first run.

The first command after an install compiles every kernel it calls, one after the other
(numba caches them on disk for the next run): a plan's kernels, then the IK's. The two
sets share no kernel, so on a cold cache the IK's compile in the figure worker while the
planner's compile in the command's process
(:meth:`ezr.report.side_by_side.FigureWorker.ik_compiled_beside`, used by ``ezr plan``
and the comparisons of ``ezr demo`` and ``ezr compare``): the IK then loads them from the
cache. On a warm cache nothing is done.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

__all__ = ["cache_is_cold", "warm_ik"]


def cache_is_cold() -> bool:
    """Whether numba's cache holds none of the planner's compiled code (a first run).

    Judged by the index file of the planner's RK4 kernel, which every plan calls; where
    numba's cache does not say where that file is, the cache is taken as warm.
    """
    from ezr.planning import dynamics_kernel

    kernel: Any = dynamics_kernel._rk4_into  # a numba dispatcher
    try:
        index = kernel._cache._cache_file._index_path
    except AttributeError:  # another numba's cache layout, or no cache: nothing to do
        return False
    return not os.path.exists(index)


def warm_ik(robot: str) -> None:
    """Compile ``robot``'s IK kernels into numba's cache: its stand posture solved.

    Three samples of the ``stand`` keyframe's CoM and soles, solved as a straight walk's
    pattern is (``solve_pattern``, no headings), so that the same kernels with the same
    argument types compile.
    """
    import mujoco

    from ezr.robots.leg_ik import make_ik
    from ezr.robots.model import load_model

    try:
        model = load_model(robot=robot)
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
        mujoco.mj_forward(model, data)
        three = np.ones((3, 1))
        com = three * data.subtree_com[0]
        left = three * data.site("left_sole").xpos
        right = three * data.site("right_sole").xpos
        make_ik(model, robot).solve_pattern(np.arange(3) * 0.001, com, left, right)
    except Exception:  # the command meets it again, with its own error
        return
