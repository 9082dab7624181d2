"""A fingerprint of ezr's behaviour: hashes of the demo's metrics and of a sweep's table.

Run: ``.venv/bin/python benchmarks/fingerprint.py [--out DIR]``. Runs ``ezr demo`` (the
default 10-step walk in ``euler``, ``zero``, ``multibody`` and ``multibody+dcm``) and
``ezr sweep`` over ``benchmarks/fingerprint.toml`` (24 pushed hardware-profile walks, 12
envelope walks), drops what differs between identical reruns (wall times, paths) and
prints a SHA-256 of each output. A refactoring that keeps the behaviour keeps the hashes.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from ezr.provenance import print_provenance

HERE = Path(__file__).resolve().parent
#: Entries that differ between identical runs.
VOLATILE = {"wall_time_s", "walk_wall_s", "video_path"}


def _strip(value: Any, ignore: frozenset[str]) -> Any:
    if isinstance(value, dict):
        return {
            k: _strip(v, ignore)
            for k, v in sorted(value.items())
            if k not in VOLATILE and k not in ignore
        }
    if isinstance(value, list):
        return [_strip(v, ignore) for v in value]
    return value


def _digest(value: Any, ignore: frozenset[str] = frozenset()) -> str:
    text = json.dumps(_strip(value, ignore), sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _run(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "ezr.cli", *args], check=True)


def main() -> None:
    print_provenance()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="keep the runs here")
    parser.add_argument(
        "--ignore",
        nargs="*",
        default=[],
        metavar="KEY",
        help="leave out these metrics and columns (ones a change added) to compare with "
        "the hashes from before it",
    )
    parser.add_argument(
        "--reuse", action="store_true", help="hash the runs already in --out, run nothing"
    )
    args = parser.parse_args()
    ignore = frozenset(args.ignore)
    out = args.out or Path(tempfile.mkdtemp(prefix="ezr-fingerprint-"))
    if not args.reuse:
        _run("demo", "--out", str(out / "demo"), "--no-progress")
        _run("sweep", "--spec", str(HERE / "fingerprint.toml"), "--out", str(out / "sweep"),
             "--workers", "2", "--no-progress")  # fmt: skip
    hashes: dict[str, str] = {}
    demo = json.loads((out / "demo" / "metrics.json").read_text())
    for label, metrics in demo.items():
        hashes[f"demo/{label}"] = _digest(metrics, ignore)
    with (out / "sweep" / "results.csv").open(newline="") as f:
        rows = sorted(csv.DictReader(f), key=lambda r: r["id"])
    for study in sorted({r["study"] for r in rows}):
        hashes[f"sweep/{study}"] = _digest([r for r in rows if r["study"] == study], ignore)
    for key, value in hashes.items():
        print(f"{value[:16]}  {key}")


if __name__ == "__main__":
    main()
