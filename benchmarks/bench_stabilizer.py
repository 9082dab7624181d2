"""Cost of the closed loop's controller per 1 ms control tick (target: <= 100 us).

Run: ``.venv/bin/python benchmarks/bench_stabilizer.py``. Simulates the default
10-step ``multibody`` walk with the DCM stabilizer and times, per tick, the controller's
three parts separately and together: the estimator (sensors to CoM, DCM, ZMP, contacts),
the whole stabilizer call (estimator, DCM feedback, foot control and the online IK) and,
for scale, MuJoCo's physics step. Prints median and 95th percentile [us].
"""

from __future__ import annotations

import time

import numpy as np

from ezr.control.dcm import DcmStabilizer
from ezr.params import Config
from ezr.params.loop import StabilizerParams
from ezr.pipeline import plan_pattern
from ezr.provenance import print_provenance
from ezr.sim.simulate import simulate


class _Timed(DcmStabilizer):
    """The DCM stabilizer, timing each call and its estimator."""

    def start(self, reference):  # type: ignore[no-untyped-def]
        super().start(reference)
        self.calls: list[float] = []
        self.estimates: list[float] = []
        update = self.estimator.update

        def timed_update(record, com_offset_acc=None):  # type: ignore[no-untyped-def]
            t0 = time.perf_counter()
            out = update(record, com_offset_acc)
            self.estimates.append(time.perf_counter() - t0)
            return out

        self.estimator.update = timed_update  # type: ignore[method-assign]

    def __call__(self, k, record, ctrl):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        super().__call__(k, record, ctrl)
        self.calls.append(time.perf_counter() - t0)


def main() -> None:
    print_provenance()
    pattern = plan_pattern(Config().replace(planner={"iamr_mode": "multibody"}))
    stab = _Timed(StabilizerParams(type="dcm"))
    simulate(pattern, stabilizer=stab)  # warm-up (compilation)
    stab = _Timed(StabilizerParams(type="dcm"))
    t0 = time.perf_counter()
    result = simulate(pattern, stabilizer=stab)
    wall = time.perf_counter() - t0
    t1 = time.perf_counter()
    simulate(pattern)
    wall_open = time.perf_counter() - t1
    n = len(result)
    for name, values in (("estimator", stab.estimates), ("stabilizer tick (all)", stab.calls)):
        us = 1e6 * np.asarray(values)
        print(f"{name:24s} median {np.median(us):7.1f} us, p95 {np.percentile(us, 95):7.1f} us")
    extra = 1e6 * (wall - wall_open) / n
    print(f"closed-loop run {wall:.2f} s, open loop {wall_open:.2f} s for {n} ticks: "
          f"{extra:.1f} us per tick more (sensor reading included)")  # fmt: skip


if __name__ == "__main__":
    main()
