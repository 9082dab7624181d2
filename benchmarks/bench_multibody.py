"""Speed of the multibody-consistent plan: a 20-step `multibody` walk with IK and L̇.

Run: ``.venv/bin/python benchmarks/bench_multibody.py``. Prints the best of several
repeats (after a warm-up call that loads numba's cache) of the whole iteration (plan,
CoM-based IK and compiled centroidal dynamics per pass), its pass count and the time per
1 ms sample; then the parts of one pass, the compiled centroidal dynamics against
MuJoCo's inverse dynamics (:mod:`ezr.robots.multibody`) on the same motion, and each
packaged robot's 10-step plan.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ezr import robots
from ezr.consistency import plan_multibody
from ezr.params import Config
from ezr.pipeline import multibody_check
from ezr.planning.planner import plan
from ezr.provenance import print_provenance
from ezr.robots import robot_names
from ezr.robots.centroidal import Centroidal
from ezr.robots.ik import CoMIK
from ezr.robots.model import load_model


def best(fn: Callable[[], object], repeats: int = 5) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    print_provenance()
    model = load_model()
    config = Config().replace(gait={"steps": 20}, planner={"iamr_mode": "multibody"})
    result = plan_multibody(config, model)
    pattern = result.pattern
    n = len(pattern)
    total = best(lambda: plan_multibody(config, model))
    print(f"20-step multibody walk: {n} samples, {pattern.t[-1]:.1f} s of motion")
    print(
        f"multibody plan (plan + IK + centroidal L̇, {len(result.passes)} passes): "
        f"{total:.3f} s ({total / n * 1e6:.1f} us per sample, iterations included)"
    )
    for p in result.passes:
        print(
            f"  pass {p['pass']}: IAMR change {p['iamr_change_m'] * 1e3:8.4f} mm, "
            f"ZMP error RMS x {p['rms_x_m'] * 1e3:7.3f} mm, max x {p['max_x_m'] * 1e3:7.3f} mm"
        )

    ik = CoMIK(model)
    dynamics = Centroidal(model)
    args = (pattern.t, pattern.com_pos, pattern.foot_left, pattern.foot_right)
    one_plan = best(lambda: plan(config, iamr_input=pattern.iamr))
    cold = best(lambda: ik.solve_pattern(*args), repeats=3)
    step = best(lambda: ik.newton_step(*args, pattern.q))
    qpos = np.hstack([pattern.base_pos, pattern.base_quat, pattern.q])
    centroidal = best(lambda: dynamics.evaluate(pattern.t, qpos))
    mujoco_check = best(lambda: multibody_check(pattern, model), repeats=2)
    print("parts of a pass:")
    print(f"  plan with an IAMR input      {one_plan * 1e3:8.1f} ms")
    print(f"  IK, cold (pass 1)            {cold * 1e3:8.1f} ms ({cold / n * 1e6:.2f} us/sample)")
    print(f"  IK, one Newton step          {step * 1e3:8.1f} ms ({step / n * 1e6:.2f} us/sample)")
    print(
        f"  centroidal L̇ (compiled)      {centroidal * 1e3:8.1f} ms "
        f"({centroidal / n * 1e6:.2f} us/sample)"
    )
    print(
        f"  MuJoCo inverse dynamics check {mujoco_check * 1e3:7.1f} ms "
        f"({mujoco_check / centroidal:.0f}x the compiled L̇)"
    )
    print("10-step multibody plan of each robot's default gait (model loaded, best of 3):")
    for name in robot_names():
        robot_model = load_model(robot=name)
        walk_config = robots.config(name).replace(planner={"iamr_mode": "multibody"})
        seconds = best(lambda c=walk_config, m=robot_model: plan_multibody(c, m), repeats=3)
        print(f"  {name:10s} {seconds:6.3f} s")


if __name__ == "__main__":
    main()
