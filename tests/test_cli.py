"""The command line: outputs, help, and one-line errors with exit status 2."""

import json
import subprocess
import sys

import numpy as np
import pytest

from ezr.cli import main
from ezr.params import IAMR_MODES
from ezr.pattern import Pattern


def test_plan_writes_pattern_figures_and_metrics(tmp_path, capsys):
    out = tmp_path / "plan"
    assert main(["plan", "--steps", "3", "--iamr", "zero", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "IAMR mode 'zero'" in printed and "multibody ZMP" in printed
    names = {p.name for p in out.iterdir()}
    assert {"pattern.npz", "pattern.csv", "pattern_xy.png", "pattern_time.png", "joints.png",
            "snapshots.png", "multibody_zmp.png", "metrics.json"} <= names  # fmt: skip
    assert not [n for n in names if n.startswith(".")]
    for png in out.glob("*.png"):
        assert png.stat().st_size > 10_000
    pattern = Pattern.load(out / "pattern.npz")
    assert pattern.meta["iamr_mode"] == "zero" and pattern.meta["steps"] == 3
    assert pattern.q.shape == (len(pattern), 13)
    assert pattern.extra["multibody_zmp"].shape == (len(pattern), 2)
    metrics = json.loads((out / "metrics.json").read_text())
    # `ezr plan` checks its own mode only; --all-modes adds the others.
    assert set(metrics["multibody_zmp"]) == {"zero"}
    m = metrics["multibody_zmp"]["zero"]
    assert {"rms_x_m", "rms_y_m", "max_x_m", "max_y_m", "double_support_margin_min_m"} <= set(m)
    assert np.isfinite(m["rms_x_m"])
    # The data alone: the same bytes, no figures.
    data = tmp_path / "data"
    args = ["plan", "--steps", "3", "--iamr", "zero", "--no-figures", "--out", str(data)]
    assert main(args) == 0
    assert {p.name for p in data.iterdir()} == {"pattern.npz", "pattern.csv", "metrics.json"}
    for name in ("pattern.npz", "pattern.csv", "metrics.json"):
        assert (data / name).read_bytes() == (out / name).read_bytes(), name


@pytest.mark.slow
def test_plan_all_modes_checks_every_mode(tmp_path, capsys):
    out = tmp_path / "plan"
    assert main(["plan", "--steps", "2", "--all-modes", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["multibody_zmp"]) == set(IAMR_MODES)
    printed = capsys.readouterr().out
    for mode in IAMR_MODES:
        assert mode in printed


@pytest.mark.slow
def test_plan_multibody_records_its_iteration(tmp_path):
    out = tmp_path / "plan"
    assert main(["plan", "--steps", "2", "--iamr", "multibody", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())["multibody_zmp"]["multibody"]
    pattern = Pattern.load(out / "pattern.npz")
    passes = pattern.meta["multibody"]["history"]
    assert metrics["iterations"] == len(passes) == pattern.meta["multibody"]["passes"] >= 2
    assert metrics["iteration_history"] == passes
    assert metrics["rms_x_m"] < 2e-3 and metrics["max_x_m"] < 5e-3


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["plan", "--steps", "0"], "steps=0 is out of range"),
        (["plan", "--iamr", "bogus"], "invalid choice: 'bogus'"),
        (["plan", "--config", "missing.toml"], "does not exist"),
    ],
)
def test_errors_are_one_line_and_exit_2(tmp_path, capsys, args, match):
    out = tmp_path / "o"
    with pytest.raises(SystemExit) if "--iamr" in args else _nothing():
        code = main([*args, "--out", str(out)])
        assert code == 2
    err = capsys.readouterr().err
    assert match in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


def test_bad_toml_value_from_the_shell(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[gait]\nsingle_support_s = -1.0\n")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "ezr.cli",
            "plan",
            "--config",
            str(cfg),
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == "ezr plan: error: single_support_s=-1.0 must be > 0"
    assert not (tmp_path / "o" / "pattern.npz").exists()


def test_help_is_complete(capsys):
    for args in (["--help"], ["plan", "--help"]):
        with pytest.raises(SystemExit) as exc:
            main(args)
        assert exc.value.code == 0
    text = capsys.readouterr().out
    for word in ("plan", "--config", "--iamr", "--steps", "--out", "euler_inertia_rate"):
        assert word in text


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_plan_then_simulate_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "walk"
    assert main(["plan", "--steps", "2", "--out", str(out)]) == 0
    assert main(["simulate", "--pattern", str(out / "pattern.npz"), "--out", str(out),
                 "--no-video"]) == 0  # fmt: skip
    printed = capsys.readouterr().out
    assert "fell" in printed and "euler" in printed
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["fell"] is False
    assert "multibody_zmp" in metrics  # kept from `ezr plan`
    for name in ("sim.npz", "grf.png", "torso.png", "com.png", "zmp.png", "replay.html"):
        assert (out / name).stat().st_size > 0
    # The replay again, from the folder, at another frame rate.
    capsys.readouterr()
    assert main(["view", str(out), "--out", str(tmp_path / "walk.html"), "--fps", "30"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert '"has_ghost":true' in (tmp_path / "walk.html").read_text(encoding="utf-8")


def test_view_and_viewer_errors_are_one_line(tmp_path, capsys):
    assert main(["view", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ezr view: error: run folder") and "has no sim.npz" in err
    assert len(err.strip().splitlines()) == 1
    with pytest.raises(SystemExit) as exc:  # argparse's own errors leave by SystemExit
        main(["view", str(tmp_path), "--fps", "0"])
    assert exc.value.code == 2
    assert "--fps: '0' is not a positive number" in capsys.readouterr().err
    commands = tmp_path / "c.toml"
    commands.write_text("[[segment]]\nvx_mps = 0.1\nduration_s = 2.0\n")
    assert main(["simulate", "--commands", str(commands), "--viewer", "web",
                 "--out", str(tmp_path / "o")]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "--viewer web works with --pattern only" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "o").exists()


def test_simulate_errors_are_one_line(tmp_path, capsys):
    assert main(["simulate", "--pattern", str(tmp_path / "none.npz"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ezr simulate: error: pattern file") and "does not exist" in err
    assert len(err.strip().splitlines()) == 1
    from ezr import plan
    from ezr.params import Config

    plan(Config().replace(gait={"steps": 2})).save(tmp_path / "nojoints.npz")
    assert main(["simulate", "--pattern", str(tmp_path / "nojoints.npz"),
                 "--out", str(tmp_path / "o")]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "has no joint angles (q): run `ezr plan` first" in err
    assert len(err.strip().splitlines()) == 1


def test_every_subcommand_has_help(capsys):
    for cmd in ("plan", "simulate", "compare", "demo"):
        with pytest.raises(SystemExit) as exc:
            main([cmd, "--help"])
        assert exc.value.code == 0
    text = capsys.readouterr().out
    for word in ("--pattern", "--viewer", "--no-video", "--modes", "--video", "--no-progress"):
        assert word in text


def test_out_paths_are_checked_before_any_work(tmp_path, capsys):
    import time

    afile = tmp_path / "afile"
    afile.write_text("x")
    for out, match in (("", "'' is empty"), (str(afile), "is a file, not a folder"),
                       (str(afile / "sub"), "is a file, not a folder")):  # fmt: skip
        t0 = time.perf_counter()
        with pytest.raises(SystemExit) if out == "" else _nothing():
            assert main(["plan", "--steps", "20", "--out", out]) == 2
        assert time.perf_counter() - t0 < 1.0  # refused before planning
        err = capsys.readouterr().err
        assert match in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_failed_runs_leave_no_folder_behind(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file")
    assert main(["simulate", "--pattern", str(bad), "--out", str(tmp_path / "s")]) == 2
    cfg = tmp_path / "c.toml"
    cfg.write_text("[gait]\nstride_m = 0.6\n")
    assert main(["compare", "--config", str(cfg), "--steps", "2",
                 "--out", str(tmp_path / "c" / "d")]) == 2  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.npz", "c.toml"]
    err = capsys.readouterr().err
    assert "cannot be read" in err and "stride_m=0.6" in err


@pytest.mark.slow
def test_sigterm_cleans_up(tmp_path):
    import signal
    import time

    out = tmp_path / "o"
    proc = subprocess.Popen(
        [sys.executable, "-m", "ezr.cli", "compare", "--steps", "4", "--out", str(out)],
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 60
    while not out.exists() and time.time() < deadline:  # the staging folder is made
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "terminated" in err and "Traceback" not in err, err
    assert not out.exists()


@pytest.mark.slow
def test_sigterm_to_the_group_while_encoding_the_video_exits_143(tmp_path):
    # The ffmpeg encoder gets the same signal: its failure must not become exit 2.
    import os
    import signal
    import time

    walk = tmp_path / "walk"
    assert main(["plan", "--steps", "2", "--out", str(walk)]) == 0
    out = tmp_path / "o"
    proc = subprocess.Popen(
        [sys.executable, "-m", "ezr.cli", "simulate", "--pattern", str(walk / "pattern.npz"),
         "--out", str(out)],
        stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    deadline = time.time() + 120
    while time.time() < deadline and not list(out.parent.glob("**/.walk-partial.*")):
        time.sleep(0.02)  # the video is being written
    time.sleep(0.3)
    os.killpg(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert err.strip().splitlines() == ["ezr simulate: terminated"], err
    assert not out.exists()


def test_an_internal_error_is_one_line_and_status_1(monkeypatch, capsys, tmp_path):
    # A bug (not bad input) still gives one line, not a traceback; EZR_DEBUG=1 shows it.
    import ezr.cli.commands as commands

    def broken(args):  # type: ignore[no-untyped-def]
        raise RuntimeError("something inside broke")

    monkeypatch.setattr(commands, "cmd_robots", broken)
    monkeypatch.setattr("ezr.cli.parser.cmd_robots", broken)
    assert main(["robots"]) == 1
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [
        "ezr robots: internal error: RuntimeError: something inside broke (a bug in ezr: "
        "EZR_DEBUG=1 shows the traceback; please report it with the command)"
    ]
    monkeypatch.setenv("EZR_DEBUG", "1")
    with pytest.raises(RuntimeError, match="something inside broke"):
        main(["robots"])


def test_a_reader_that_stops_early_is_not_an_error():
    # `ezr robots | head -1`: the reader closes the pipe; no error line, the shell's 141.
    proc = subprocess.Popen(
        [sys.executable, "-m", "ezr.cli", "robots"], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # before the child (still importing) writes its first line
    err = proc.stderr.read()
    assert proc.wait(timeout=60) == 141, err
    assert err == ""
