"""Cold start: a CLI command's wall time with numba's cache empty, then warm, and what compiles.

Run: ``.venv/bin/python benchmarks/cold_start.py [--runs 2] [--top 15] [-- plan --steps 2]``

The command (``ezr plan --steps 2`` by default) runs in a fresh process with
``NUMBA_CACHE_DIR`` pointing at an empty folder, as on the first call after an install,
then ``--runs`` times more on the cache that run filled. The first run also records
numba's compile events (:mod:`numba.core.event`): the time each function's compilation
took, less that of the functions it compiled inside it, the largest ``--top`` printed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ezr.provenance import print_provenance

#: Runs in the child: the CLI with numba's compile events timed into ``$EZR_COMPILE_LOG``.
_CHILD = """
import json, os, sys, time
from collections import defaultdict
from numba.core import event

own, stack = defaultdict(float), []

def _name(d):
    return d.py_func.__module__ + "." + d.py_func.__qualname__

class _Timer(event.Listener):
    def on_start(self, ev):
        stack.append([_name(ev.data["dispatcher"]), time.perf_counter(), 0.0])

    def on_end(self, ev):
        name, start, inner = stack.pop()
        took = time.perf_counter() - start
        own[name] += took - inner
        if stack:
            stack[-1][2] += took

event.register("numba:compile", _Timer())
from ezr.cli import main
sys.argv = ["ezr", *sys.argv[1:]]
try:
    main()
finally:
    with open(os.environ["EZR_COMPILE_LOG"], "w") as f:
        json.dump(own, f)
"""


def _run(args: list[str], cache: Path, log: Path) -> float:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "EZR_COMPILE_LOG": str(log)}
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", _CHILD, *args], env=env, check=True,
                   stdout=subprocess.DEVNULL)  # fmt: skip
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2, help="warm runs after the cold one")
    parser.add_argument("--top", type=int, default=15, help="compiled functions listed")
    parser.add_argument("command", nargs="*", default=["plan", "--steps", "2"])
    args = parser.parse_args()
    print_provenance()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        command = [*args.command, "--out", str(root / "out")]
        log = root / "compile.json"
        cold = _run(command, root / "numba", log)
        own = json.loads(log.read_text(encoding="utf-8"))
        warm = [_run(command, root / "numba", root / "warm.json") for _ in range(args.runs)]
    print(f"\n`ezr {' '.join(args.command)}`: cold {cold:.1f} s (numba's cache empty), "
          f"warm {', '.join(f'{w:.1f}' for w in warm)} s")  # fmt: skip
    print(f"compiled: {len(own)} functions, {sum(own.values()):.1f} s in all\n")
    print("| compile s | function |")
    print("|---|---|")
    for name, took in sorted(own.items(), key=lambda item: -item[1])[: args.top]:
        print(f"| {took:.2f} | `{name}` |")


if __name__ == "__main__":
    main()
