"""One walk of a sweep, as a Dask task: :func:`ezr.walk.run`, measured into a row.

:func:`run_walk` takes plain data and returns plain data (one result row), so it runs the
same in this process, in a ``LocalCluster`` worker or on a remote ``dask worker`` (which
loads each robot's models once, :func:`ezr.walk.models`). A walk that cannot be planned
or simulated is a row with its error class and message.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from ezr.errors import ConfigError, EzrError, SimulationError
from ezr.sim.result import METRIC_KEYS

if TYPE_CHECKING:
    from ezr.params import Config
    from ezr.pattern import Pattern
    from ezr.sim.loop import Push

__all__ = ["OUTCOME_KEYS", "run_walk"]

#: The simulation metrics a row keeps (:meth:`ezr.sim.result.SimulationResult.metrics`,
#: less the labels a row already has and the parameters), in their order.
SIM_KEYS: tuple[str, ...] = tuple(
    k for k in METRIC_KEYS if k not in ("iamr_mode", "stabilizer", "profile", "parameters")
)
#: The plan's multibody check (:func:`ezr.pipeline.multibody_check`) a row keeps: column,
#: metric key, axis (None for a scalar).
PLAN_KEYS: tuple[tuple[str, str, int | None], ...] = (
    ("plan_zmp_rms_x_m", "rms_x_m", None),
    ("plan_zmp_rms_y_m", "rms_y_m", None),
    ("plan_zmp_max_x_m", "max_x_m", None),
    ("plan_zmp_max_y_m", "max_y_m", None),
    ("plan_ss_margin_min_m", "single_support_margin_min_m", None),
    ("plan_ds_margin_min_m", "double_support_margin_min_m", None),
    ("plan_iamr_correlation_x", "iamr_correlation", 0),
    ("plan_iamr_correlation_y", "iamr_correlation", 1),
)
#: Every outcome column of a row, in order: the error, the metrics (the Froude number
#: ``v² / (g · leg length)`` of the steady speed among them), the push's start and the
#: pendulum's bound on a push of its direction and timing, the plan's multibody check,
#: its feasibility report's problems (:func:`ezr.sim.feasibility.feasibility`: how many,
#: and each one's line), the walk's own wall time.
OUTCOME_KEYS: tuple[str, ...] = (
    "error",
    "message",
    *SIM_KEYS,
    "fall_reason",
    "push_start_s",
    "push_bound_n",
    *(c for c, _, _ in PLAN_KEYS),
    "plan_problems",
    "plan_problem_lines",
    "walk_wall_s",
)


#: A walk still simulating after this much wall time is stopped: an error row [s]. Its
#: planning is bounded by the planner's iteration limits.
WALK_TIME_LIMIT_S = 600.0


def _deadline(start: float, limit_s: float) -> Callable[[float, float], None]:
    """A simulation progress callback that stops the walk past ``limit_s`` of wall time."""

    def check(done_s: float, total_s: float) -> None:
        if time.perf_counter() - start > limit_s:
            raise SimulationError(
                f"the walk ran past the sweep's limit of {limit_s:g} s of wall time per walk "
                f"(simulated {done_s:.2f} s of {total_s:.2f} s)"
            )

    return check


def _measure(payload: Mapping[str, Any], start: float) -> dict[str, Any]:
    from ezr.config_file import config_from_dict
    from ezr.sim.feasibility import feasibility
    from ezr.sim.perturb import Perturbation
    from ezr.walk import run as run_one

    config = config_from_dict(payload["config"])
    perturb = Perturbation.from_dict(payload["perturb"])
    run = run_one(config, perturb=perturb, progress=_deadline(start, WALK_TIME_LIMIT_S))
    metrics = run.result.metrics()
    row = {key: metrics[key] for key in SIM_KEYS}
    row["fall_reason"] = run.result.meta.get("fall_reason")
    push = run.push
    row["push_start_s"] = None if push is None else push.start_s
    row["push_bound_n"] = None if push is None else _push_bound(config, run.pattern, push)
    for column, key, axis in PLAN_KEYS:
        value = run.check.get(key)
        row[column] = value[axis] if axis is not None and value is not None else value
    problems = feasibility(run.pattern).problems
    row["plan_problems"] = len(problems)
    row["plan_problem_lines"] = "; ".join(p.line() for p in problems) or None
    if payload.get("replay"):
        from ezr.report.replay import write_replay

        write_replay(run.result, payload["replay"], pattern=run.pattern)
    return row


def _push_bound(config: Config, pattern: Pattern, push: Push) -> float | None:
    """The pendulum's bound on ``push``'s direction and timing (:mod:`ezr.sim.capture`).

    On the whole sole, with one step moved as far as the walk's footstep adjustment
    allows (as planned without a stabilizer); None for a push that is not within one
    single support or has no horizontal direction.
    """
    from ezr.sim.capture import push_bound

    stab = config.stabilizer
    stepping = stab.type != "none" and stab.step_max_m > 0.0
    try:
        bound = push_bound(
            pattern,
            push,
            (0.5 * config.robot.foot_length_m, 0.5 * config.robot.foot_width_m),
            step_max_m=stab.step_max_m if stepping else 0.0,
            step_inward_m=stab.step_inward_limit_m if stepping else 0.0,
        )
    except ConfigError:
        return None
    return bound.step_n


def run_walk(payload: Mapping[str, Any]) -> dict[str, Any]:
    """Run one walk; never raises for the walk's own failures.

    Args:
        payload: :meth:`ezr.sweep.spec.Walk.payload`: ``id``, ``config`` (configuration
            sections for :func:`ezr.config_file.config_from_dict`) and ``perturb``; with
            ``replay``, the path of the walk's browser replay to write.

    Returns:
        ``id`` and the :data:`OUTCOME_KEYS`: ``error`` is "" for a walk that ran (the
        metrics filled, ``fell`` saying whether it fell) and the error's class name for
        one that could not be planned or simulated (``message`` says why; the metrics
        are None). ``walk_wall_s`` is the only entry that differs between reruns.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    start = time.perf_counter()
    row: dict[str, Any] = dict.fromkeys(OUTCOME_KEYS)
    row["id"] = payload["id"]
    try:
        row.update(_measure(payload, start), error="", message="")
    except EzrError as exc:
        row.update(error=type(exc).__name__, message=str(exc))
    except Exception as exc:  # one broken walk must not end a sweep of thousands
        row.update(error=type(exc).__name__, message=f"unexpected error: {exc}")
    for key, value in row.items():
        if isinstance(value, float) and not math.isfinite(value):
            row[key] = None
    row["walk_wall_s"] = time.perf_counter() - start
    return row
