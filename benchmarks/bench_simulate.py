"""Speed of the MuJoCo closed loop on a ~10 s walk (13 steps, plus 0.5 s of standing).

Run: ``MUJOCO_GL=egl .venv/bin/python benchmarks/bench_simulate.py``. Prints the wall time
and the real-time factor (simulated seconds per wall second) of

1. the physics alone (servo targets and ``mj_step``, 1 ms step; no measurement),
2. :func:`ezr.sim.simulate.simulate` with every measurement, no video,
3. the same with the 640x360, 30 frame/s MP4 video.

The fall detector is told not to stop the run, so every variant simulates the whole walk
whatever the robot does (it does fall; see ``fell`` below).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from ezr.params import Config
from ezr.pipeline import plan_pattern
from ezr.provenance import print_provenance
from ezr.sim.loop import _ClosedLoop
from ezr.sim.simulate import simulate

STEPS = 13  # 1 + 13*0.4 + 12*0.2 + 1 = 9.6 s of walk
REPEAT = 3


def physics_only(pattern) -> tuple[float, float]:
    best = float("inf")
    for _ in range(REPEAT):
        loop = _ClosedLoop(pattern, None, None)
        start = time.perf_counter()
        for _ in range(len(loop)):
            loop.step()
            loop.finish_step()
        best = min(best, time.perf_counter() - start)
    return best, float(loop.t[-1] - loop.t[0])


def main() -> None:
    print_provenance()
    pattern = plan_pattern(Config().replace(gait={"steps": STEPS}))
    simulate(pattern)  # warm up (imports, first model load)

    wall, sim_s = physics_only(pattern)
    print(f"simulated time {sim_s:.2f} s ({STEPS} steps + 0.5 s standing), 1 ms physics step")
    print(f"  physics only                : {wall:6.2f} s wall  {sim_s / wall:6.1f}x real time")

    best = float("inf")
    for _ in range(REPEAT):
        start = time.perf_counter()
        result = simulate(pattern, stop_on_fall=False)
        best = min(best, time.perf_counter() - start)
    print(f"  with measurements           : {best:6.2f} s wall  {sim_s / best:6.1f}x real time")

    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        filmed = simulate(pattern, stop_on_fall=False, video_path=Path(tmp) / "walk.mp4")
        wall_v = time.perf_counter() - start
        size = Path(filmed.meta["video_path"]).stat().st_size
    frames = int(sim_s * 30) + 1
    print(
        f"  with measurements + video   : {wall_v:6.2f} s wall  {sim_s / wall_v:6.1f}x real time"
        f"  ({frames} frames 640x360, {1000 * (wall_v - best) / frames:.0f} ms/frame, "
        f"{size / 1e6:.1f} MB)"
    )
    m = result.metrics()
    print(f"  fell: {m['fell']} at t={m['fall_time_s']} s (the run was continued to the end)")


if __name__ == "__main__":
    main()
