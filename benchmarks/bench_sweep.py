"""The sweep's overhead per walk, its scaling from 1 to 2 workers, and memory per worker.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [--walks 24] [--steps 6] [--repeat 2]``.

The same walks (strides × modes, open loop, ideal profile) are run three ways, in turn,
``--repeat`` times (best of each kept, since a shared machine's speed drifts): directly in this
process (``run_walk`` in a loop, after one warm-up walk), by ``run_sweep`` on a
``LocalCluster`` of 1 worker, and on one of 2 workers, each into a fresh folder. For a
sweep, *steady* is the time from its first finished walk to its last (cluster start and
the workers' first imports excluded), *start* the time to the first finished walk less
that walk's own time. Two overheads per walk, from the 1-worker run: the machinery's
(steady time less the walks' own time in the worker, per walk) and the whole (steady
time per walk against the direct time per walk), each as a share of a direct walk.
Memory: the resident set of each worker after running the walks (``psutil``, via
``Client.run``).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from ezr.provenance import print_provenance

os.environ.setdefault("MUJOCO_GL", "egl")


def _spec(walks: int, steps: int):
    from ezr.sweep.spec import spec_from_dict

    strides = [round(0.04 + 0.01 * i, 3) for i in range(walks // 2)]
    return spec_from_dict({
        "sweep": {"name": "bench", "steps": steps, "modes": ["euler", "zero"]},
        "axis": [{"key": "gait.stride_m", "values": strides}],
    })  # fmt: skip


def _sweep(spec, workers: int) -> dict[str, float]:
    from ezr.sweep.run import run_sweep

    stamps: list[tuple[float, float]] = []
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        outcome = run_sweep(spec, Path(folder), workers=workers, progress=False,
                            on_row=lambda r: stamps.append((time.perf_counter(),
                                                            r["walk_wall_s"])))  # fmt: skip
        wall = time.perf_counter() - start
    assert outcome.ran == len(stamps) and outcome.errors == 0
    n = len(stamps)
    steady = stamps[-1][0] - stamps[0][0]
    own = sum(w for _, w in stamps)
    return {
        "wall_s": wall,
        "start_s": stamps[0][0] - start - stamps[0][1],
        "steady_s": steady,
        "walks": n,
        "own_s": own,
        # walks per second over the steady part (n - 1 walks finished in it)
        "steady_rate": (n - 1) / steady,
        "overhead_s": (steady - sum(w for _, w in stamps[1:])) / (n - 1),
    }


def _memory(spec, walks: int) -> list[float]:
    import psutil
    from dask.distributed import Client, LocalCluster

    from ezr.sweep.walk import run_walk

    payloads = [w.payload() for w in spec.walks()][:walks]
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as cluster,
        Client(cluster) as client,
    ):
        client.gather(client.map(run_walk, payloads))
        rss = client.run(lambda: psutil.Process().memory_info().rss)
    return [v / 2**20 for v in rss.values()]


def main() -> None:
    print_provenance()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--walks", type=int, default=24)
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    from ezr.sweep.walk import run_walk

    spec = _spec(args.walks, args.steps)
    walks = spec.walks()
    run_walk(walks[0].payload())  # warm-up: imports, compiled code from numba's cache
    runs: dict[str, list] = {"direct": [], "one": [], "two": []}
    for i in range(args.repeat):
        t0 = time.perf_counter()
        for w in walks:
            run_walk(w.payload())
        runs["direct"].append(time.perf_counter() - t0)
        runs["one"].append(_sweep(spec, 1))
        runs["two"].append(_sweep(spec, 2))
        one, two = runs["one"][-1], runs["two"][-1]
        print(
            f"repeat {i + 1}: direct {len(walks) / runs['direct'][-1]:.3f} walks/s, "
            f"1 worker {one['steady_rate']:.3f}, 2 workers {two['steady_rate']:.3f} "
            f"(steady): 2/1 = {two['steady_rate'] / one['steady_rate']:.2f}x",
            flush=True,
        )
    direct_wall = min(runs["direct"])
    one = max(runs["one"], key=lambda r: r["steady_rate"])
    two = max(runs["two"], key=lambda r: r["steady_rate"])
    memory = _memory(spec, len(walks))
    mean = direct_wall / len(walks)
    print(f"{len(walks)} walks of {args.steps} steps (strides x euler/zero, open loop), "
          f"best of {args.repeat}")  # fmt: skip
    print(f"direct, in this process:   {direct_wall:6.2f} s, {mean:.3f} s per walk")
    for name, r in (("sweep, 1 worker", one), ("sweep, 2 workers", two)):
        print(
            f"{name + ':':26} {r['wall_s']:6.2f} s in all (start {r['start_s']:.2f} s), "
            f"steady {r['steady_rate']:.3f} walks/s, walks' own time {r['own_s']:.2f} s"
        )
    overhead = one["overhead_s"]
    print(
        f"overhead per walk (1 worker): machinery {overhead * 1e3:.1f} ms = "
        f"{100 * overhead / mean:.1f} % of a walk; in all "
        f"{100 * (1 / one['steady_rate'] / mean - 1):.1f} % (the walk in a worker process)"
    )
    print(f"2 workers / 1 worker: steady {two['steady_rate'] / one['steady_rate']:.2f}x, "
          f"in all {one['wall_s'] / two['wall_s']:.2f}x")  # fmt: skip
    print(f"walks per core-second (2 workers, steady): {two['steady_rate'] / 2:.3f}")
    print("worker memory after the walks: " + ", ".join(f"{m:.0f} MiB" for m in memory))


if __name__ == "__main__":
    main()
