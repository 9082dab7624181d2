"""Wall and CPU time of ``ezr plan`` from a fresh process, and the floor under it.

Run: ``.venv/bin/python benchmarks/bench_cli.py [--runs 5] [--steps 2 20] [--against SRC]
[--idle]``

Each run is a new process (``python -m ezr.cli plan --steps N --out DIR``, numba's cache
warm), timed by its wall clock and the CPU time it and its figure worker used (user and
system, :func:`resource.getrusage` of the children). ``--against SRC`` runs a second
source tree (another checkout's ``src``) alternately with this one, so that both see the
same load on a shared machine; with ``--idle`` each round waits (at most two minutes) for
the CPUs to be idle first, so that another job's bursts fall between rounds rather than
in them. The floor is what any ``ezr plan`` pays before ezr's own
work: Python, numpy, numba with one cached kernel loaded (numba's first load of cached
code initializes its compiler target and imports ``scipy.linalg``), and MuJoCo with the
robot's model compiled.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ezr.provenance import print_provenance

#: The floor's child: stack imports, one cached numba kernel loaded and called, a model.
_FLOOR = """
import sys
import numpy as np
import numba

@numba.njit(cache=True)
def total(x):
    s = 0.0
    for v in x:
        s += v
    return s

total(np.ones(3))
import mujoco
mujoco.MjModel.from_xml_path(sys.argv[1])
"""

SRC = Path(__file__).resolve().parents[1] / "src"


def _timed(argv: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU (user + system) seconds of one child process and its children."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _cpu_idle(seconds: float = 2.0) -> float:
    """The CPUs' idle share over ``seconds`` (Linux ``/proc/stat``)."""

    def read() -> tuple[int, int]:
        with open("/proc/stat", encoding="ascii") as f:
            ticks = [int(v) for v in f.readline().split()[1:]]
        return ticks[3] + ticks[4], sum(ticks)

    idle, total = read()
    time.sleep(seconds)
    idle2, total2 = read()
    return (idle2 - idle) / max(total2 - total, 1)


def _wait_idle(share: float = 0.95, most_s: float = 120.0) -> None:
    start = time.perf_counter()
    while _cpu_idle() < share and time.perf_counter() - start < most_s:
        pass


def _plan(src: Path, steps: int, out: Path) -> tuple[float, float]:
    env = {**os.environ, "PYTHONPATH": str(src)}
    argv = [sys.executable, "-m", "ezr.cli", "plan", "--steps", str(steps), "--out", str(out)]
    return _timed(argv, env)


def _floor(root: Path) -> tuple[float, float]:
    scene = SRC / "ezr" / "robots" / "models" / "mari3" / "scene.xml"
    script = root / "floor.py"
    script.write_text(_FLOOR, encoding="utf-8")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(root / "numba")}
    return _timed([sys.executable, str(script), str(scene)], env)


def _line(label: str, runs: list[tuple[float, float]]) -> str:
    walls, cpus = [w for w, _ in runs], [c for _, c in runs]
    return (
        f"| {label} | {min(walls):.2f} / {statistics.median(walls):.2f} s "
        f"| {min(cpus):.2f} / {statistics.median(cpus):.2f} s |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs of each command")
    parser.add_argument("--steps", type=int, nargs="+", default=[2, 20], help="walks timed")
    parser.add_argument("--against", type=Path, help="a second source tree, run alternately")
    parser.add_argument("--idle", action="store_true", help="start each round on idle CPUs")
    args = parser.parse_args()
    print_provenance()
    trees = {"this": SRC} | ({} if args.against is None else {"against": args.against})
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _floor(root)  # fills the floor kernel's cache
        rows: dict[str, list[tuple[float, float]]] = {"floor": []}
        for _ in range(args.runs):
            if args.idle:
                _wait_idle()
            rows["floor"].append(_floor(root))
        for src in trees.values():  # a warm-up run each
            _plan(src, args.steps[0], root / "warm")
        for steps in args.steps:
            for run in range(args.runs):
                if args.idle:
                    _wait_idle()
                order = list(trees.items())
                for name, src in order if run % 2 == 0 else order[::-1]:
                    rows.setdefault(f"`ezr plan --steps {steps}` ({name})", []).append(
                        _plan(src, steps, root / f"{name}-{steps}")
                    )
    when = ", each round on idle CPUs" if args.idle else ""
    print(f"\n{args.runs} runs each, alternated{when}\n")
    print("| command | wall, min / median | CPU (user + system), min / median |")
    print("|---|---|---|")
    for label, runs in rows.items():
        print(_line(label, runs))


if __name__ == "__main__":
    main()
