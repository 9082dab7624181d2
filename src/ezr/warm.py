"""Kernels compiled beside a command's work, on its first run after an install.

The first command after an install compiles every kernel it calls, one after the other
(numba caches them on disk for the next run). On a cold cache :class:`KernelsBeside` has
two sets compiled in the figure worker instead, while the command's process does other
work, and then loaded from the cache:

- the IK's, beside the planner's (``ezr plan`` and the first plan of ``ezr demo`` and
  ``ezr compare``): the two sets share no kernel; while the command's process waits for
  them it compiles the plan check's support-polygon kernels on the plan alone;
- the DCM stabilizer's, beside the open-loop runs of a comparison whose later run is
  stabilized (``ezr demo``'s ``multibody+dcm``): a short closed-loop walk planned once the
  first plan has cached the planner's kernels.

On a warm cache nothing is done.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence
    from concurrent.futures import Future

    from ezr.params import Config
    from ezr.pattern import Pattern
    from ezr.report.side_by_side import FigureWorker

__all__ = [
    "KernelsBeside",
    "cache_is_cold",
    "stabilized_after_open_loop",
    "stabilizer_is_cold",
    "warm_check",
    "warm_ik",
    "warm_stabilizer",
]

#: The steps of the walk :func:`warm_stabilizer` runs closed loop.
_WARM_STEPS = 2


def _not_cached(kernel: Any) -> bool:
    """Whether a numba dispatcher's index file is missing from the cache.

    Where numba's cache does not say where that file is, it is taken as present.
    """
    try:
        index = kernel._cache._cache_file._index_path
    except AttributeError:  # another numba's cache layout, or no cache: nothing to do
        return False
    return not os.path.exists(index)


def cache_is_cold() -> bool:
    """Whether numba's cache holds none of the planner's compiled code (a first run).

    Judged by the index file of the planner's RK4 kernel, which every plan calls.
    """
    from ezr.planning import dynamics_kernel

    return _not_cached(dynamics_kernel._rk4_into)


def stabilizer_is_cold() -> bool:
    """Whether numba's cache holds none of the DCM stabilizer's compiled code.

    Judged by the index file of the kernel every control tick calls.
    """
    from ezr.control import tick_kernel

    return _not_cached(tick_kernel.adjust_and_feedback)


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


def warm_check(pattern: Pattern) -> None:
    """Compile the plan check's support-polygon kernels: the plan's own ZMP margin.

    The multibody check measures its ZMP against the planned support polygon
    (:func:`ezr.pipeline.support_margin`); the plan's reference ZMP gives those kernels
    the same argument types before the joint motion is solved.
    """
    from ezr.pipeline import support_margin

    try:
        support_margin(pattern, pattern.zmp_ref)
    except Exception:  # the check meets it again, with its own error
        return


def warm_stabilizer(config: Config) -> None:
    """Compile the DCM stabilizer's kernels into numba's cache: a short walk, closed loop.

    ``config``'s robot, mode, stabilizer and simulation profile on a straight walk of
    :data:`_WARM_STEPS` steps, so that the kernels compile for the argument types of
    ``config``'s walks. Its planner's and IK's kernels are loaded from the cache where the
    command has compiled them.
    """
    import ezr.walk as walk

    try:
        short = config.replace(gait={"steps": _WARM_STEPS}, footsteps={"walk": "straight"})
        models = walk.models(config.robot.name)
        walk.simulate(walk.plan(short, models).pattern, short, robot=models)
    except Exception:  # the command meets it again, with its own error
        return


def stabilized_after_open_loop(runs: Sequence[Config]) -> Config | None:
    """The first stabilized run's config after a first run open loop (None if none).

    Its stabilizer's kernels can compile beside the open-loop runs before it.
    """
    if not runs or runs[0].stabilizer.type != "none":
        return None
    return next((c for c in runs[1:] if c.stabilizer.type != "none"), None)


class KernelsBeside:
    """The kernels a command's first run compiles in its figure worker (module docstring)."""

    def __init__(self, worker: FigureWorker) -> None:
        self._worker = worker
        self._stabilizer: Future[Any] | None = None

    def around_first_plan(
        self,
        config: Config,
        planned: Callable[[Pattern], None],
        stabilized: Config | None = None,
    ) -> Callable[[Pattern], None]:
        """``planned``, and on a cold numba cache kernels compiled in the worker.

        A one-body plan is handed to ``planned`` before its joint motion is solved: on a
        first run the IK's kernels compile in the worker beside the planner's, and the
        returned callable waits for them there, so that the IK loads them from the cache
        (while it waits, this process compiles the plan check's support-polygon kernels).
        A ``multibody`` plan solves its joints inside the plan: nothing is compiled beside
        it.

        With ``stabilized``, the config of a later run with the DCM stabilizer while the
        first runs open loop, the stabilizer's kernels compile in the worker next, once the
        plan is made (its kernels cached); :meth:`stabilizer_compiled` waits for them.
        """
        worker = self._worker
        if not worker.beside or config.planner.iamr_mode == "multibody" or not cache_is_cold():
            return planned
        warming = worker.compile(warm_ik, config.robot.name)

        def then_wait(pattern: Pattern) -> None:
            planned(pattern)
            if pattern.q is not None or warming is None:  # called again with the joints
                return
            if stabilized is not None and stabilizer_is_cold():
                short = stabilized.replace(planner={"iamr_mode": config.planner.iamr_mode})
                self._stabilizer = worker.compile(warm_stabilizer, short)
            if not warming.done():
                warm_check(pattern)  # meanwhile, here
            worker.finished(warming)

        return then_wait

    def stabilizer_compiled(self) -> None:
        """Wait for the stabilizer's kernels :meth:`around_first_plan` compiles, if it does."""
        if self._stabilizer is not None:
            self._worker.finished(self._stabilizer)
            self._stabilizer = None
