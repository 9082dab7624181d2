"""Replan cost: one online replan of a velocity-command walk, per IAMR mode and robot.

Run: .venv/bin/python benchmarks/bench_replan.py [--robots mari3 g1 talos] [--modes ...]
[--parts] (``--parts``: the best replan's parts, each timed inside it, the IK of the
next chunk of its joint motion, which a later tick solves, and a ``multibody`` replan's
change per pass as it replans and from rest).

A replan (:class:`ezr.control.replan.Replanner`) plans the next ``horizon_steps`` (3) of
a command from a moving state at a touch-down: the footsteps
(:func:`ezr.planning.footstep_velocity.from_schedule`), the layout with its moving
start, the plan of the IAMR mode (a one-body one sampled as far as the rows the
stabilizer takes at once, and the joint motion of the first ticks, the rest as the ticks
come; the ``multibody`` iteration with the robot model), and the stabilizer's tables
over the new rows (its feed-forward torques computed as the ticks read them). Timed here
on the first touch-down of a 0.2 m/s walk turning at 0.3 rad/s, from the plan's own
state, best of several repeats after a warm-up; the target is to fit inside a double
support (0.2 s on MARI-3): one-body modes at most 5 ms, ``multibody`` 100 ms (G1 and
Talos 300 ms).
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from ezr import Config, robots, walk
from ezr.control.commands import Commands
from ezr.control.plan_dynamics import CHUNK_TICKS
from ezr.control.reference_rows import AHEAD_TICKS
from ezr.control.replan import Replanner
from ezr.provenance import print_provenance
from ezr.robots.leg_ik import make_ik
from ezr.sim.loop import _ClosedLoop

_COMMANDS = Commands(((0.2, 0.0, 0.3, 4.8),), horizon_steps=3)
_TARGET_MS = {"mari3": (5.0, 100.0), "g1": (5.0, 300.0), "talos": (5.0, 300.0)}


def _replanner_at_touchdown(robot: str, mode: str) -> tuple[Replanner, int]:
    """A replanner attached to a started stabilizer, and the first touch-down tick."""
    config = robots.config(robot).replace(planner={"iamr_mode": mode},
                                          stabilizer={"type": "dcm"})  # fmt: skip
    models = walk.models(robot)
    replanner = Replanner(config, _COMMANDS, make_ik(models.planning, robot), models.planning)
    pattern = replanner.first_pattern()
    stabilizer = walk.make_stabilizer(config, models)
    assert stabilizer is not None
    _ClosedLoop(pattern, models.scene, stabilizer, replanner=replanner)  # starts and attaches
    # The estimate as the plan has it at rest: the soles where planned.
    estimate = stabilizer.estimator.estimate
    support = np.asarray(stabilizer.ref.support)
    k0 = int(np.flatnonzero((support[:-1] != 0) & (support[1:] == 0))[0]) + 1
    estimate.sole[0], estimate.sole[1] = pattern.foot_left[k0], pattern.foot_right[k0]
    estimate.sole_yaw[:] = pattern.headings[k0, 1:]
    return replanner, k0


def best_ms(robot: str, mode: str, repeats: int) -> tuple[float, int]:
    """The best replan time [ms] and the plan's samples."""
    times = []
    samples = 0
    for _ in range(repeats + 1):  # the first one warms up
        replanner, k0 = _replanner_at_touchdown(robot, mode)
        t0 = time.perf_counter()
        replanner(k0)
        times.append(time.perf_counter() - t0)
        assert not replanner.failures, replanner.failures
        samples = len(replanner._stabilizer.ref.t) if replanner._stabilizer else 0
    return 1000.0 * min(times[1:]), samples


#: The replan's parts ``--parts`` times: (module, attribute, label).
PARTS = (
    ("ezr.planning.footstep_velocity", "from_schedule", "footsteps"),
    ("ezr.planning.layout", "footstep_layout", "layout"),
    ("ezr.planning.planner", "plan", "planner"),
    ("ezr.planning.planner", "_solve_singles", "planner: single supports"),
    ("ezr.planning.planner", "_Joins.__call__", "planner: double supports"),
    ("ezr.consistency", "plan_multibody", "multibody iteration"),
    ("ezr.robots.ik_series", "IKSeries.solve", "IK of the first ticks"),
    ("ezr.control.dcm", "DcmStabilizer.replan", "stabilizer's tables"),
)


def parts_ms(robot: str, mode: str, repeats: int) -> tuple[float, dict[str, float]]:
    """The best replan's time [ms] and its parts' (each timed inside it) [ms]."""
    import importlib

    spent: dict[str, float] = {}

    def timed(function: Any, label: str) -> Any:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                spent[label] = spent.get(label, 0.0) + time.perf_counter() - t0

        return wrapper

    for module_name, attribute, label in PARTS:
        owner: Any = importlib.import_module(module_name)
        *path, name = attribute.split(".")
        for part in path:
            owner = getattr(owner, part)
        setattr(owner, name, timed(getattr(owner, name), label))
    best: tuple[float, dict[str, float]] | None = None
    for _ in range(repeats + 1):
        replanner, k0 = _replanner_at_touchdown(robot, mode)
        spent.clear()
        t0 = time.perf_counter()
        replanner(k0)
        total = time.perf_counter() - t0
        ahead = k0 + AHEAD_TICKS + CHUNK_TICKS  # a later tick: the next chunk's joints
        if replanner._rows is not None and replanner._stabilizer is not None:
            t0 = time.perf_counter()
            replanner._rows.write(replanner._stabilizer.ref, ahead)
            spent["then, in a later tick, the IK of a chunk"] = time.perf_counter() - t0
        if best is None or total < best[0]:
            best = (total, dict(spent))
    assert best is not None
    return 1000.0 * best[0], {k: 1000.0 * v for k, v in best[1].items()}


def multibody_passes(robot: str) -> dict[str, list[float]]:
    """A ``multibody`` replan's change per pass [mm], over the rows it judges.

    As it replans (from the L̇ the reference was planned with), and from rest (the
    replanner without it); the iteration's record of its passes
    (:class:`ezr.consistency.MultibodyPlan`).
    """
    import ezr.consistency as consistency

    original = consistency.plan_multibody
    seen: list[list[float]] = []

    def spy(config: Config, model: Any, layout: Any, start: Any = None, judged: Any = None) -> Any:
        result = original(config, model, layout, start, judged)
        seen.append([1000.0 * p["iamr_change_m"] for p in result.passes])
        return result

    consistency.plan_multibody = spy  # type: ignore[assignment]
    out = {}
    try:
        for label, warm in (("as it replans", True), ("from rest", False)):
            replanner, k0 = _replanner_at_touchdown(robot, "multibody")
            if not warm:
                replanner._iamr = None
            seen.clear()
            replanner(k0)
            out[label] = seen[-1]
    finally:
        consistency.plan_multibody = original
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["mari3", "g1", "talos"])
    parser.add_argument("--modes", nargs="+",
                        default=["zero", "euler", "euler_inertia_rate", "multibody"])  # fmt: skip
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--parts", action="store_true",
                        help="time the replan's parts inside the best of the repeats")  # fmt: skip
    args = parser.parse_args()
    print_provenance()
    if args.parts:
        for robot in args.robots:
            for mode in args.modes:
                total, parts = parts_ms(robot, mode, args.repeats)
                inside = ", ".join(f"{k} {v:.1f}" for k, v in parts.items())
                print(f"{robot} {mode}: {total:.1f} ms; {inside}")
                if mode == "multibody":
                    for label, changes in multibody_passes(robot).items():
                        shown = ", ".join(f"{c:.3g}" for c in changes)
                        print(f"  {label}: change per pass {shown} mm")
        return
    print("| robot | IAMR mode | replan [ms] (best) | target [ms] | met |")
    print("|---|---|---|---|---|")
    for robot in args.robots:
        for mode in args.modes:
            target = _TARGET_MS[robot][1 if mode == "multibody" else 0]
            try:
                ms, _ = best_ms(robot, mode, args.repeats)
            except Exception as exc:  # a row, not a crash
                print(f"| {robot} | {mode} | failed: {str(exc)[:60]} | {target:g} | no |")
                continue
            print(
                f"| {robot} | {mode} | {ms:.1f} | {target:g} | {'yes' if ms <= target else 'no'} |"
            )


if __name__ == "__main__":
    Config()  # the defaults load before anything is timed
    main()
