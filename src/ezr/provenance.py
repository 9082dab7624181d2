"""Where numbers come from: the commit, the machine and the packages that produced them.

Every benchmark prints :func:`provenance` first (with the date); the tables ezr writes
(``comparison.md``, a sweep's ``summary.md``) start with :func:`source_line` (no date, so
that the same inputs give the same files). The commit is the git checkout's the package
runs from (``+dirty`` with uncommitted changes; ``unknown`` outside a checkout).
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

__all__ = ["commit", "cpu_model", "print_provenance", "provenance", "source_line", "versions"]

ROOT = Path(__file__).resolve().parent
PACKAGES = ("ezr", "numpy", "scipy", "numba", "mujoco", "dask", "distributed")


def _git(*args: str) -> str:
    try:
        out = subprocess.run(
            ["git", *args], cwd=ROOT, capture_output=True, text=True, check=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    return out.stdout.strip()


def commit() -> str:
    """The checked-out commit, short, with ``+dirty`` if tracked files changed."""
    head = _git("rev-parse", "--short", "HEAD") or "unknown"
    return head + ("+dirty" if _git("status", "--porcelain", "--untracked-files=no") else "")


def cpu_model() -> str:
    """The CPU's model name (from /proc/cpuinfo where there is one)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def versions() -> dict[str, str]:
    """Installed versions of the packages the numbers depend on."""
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def provenance() -> str:
    """The provenance block, as printed."""
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    packages = ", ".join(f"{k} {v}" for k, v in versions().items())
    return "\n".join(
        [
            f"# commit:  {commit()}",
            f"# machine: {cpu_model()}, {os.cpu_count()} cores, {platform.platform()}",
            f"# python:  {platform.python_version()}; {packages}",
            f"# date:    {now}",
        ]
    )


def source_line() -> str:
    """One line for a written table: ezr's version and commit, the machine, Python."""
    return (
        f"ezr {versions()['ezr']} (commit {commit()}) on {cpu_model()}, {os.cpu_count()} "
        f"cores, Python {platform.python_version()}, MuJoCo {versions()['mujoco']}"
    )


def print_provenance() -> None:
    """Print the provenance block and a blank line."""
    print(provenance(), end="\n\n", flush=True)
