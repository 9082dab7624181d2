"""Speed of the CoM-based IK: a 20-step walk-like motion sampled at 1 ms.

Run: ``.venv/bin/python benchmarks/bench_ik.py``. Prints microseconds per sample and the
total time, and the stabilizer's online solve of one sample (the Python call included);
the first call (numba compilation / cache load) is reported separately.
"""

from __future__ import annotations

import time

import numpy as np

from ezr.provenance import print_provenance
from ezr.robots.ik import CoMIK
from ezr.robots.model import load_model, standing_robot_params

DT = 0.001
STEPS = 20
STEP_S = 0.6  # 0.4 s single + 0.2 s double support
STRIDE_M = 0.10


def walk_like_targets() -> tuple[np.ndarray, ...]:
    """CoM swaying and advancing, feet alternately lifted and moved forward."""
    params = standing_robot_params()
    t = np.arange(0.0, STEPS * STEP_S, DT)
    n = t.size
    phase = (t % STEP_S) / STEP_S
    step = np.floor(t / STEP_S).astype(int)
    com = np.zeros((n, 3))
    com[:, 0] = STRIDE_M * t / STEP_S * 0.5
    com[:, 1] = 0.04 * np.sin(np.pi * t / STEP_S)
    com[:, 2] = params.com_height_m - 0.01
    feet = {}
    for side, y, parity in (("left", 0.08, 1), ("right", -0.08, 0)):
        foot = np.zeros((n, 3))
        foot[:, 1] = y
        moving = (step % 2 == parity) & (phase < 2 / 3)
        s = np.where(moving, phase * 1.5, 1.0)
        n_done = (step + (1 - parity)) // 2
        base = STRIDE_M * n_done
        foot[:, 0] = np.where(
            step % 2 == parity, base + STRIDE_M * (s - np.sin(2 * np.pi * s) / (2 * np.pi)), base
        )
        foot[:, 0] -= STRIDE_M * 0.5 * parity
        foot[:, 2] = np.where(moving, 0.03 * np.sin(np.pi * s) ** 2, 0.0)
        feet[side] = foot
    return t, com, feet["left"], feet["right"]


def main() -> None:
    print_provenance()
    ik = CoMIK(load_model(scene=False))
    t, com, left, right = walk_like_targets()
    start = time.perf_counter()
    ik.solve_pattern(t[:10], com[:10], left[:10], right[:10])
    first = time.perf_counter() - start
    best = np.inf
    for _ in range(5):
        start = time.perf_counter()
        result = ik.solve_pattern(t, com, left, right)
        best = min(best, time.perf_counter() - start)
    n = t.size
    it = result.iterations
    print(f"first call (compile/cache load): {first:.3f} s")
    print(f"samples: {n} ({t[-1] + DT:.1f} s of motion at {DT * 1e3:.0f} ms, {STEPS} steps)")
    print(f"solve_pattern: {best:.3f} s total, {best / n * 1e6:.2f} us per sample (best of 5)")
    print(f"iterations per sample: mean {it.mean():.2f}, max {it.max()}")
    start = time.perf_counter()
    for k in range(200):
        ik.solve(com[k] - right[k], left[k] - right[k])
    single = (time.perf_counter() - start) / 200
    print(f"single solve() from the stand keyframe: {single * 1e6:.1f} us")
    # The stabilizer's online solve: each sample from the previous sample's solution.
    q = result.q
    best = np.inf
    for _ in range(5):
        start = time.perf_counter()
        for k in range(1, 2001):
            ik.solve_sample(com[k], left[k], right[k], q[k - 1])
        best = min(best, (time.perf_counter() - start) / 2000)
    print(f"online solve_sample() from the previous sample: {best * 1e6:.2f} us (best of 5)")


if __name__ == "__main__":
    main()
