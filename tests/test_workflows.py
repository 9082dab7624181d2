"""Simulation jobs end to end: the files they write and what is in them."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from ezr.errors import ConfigError, EzrError
from ezr.params import Config
from ezr.pattern import Pattern
from ezr.pipeline import plan_pattern
from ezr.report.tables import format_table
from ezr.sim.simulate import METRIC_KEYS, SimulationResult
from ezr.workflows import compare, demo, simulate_pattern_file

FIGURES = ("grf.png", "torso.png", "com.png", "zmp.png")
#: A real figure is much larger than an empty canvas [bytes].
MIN_PNG_BYTES = 20_000


def _check_png(path: Path) -> None:
    """A PNG of a real figure: large enough, and not one flat color."""
    import matplotlib.image as mpimg

    assert path.is_file(), path
    assert path.stat().st_size > MIN_PNG_BYTES, path
    with path.open("rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    image = mpimg.imread(path)[..., :3]
    assert image.shape[0] > 300 and image.shape[1] > 600
    assert image.std() > 0.05, f"{path} is blank"
    # Curves in color, not only black axes on white.
    assert (np.ptp(image, axis=-1) > 0.3).mean() > 0.002, f"{path} has no colored curves"


def _check_metrics(path: Path) -> dict:
    metrics = json.loads(path.read_text())
    missing = [k for k in METRIC_KEYS if k not in metrics]
    assert not missing, missing
    return metrics


@pytest.fixture(scope="module")
def pattern_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("plan") / "pattern.npz"
    plan_pattern(Config().replace(gait={"steps": 2})).save(path)
    return path


@pytest.mark.slow
def test_simulate_pattern_file_writes_everything(pattern_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "sim"
    metrics = simulate_pattern_file(pattern_file, out, video=True)
    for name in FIGURES:
        _check_png(out / name)
    saved = _check_metrics(out / "metrics.json")
    assert saved["fell"] == metrics["fell"]
    assert saved["steps"] == 2
    video = out / saved["video"]
    assert video.suffix in (".mp4", ".gif") and video.stat().st_size > 10_000
    result = SimulationResult.load(out / "sim.npz")
    assert result.metrics()["time_walked_s"] == pytest.approx(metrics["time_walked_s"])
    assert not list(out.glob(".*")), "staging leftovers"


def test_pattern_without_joints_says_to_plan_first(pattern_file: Path, tmp_path: Path) -> None:
    bare = dataclasses.replace(
        Pattern.load(pattern_file), q=None, joint_names=None, base_pos=None, base_quat=None
    )
    path = bare.save(tmp_path / "bare.npz")
    out = tmp_path / "sim"
    with pytest.raises(EzrError, match="run `ezr plan` first"):
        simulate_pattern_file(path, out, video=False)
    assert not out.exists() or not any(out.iterdir()), "nothing half-written"


def test_compare_unknown_mode(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="unknown"):
        compare(None, tmp_path, modes=("euler", "lipm"))


@pytest.mark.slow
def test_demo_two_steps_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "demo"
    summary = demo(out_dir=out, steps=2, progress=True)
    assert set(summary["metrics"]) == {"euler", "zero", "multibody", "multibody+dcm"}
    assert summary["metrics"]["multibody+dcm"]["stabilizer"] == "dcm"
    _check_png(out / "multibody+dcm" / "stabilizer.png")
    for mode in ("euler", "zero", "multibody"):
        for name in FIGURES:
            _check_png(out / mode / name)
        _check_metrics(out / mode / "metrics.json")
        assert Pattern.load(out / mode / "pattern.npz").meta["iamr_mode"] == mode
        assert SimulationResult.load(out / mode / "sim.npz").iamr_mode == mode
    assert (out / "euler" / "walk.mp4").stat().st_size > 10_000  # video of the paper's mode
    for run in ("euler", "zero", "multibody", "multibody+dcm"):  # each run's browser replay
        text = (out / run / "replay.html").read_text(encoding="utf-8")
        assert '"has_ghost":true' in text and "window.ezrReplay" in text
    assert not (out / "zero" / "walk.mp4").exists()
    _check_png(out / "torso_compare.png")
    _check_png(out / "iamr_compare.png")
    _check_png(out / "steps.png")
    both = json.loads((out / "metrics.json").read_text())
    assert set(both) == {"euler", "zero", "multibody", "multibody+dcm"}
    table = (out / "comparison.md").read_text()
    assert "| metric | euler | zero | multibody | multibody+dcm |" in table
    assert "torso roll p-p" in summary["table"]
    assert "plan: multibody ZMP error RMS x" in summary["table"]
    assert both["multibody"]["multibody_zmp"]["iterations"] >= 2
    assert both["multibody"]["multibody_zmp"]["iamr_correlation"][1] > 0.999
    assert "ezr demo" in capsys.readouterr().err  # the progress bar goes to stderr


def test_format_table_aligns_modes() -> None:
    metrics = {
        "euler": {k: 0.0 for k in METRIC_KEYS} | {"fell": False, "stabilizer": None, "steps": 4},
        "zero": {k: 0.0 for k in METRIC_KEYS}
        | {"fell": True, "fall_time_s": 2.5, "stabilizer": None, "steps": 4},
    }
    text = format_table(metrics)
    lines = text.splitlines()
    assert lines[0].split() == ["metric", "euler", "zero"]
    assert "yes (t=2.50 s)" in text
    assert len({len(line) for line in lines}) == 1
