"""Planner speed: RK4 sample, single-support solve, 20-step plan (with and without IK).

Run: .venv/bin/python benchmarks/bench_planner.py
Each figure is the best of several repeats, after a warm-up call (numba caches its
compiled code on disk, so the warm-up only loads it).
"""

import time

import numpy as np

from ezr.params import Config
from ezr.pipeline import add_joints
from ezr.planning import dynamics
from ezr.planning.footsteps import design_steps
from ezr.planning.planner import plan
from ezr.planning.single_support import solve_single_support
from ezr.provenance import print_provenance
from ezr.robots.model import load_model


def best(fn, repeats=7):
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    print_provenance()
    cfg = Config()
    rows = []
    for mode in ("euler", "euler_inertia_rate", "zero"):
        c = cfg.replace(planner={"iamr_mode": mode})
        params = dynamics.pack_params(
            com_height=c.robot.com_height_m,
            com_init=[0.0, 0.06, c.robot.com_height_m],
            mass=c.robot.mass_kg,
            gravity=9.81,
            inertia_init=c.robot.inertia,
            zmp=[0.045, 0.02],
            iamr_mode=mode,
        )
        n = 100_000
        per_sample = (
            best(lambda p=params, n=n: dynamics.integrate([0, 0.1, 0.3, -0.2], p, 1e-3, n)) / n
        )
        designs = design_steps(c)

        def solve_all(c=c, designs=designs):
            for d in designs:
                solve_single_support(c, d.com_start_support, d.com_end_support, d.zmp_support,
                                     d.lipm_velocity_start)  # fmt: skip

        per_step = best(solve_all) / len(designs)
        c20 = c.replace(gait={"steps": 20})
        plan20 = best(lambda c20=c20: plan(c20))
        rows.append((mode, per_sample, per_step, plan20))

    model = load_model()
    c20 = cfg.replace(gait={"steps": 20})
    with_ik = best(lambda: add_joints(plan(c20), model), repeats=3)
    pattern = plan(c20)
    print(f"20-step walk: {len(pattern)} samples, {pattern.t[-1]:.1f} s of motion")
    print(f"{'IAMR mode':<20}{'RK4 sample':>14}{'step solve':>14}{'20-step plan':>15}")
    for mode, s, st, p20 in rows:
        print(f"{mode:<20}{s * 1e6:11.3f} us{st * 1e3:11.3f} ms{p20:13.3f} s")
    print(f"20-step plan + IK (euler): {with_ik:.3f} s "
          f"({with_ik / len(pattern) * 1e6:.1f} us per sample)")  # fmt: skip
    assert np.isfinite(with_ik)


if __name__ == "__main__":
    main()
