"""Which part of the controller's model error fells the soft G1 on the hardware profile.

Run: ``.venv/bin/python benchmarks/g1_model_error.py [--seeds 3 5] [--steps 20]
[--grid MM ...]`` (about 2 minutes; with ``--grid``, ``k`` shifts make ``k²`` walks a
seed instead). ``g1``'s default gait, ``multibody`` + ``dcm``, on the hardware
profile's draws ``--seeds``; the simulated robot has the draw's link mass and CoM errors
(:func:`ezr.sim.loop.simulated_model`), the controller the nominal model, except where a
row gives it the draw's true robot (its model, rebuilt from the same draw):

* ``entry``: the registry entry as it is (the CoM calibration measures the offset);
* ``no calibration``: ``com_calibration_s = 0``;
* ``true model``: the controller's model is the true robot's (estimate, IK, torques);
* ``true model for the torques``: only the feed-forward torques and the load split from
  the true robot's inverse dynamics;
* ``true model for the IK``: only the online IK on the true robot;
* ``estimate corrected``: the estimated CoM and DCM moved by the true robot's horizontal
  CoM offset (at the stand posture), the model nominal;
* ``root moved by the true offset``: the nominal model with its root body's CoM moved so
  that the whole robot's moves by the true offset, from the start;
* ``calibration given the true offset``: the calibration as in the entry, its measured
  offset replaced by the true one;
* with ``--grid``, ``calibration given the true offset + (dx, dy)`` for every pair of the
  shifts (mm): how much the walk turns on the calibration's precision.

It prints the true and the measured offsets, and per row: fell, ZMP inside and on the
edge, foot tilt.
"""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Callable, Iterator

import mujoco
import numpy as np

from ezr import walk
from ezr.control import calibration, estimator
from ezr.control.calibration import ComCalibration
from ezr.provenance import print_provenance
from ezr.robots import get_robot
from ezr.sim.loop import simulated_model
from ezr.sim.profile import HARDWARE
from ezr.sim.simulate import simulate

ROBOT = "g1"


def _com(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    return data.subtree_com[0].copy()


@contextlib.contextmanager
def _patched(owner: object, name: str, make: Callable[[Callable], Callable]) -> Iterator[None]:
    original = getattr(owner, name)
    setattr(owner, name, make(original))
    try:
        yield
    finally:
        setattr(owner, name, original)


def _walk(config, models, stabilizer_models, seed: int) -> str:  # type: ignore[no-untyped-def]
    stabilizer = walk.make_stabilizer(config, stabilizer_models)
    result = simulate(walk.plan(config, models).pattern, model=models.scene,
                      stabilizer=stabilizer, profile=HARDWARE, seed=seed)  # fmt: skip
    m = result.metrics()
    fell = f"yes ({result.fall_time:.2f} s)" if result.fell else "no"
    return (f"{fell} | {100 * m['zmp_inside_support_ratio']:.1f} | "
            f"{100 * m['zmp_on_edge_ratio']:.1f} | {m['foot_tilt_max_deg']:.2f}")  # fmt: skip


def _draw(seed: int, steps: int):  # type: ignore[no-untyped-def]
    """The models, the walk's config, the draw's true robot and its CoM offset at the stand
    posture."""
    models = walk.models(ROBOT)
    config = (
        get_robot(ROBOT)
        .config()
        .replace(
            gait={"steps": steps}, planner={"iamr_mode": "multibody"}, stabilizer={"type": "dcm"}
        )
    )
    true = simulated_model(models.planning, HARDWARE, np.random.default_rng(seed))
    data = mujoco.MjData(models.scene)
    mujoco.mj_resetDataKeyframe(models.scene, data, 0)
    offset = (_com(true, data.qpos) - _com(models.planning, data.qpos))[:2]
    return models, config, true, offset


def _rows(seed: int, steps: int) -> Iterator[tuple[str, str]]:
    models, config, true, offset = _draw(seed, steps)
    yield "true offset at the stand posture [mm]", str(np.round(1000 * offset, 2))
    measured: list[np.ndarray] = []

    def record(original: Callable) -> Callable:
        def call(self: ComCalibration, k: int, est: estimator.Estimate) -> bool:
            ended = original(self, k, est)
            if ended:
                measured.append(self.offset.copy())
            return ended

        return call

    with _patched(calibration.ComCalibration, "__call__", record):
        yield "entry", _walk(config, models, models, seed)
    yield "measured offset [mm]", str(np.round(1000 * measured[-1], 2))
    off = config.replace(stabilizer={"com_calibration_s": 0.0})
    yield "no calibration", _walk(off, models, models, seed)
    yield "true model", _walk(off, models, walk.Models(true, models.scene), seed)
    yield from _partial_rows(off, models, true, offset, seed)


def _partial_rows(  # type: ignore[no-untyped-def]
    config, models, true, offset, seed: int
) -> Iterator[tuple[str, str]]:
    from ezr.control import feedforward
    from ezr.robots import leg_ik

    def torques(original: Callable) -> Callable:
        return lambda model, ref, sites: original(true, ref, sites)

    with _patched(feedforward, "inverse_dynamics", torques):
        yield "true model for the torques", _walk(config, models, models, seed)

    def ik(original: Callable) -> Callable:
        return lambda model, robot: original(true, robot)

    with _patched(leg_ik, "make_ik", ik):
        yield "true model for the IK", _walk(config, models, models, seed)

    def corrected(original: Callable) -> Callable:
        def update(self: estimator.Estimator, *args: object) -> estimator.Estimate:
            est = original(self, *args)
            est.com[:2] += offset
            est.dcm += offset
            return est

        return update

    with _patched(estimator.Estimator, "update", corrected):
        yield "estimate corrected", _walk(config, models, models, seed)
    cal = ComCalibration.__new__(ComCalibration)  # its offset given, not measured
    cal.offset = offset
    moved = walk.Models(cal.calibrated(models.planning, np.eye(3).ravel()), models.scene)
    yield "root moved by the true offset", _walk(config, models, moved, seed)  # upright root

    entry = config.replace(stabilizer={"com_calibration_s": 0.7})
    yield "calibration given the true offset", _given(entry, models, offset, seed)


def _given(config, models, offset: np.ndarray, seed: int) -> str:  # type: ignore[no-untyped-def]
    """The walk with the calibration's measured offset replaced by ``offset``."""

    def given(original: Callable) -> Callable:
        def call(self: ComCalibration, k: int, est: estimator.Estimate) -> bool:
            ended = original(self, k, est)
            if ended:
                self.offset = offset.copy()
            return ended

        return call

    with _patched(calibration.ComCalibration, "__call__", given):
        return _walk(config, models, models, seed)


def _grid_rows(seed: int, steps: int, shifts_mm: list[float]) -> Iterator[tuple[str, str]]:
    models, config, _, offset = _draw(seed, steps)
    for dx in shifts_mm:
        for dy in shifts_mm:
            shifted = offset + 1e-3 * np.array([dx, dy])
            label = f"calibration given the true offset + ({dx:+.1f}, {dy:+.1f}) mm"
            yield label, _given(config, models, shifted, seed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", nargs="*", type=int, default=[3, 5])
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--grid", nargs="*", type=float, default=[], metavar="MM")
    args = parser.parse_args()
    print_provenance()
    print(f"\n{ROBOT}, {args.steps} steps, multibody + dcm, hardware profile\n")
    print("| seed | controller | fell | inside % | edge % | tilt deg |")
    print("|---|---|---|---|---|---|")
    for seed in args.seeds:
        rows = _grid_rows(seed, args.steps, args.grid) if args.grid else _rows(seed, args.steps)
        for label, cells in rows:
            if "|" in cells:
                print(f"| {seed} | {label} | {cells} |", flush=True)
            else:
                print(f"| {seed} | {label}: {cells} | | | | |", flush=True)


if __name__ == "__main__":
    main()
