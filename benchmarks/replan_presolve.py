"""A design measured for the one-body replan's shooting: a coarse-grid pre-solve, then 1 ms.

Run: ``.venv/bin/python benchmarks/replan_presolve.py [--robots mari3 g1 talos]
[--modes euler] [--coarse 5 10] [--repeats 8]`` (about a minute).

The replan of ``bench_replan.py`` (the first touch-down of its 0.2 m/s turning command),
with every single support's shooting (:func:`ezr.planning.shooting.shoot`, patched here,
not in the planner) first solved on a grid ``--coarse`` times coarser than the plan's
(from the same guess and LIPM Jacobian), then, with and without the Jacobian
differenced on that grid at its answer, at the plan's own step from the coarse answer.
Per row: the best replan time against the shipped shooting's (the same repeats,
alternated), the RK4 integrations at the plan's step and on the coarse grid, and the
replanned reference's largest change (CoM, ZMP [m], joints [rad]) from the shipped one.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import ezr.planning.single_support as single_support
from bench_replan import _replanner_at_touchdown
from ezr.planning import shooting
from ezr.provenance import print_provenance

SHIPPED = single_support.shoot


def _presolving(factor: int, jacobian: bool, counts: dict[str, int]) -> Callable[..., Any]:
    """The shooting with a coarse pre-solve; integrations counted in ``counts``."""

    def shoot(th0, ph0, guess, end, p, u, dt, n, tol, max_iter, fd_step, jac0, out, vh):  # type: ignore[no-untyped-def]
        f = next((f for f in (factor, 5, 4, 2) if n % f == 0), 1)  # the grid divides n
        if f > 1:
            nc, uc = n // f, np.ascontiguousarray(u[::f])
            coarse = np.empty((nc + 1, 6))
            r0, r1, _, evaluations, _, _ = SHIPPED(
                th0, ph0, guess, end, p, uc, dt * f, nc, tol, max_iter, fd_step, jac0, coarse, vh
            )
            counts["coarse"] += evaluations
            guess = np.array([r0, r1])
            if jacobian:
                e0, e1 = shooting._residual_into(th0, ph0, r0, r1, end, p, uc, dt * f, nc, coarse,
                                                 vh)  # fmt: skip
                j = shooting._fd_jacobian(th0, ph0, r0, r1, e0, e1, end, p, uc, dt * f, nc,
                                          fd_step, vh)  # fmt: skip
                jac0 = np.array([[j[0], j[1]], [j[2], j[3]]])
                counts["coarse"] += 3
        result = SHIPPED(th0, ph0, guess, end, p, u, dt, n, tol, max_iter, fd_step, jac0, out, vh)
        counts["fine"] += result[3]
        return result

    return shoot


def _replan(robot: str, mode: str, shoot: Callable[..., Any]) -> tuple[float, list[np.ndarray]]:
    """One replan's time and reference, ``shoot`` its shooting (the walk's first plan the
    shipped one's)."""
    replanner, k0 = _replanner_at_touchdown(robot, mode)
    single_support.shoot = shoot
    try:
        start = time.perf_counter()
        replanner(k0)
        elapsed = time.perf_counter() - start
    finally:
        single_support.shoot = SHIPPED
    ref = replanner._stabilizer.ref
    return elapsed, [np.array(ref.com), np.array(ref.zmp), np.array(ref.q)]


def _counting(counts: dict[str, int]) -> Callable[..., Any]:
    def shoot(*args: Any) -> Any:
        result = SHIPPED(*args)
        counts["fine"] += result[3]
        return result

    return shoot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["mari3", "g1", "talos"])
    parser.add_argument("--modes", nargs="+", default=["euler"])
    parser.add_argument("--coarse", nargs="+", type=int, default=[5, 10])
    parser.add_argument("--repeats", type=int, default=8)
    args = parser.parse_args()
    print_provenance()
    print("\n| robot | mode | pre-solve | replan ms, best (shipped) | integrations at 1 ms / "
          "coarse (shipped at 1 ms) | largest change: CoM, ZMP m; joints rad |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for robot in args.robots:
        for mode in args.modes:
            _replan(robot, mode, SHIPPED)  # warm-up
            for factor in args.coarse:
                for jacobian in (False, True):
                    counts = {"fine": 0, "coarse": 0}
                    shipped_counts = {"fine": 0, "coarse": 0}
                    best, best_shipped = np.inf, np.inf
                    for _ in range(args.repeats):
                        counts.update(fine=0, coarse=0)
                        shipped_counts.update(fine=0)
                        t0, ref0 = _replan(robot, mode, _counting(shipped_counts))
                        t1, ref1 = _replan(robot, mode, _presolving(factor, jacobian, counts))
                        best_shipped, best = min(best_shipped, t0), min(best, t1)
                    pairs = zip(ref0, ref1, strict=True)
                    change = ", ".join(f"{np.max(np.abs(a - b)):.1e}" for a, b in pairs)
                    label = f"{factor}× grid" + (", its Jacobian" if jacobian else "")
                    times = f"{1e3 * best:.1f} ({1e3 * best_shipped:.1f})"
                    counted = f"{counts['fine']} / {counts['coarse']} ({shipped_counts['fine']})"
                    print(f"| {robot} | {mode} | {label} | {times} | {counted} | {change} |",
                          flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
