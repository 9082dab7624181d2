"""A `multibody` plan iterated on a coarse grid first: how fast, and how far from today's.

Run: ``.venv/bin/python benchmarks/multibody_coarse.py [--robots g1 talos mari3]
[--steps 20] [--coarse-ms 5 10] [--repeats 3]``.

The shipped iteration (:func:`ezr.consistency.plan_multibody`) runs every pass at the
plan's 1 ms: plan, CoM-based IK, centroidal L̇. This benchmark measures a design that
is not in the planner: the whole iteration first at a coarser step (``planner.dt_s`` of
``--coarse-ms``, the same walk's timeline, 5-10× fewer samples), then at 1 ms from the
coarse plan's L̇ and joint motion, interpolated in time, until the same tolerance
(``multibody_tol_m``) holds at 1 ms. It prints, per robot and coarse step: the time of
both (best of ``--repeats`` after a warm-up), the ratio, the passes at each step, and how
far the coarse-started pattern is from the shipped one (CoM, ZMP reference, joints) and
from its own reference (the multibody ZMP error of its last pass). It changes nothing in
``ezr``: it calls the iteration's own pieces.
"""

from __future__ import annotations

import argparse
from types import SimpleNamespace
from typing import Any

import numpy as np

from bench_multibody import best
from ezr import robots, walk
from ezr.consistency import _Anderson, _solve_pass, plan_multibody
from ezr.errors import ConvergenceError
from ezr.params import Config
from ezr.pattern import SUPPORT_DOUBLE, Pattern
from ezr.planning.planner import plan, walk_layout
from ezr.provenance import print_provenance
from ezr.robots.centroidal import Centroidal
from ezr.robots.leg_ik import LegIK, make_ik


def _interp(t: np.ndarray, tc: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Column by column linear interpolation of ``values`` (at ``tc``) at ``t``."""
    return np.column_stack([np.interp(t, tc, values[:, j]) for j in range(values.shape[1])])


def coarse_then_fine(config: Config, model: Any, coarse_s: float) -> tuple[Pattern, list[int]]:
    """The iteration at ``coarse_s``, then at the config's step from its interpolation.

    Returns the fine pattern (its joints in ``q``) and the passes taken at each step.
    """
    coarse = plan_multibody(config.replace(planner={"dt_s": coarse_s}), model)
    rough = coarse.pattern
    planner = config.planner
    ik = make_ik(model, config.robot.name)
    dynamics = Centroidal(model, frozen=ik.q_stand[7:] if isinstance(ik, LegIK) else None)
    weight = config.robot.mass_kg * planner.gravity_mps2
    layout = walk_layout(config)
    n = layout.timeline.samples()
    t = np.arange(n) * planner.dt_s
    u = _interp(t, rough.t, rough.iamr)
    motion: Any = SimpleNamespace(q=_interp(t, rough.t, rough.q),
                                  base_pos=_interp(t, rough.t, rough.base_pos))  # fmt: skip
    update = _Anderson(planner.multibody_anderson_depth)
    rows = slice(0, n)
    for k in range(1, planner.multibody_max_iter + 1):
        pattern = plan(config, iamr_input=u, layout=layout)
        motion, centroidal, change, exact = _solve_pass(
            ik, dynamics, pattern, motion, u, weight, planner.multibody_tol_m, rows
        )
        if exact and change <= planner.multibody_tol_m:
            pattern = pattern.with_joints(motion.q, (), motion.base_pos, motion.base_quat)
            single = pattern.support != SUPPORT_DOUBLE
            pattern.meta["zmp_error_max_m"] = float(
                np.max(np.abs(centroidal.zmp[single] - pattern.zmp_ref[single]))
            )
            return pattern, [len(coarse.passes), k]
        u = update(u, centroidal.angmom_rate[:, :2])
    raise ConvergenceError(f"the 1 ms iteration from the {coarse_s * 1e3:g} ms plan: {k} passes")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["g1", "talos", "mari3"])
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--coarse-ms", type=float, nargs="+", default=[5.0, 10.0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print_provenance()
    print("| robot | coarse step | shipped s | coarse-started s | ratio | passes coarse + 1 ms "
          "| shipped passes | CoM max diff mm | ZMP ref max diff mm | joints max diff rad "
          "| own ZMP error max mm (shipped) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for robot in args.robots:
        config = robots.config(robot).replace(gait={"steps": args.steps},
                                              planner={"iamr_mode": "multibody"})  # fmt: skip
        model = walk.models(robot).planning
        shipped = plan_multibody(config, model)
        base = shipped.pattern
        t_ship = best(lambda c=config, m=model: plan_multibody(c, m), args.repeats)
        single = base.support != SUPPORT_DOUBLE
        own = max(max(p["max_x_m"], p["max_y_m"]) for p in shipped.passes[-1:])
        for ms in args.coarse_ms:
            try:
                fine, passes = coarse_then_fine(config, model, ms * 1e-3)
            except ConvergenceError as exc:
                print(f"| {robot} | {ms:g} ms | {t_ship:.3f} | did not converge: {exc} |")
                continue
            t_fast = best(lambda c=config, m=model, h=ms: coarse_then_fine(c, m, h * 1e-3),
                           args.repeats)  # fmt: skip
            com = np.max(np.abs(fine.com_pos - base.com_pos)) * 1e3
            zmp = np.max(np.abs(fine.zmp_ref[single] - base.zmp_ref[single])) * 1e3
            joints = np.max(np.abs(fine.q - base.q))
            print(f"| {robot} | {ms:g} ms | {t_ship:.3f} | {t_fast:.3f} | {t_ship / t_fast:.2f}× "
                  f"| {passes[0]} + {passes[1]} | {len(shipped.passes)} | {com:.4f} | {zmp:.4f} "
                  f"| {joints:.2e} | {fine.meta['zmp_error_max_m'] * 1e3:.4f} "
                  f"({own * 1e3:.4f}) |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
