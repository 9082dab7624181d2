"""Closed-loop simulation: measurements checked against physics, not against themselves."""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from ezr.errors import EzrError, SimulationError
from ezr.params import Config
from ezr.pattern import SUPPORT_DOUBLE, Pattern
from ezr.pipeline import plan_pattern
from ezr.planning.support_polygon import convex_hull
from ezr.sim.simulate import (
    METRIC_KEYS,
    TAIL_S,
    SimulationResult,
    signed_distance_to_polygon,
    simulate,
)

#: Total normal force of a robot standing still, relative to m·g.
GRF_REL_TOL = 0.01
#: Standing: mean CoP under the mean CoM [m].
COP_MEAN_TOL_M = 0.002
#: Standing: instantaneous CoP against the point-mass ZMP of the measured CoM [m].
COP_DYNAMIC_TOL_M = 0.005
#: Measured CoP against the multibody ZMP of the simulated motion [m].
ZMP_MULTIBODY_TOL_M = 0.002
#: Contact forces settle this long after the start on an undeformed floor [s].
SETTLE_S = 0.3


@pytest.fixture(scope="module")
def walk3() -> Pattern:
    return plan_pattern(Config().replace(gait={"steps": 3}))


def _standing(pattern: Pattern, duration_s: float) -> Pattern:
    """The pattern's first sample (the stand posture) held for ``duration_s``."""
    n = round(duration_s / pattern.dt) + 1

    def hold(a: np.ndarray) -> np.ndarray:
        return np.repeat(a[:1], n, axis=0)

    assert pattern.q is not None and pattern.base_pos is not None
    assert pattern.base_quat is not None
    return dataclasses.replace(
        pattern,
        t=pattern.dt * np.arange(n),
        com_pos=hold(pattern.com_pos),
        com_vel=np.zeros((n, 3)),
        com_acc=np.zeros((n, 3)),
        zmp_ref=hold(pattern.zmp_ref),
        foot_left=hold(pattern.foot_left),
        foot_right=hold(pattern.foot_right),
        support=np.zeros(n, dtype=np.int64),
        iamr=np.zeros((n, 2)),
        q=hold(pattern.q),
        base_pos=hold(pattern.base_pos),
        base_quat=hold(pattern.base_quat),
        meta=dict(pattern.meta, phases=[]),
    )


@pytest.fixture(scope="module")
def standing(walk3: Pattern) -> SimulationResult:
    return simulate(_standing(walk3, 1.0))


# ---- geometry ------------------------------------------------------------------------


def test_signed_distance_square() -> None:
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    points = np.array([[0.5, 0.5], [0.9, 0.5], [1.5, 0.5], [2.0, 2.0], [0.0, 0.3]])
    d = signed_distance_to_polygon(points, np.broadcast_to(square, (5, 4, 2)))
    np.testing.assert_allclose(d, [0.5, 0.1, -0.5, -math.sqrt(2.0), 0.0], atol=1e-12)


def test_signed_distance_nan_padding_and_missing_point() -> None:
    tri = np.full((8, 2), np.nan)
    tri[:3] = [[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]]
    d = signed_distance_to_polygon([[0.5, 0.5], [np.nan, 0.0]], np.stack([tri, tri]))
    assert d[0] == pytest.approx(0.5)
    assert np.isnan(d[1])


def test_convex_hull_of_two_feet_is_ccw_and_drops_inner_points() -> None:
    a = np.array([[0.11, 0.14], [-0.11, 0.14], [-0.11, 0.02], [0.11, 0.02]])
    b = a + np.array([0.15, -0.16])
    points = np.concatenate([a, b])
    index, m = convex_hull(points)
    hull = points[index[:m]]
    assert len(hull) == 6
    x, y = hull[:, 0], hull[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0.0  # counter-clockwise
    assert signed_distance_to_polygon([0.075, 0.0], hull) > 0.0


# ---- standing: the contact measurements against statics ------------------------------


def test_standing_total_normal_force_is_weight(standing: SimulationResult) -> None:
    mg = standing.meta["mass"] * standing.meta["gravity"]
    total = (standing.grf_left + standing.grf_right)[standing.t >= SETTLE_S]
    assert not standing.fell
    np.testing.assert_allclose(total / mg, 1.0, atol=GRF_REL_TOL)
    # Symmetric posture: each foot carries half the weight.
    half = standing.grf_left[-1] / (standing.grf_left[-1] + standing.grf_right[-1])
    assert half == pytest.approx(0.5, abs=0.01)


def test_standing_cop_lies_under_the_com(standing: SimulationResult) -> None:
    sel = standing.t >= SETTLE_S
    cop = standing.zmp[sel]
    com = standing.com[sel]
    np.testing.assert_allclose(cop.mean(axis=0), com[:, :2].mean(axis=0), atol=COP_MEAN_TOL_M)
    # The residual sway obeys the point-mass ZMP equation p = c - z c'' / (g + z'').
    dt = standing.t[1] - standing.t[0]
    acc = np.gradient(np.gradient(standing.com, dt, axis=0), dt, axis=0)
    g = standing.meta["gravity"]
    zmp = standing.com[:, :2] - standing.com[:, 2:] * acc[:, :2] / (g + acc[:, 2:])
    inner = sel & (standing.t <= standing.t[-3])
    np.testing.assert_allclose(standing.zmp[inner], zmp[inner], atol=COP_DYNAMIC_TOL_M)


def test_standing_feet_do_not_slip_and_zmp_is_inside(standing: SimulationResult) -> None:
    m = standing.metrics()
    assert m["slip_max_m"] < 1e-3
    assert np.all(standing.zmp_margin > 0.05)  # near the middle of the double support polygon
    assert len(standing) == round((1.0 + TAIL_S) / 0.001) + 1


# ---- walking -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def walk3_result(walk3: Pattern) -> SimulationResult:
    return simulate(walk3)


def test_metrics_have_every_key(walk3_result: SimulationResult) -> None:
    m = walk3_result.metrics()
    assert list(m) == list(METRIC_KEYS)
    assert m["iamr_mode"] == "euler"
    assert m["steps"] == 3
    assert m["stabilizer"] is None
    assert m["parameters"]["gait"]["steps"] == 3


def test_grf_switches_between_feet(walk3_result: SimulationResult) -> None:
    # In the first single support (right foot) the left foot is in the air.
    r = walk3_result
    first = r.single_support_intervals()[0]
    mid = np.abs(r.t - 0.5 * (first[0] + first[1])) < 0.05
    assert np.all(r.grf_left[mid] == 0.0)
    assert np.all(r.grf_right[mid] > 0.5 * r.meta["mass"] * r.meta["gravity"])


def test_measured_zmp_equals_multibody_zmp_of_the_simulated_motion(
    walk3_result: SimulationResult,
) -> None:
    """The CoP of the contact forces against inverse dynamics of the motion (ezr.robots.multibody).

    Independent routes to the same point: contact normal forces on one side, the
    Newton-Euler wrench of the recorded motion (finite differences, no contacts) on the
    other. Compared while the robot is on the floor (until it first leaves it).
    """
    from ezr.robots.model import load_model
    from ezr.robots.multibody import multibody_zmp

    r = walk3_result
    total = r.grf_left + r.grf_right
    airborne = np.flatnonzero((r.t > SETTLE_S) & (total < 0.05 * r.meta["mass"] * 9.81))
    end = (airborne[0] if airborne.size else len(r)) - 20
    assert r.t[end] > 2.0, "too short a walk on the floor to compare"
    sel = slice(0, end)
    labels = np.array(["double", "left", "right"])[r.support[sel]]
    mb = multibody_zmp(
        load_model(), r.t[sel], r.qpos[sel, 7:], r.qpos[sel, :3], r.qpos[sel, 3:7],
        r.sole_left[sel], r.sole_right[sel], labels,
    )  # fmt: skip
    inner = (r.t[sel] >= SETTLE_S) & (r.t[sel] <= r.t[end - 2])
    np.testing.assert_allclose(r.zmp[sel][inner], mb.zmp[inner], atol=ZMP_MULTIBODY_TOL_M)


#: Shares of single-support samples a short default walk must stay within.
MIN_ZMP_INSIDE_RATIO = 0.9
MAX_SWING_CONTACT_RATIO = 0.1
MAX_ZMP_ON_EDGE_RATIO = 0.25


def test_short_walk_does_not_fall_and_keeps_zmp_inside(walk3_result: SimulationResult) -> None:
    """The measured ZMP stays in the planned support foot whenever the swing foot is off
    the floor; the misses are the few milliseconds around lift-off and touch-down in
    which the compliant robot still has the swing foot on the floor (then the ZMP lies
    between the feet). The docs' results page reports the measured shares; *every*
    single-support sample inside is not reached for that reason."""
    m = walk3_result.metrics()
    assert not m["fell"], f"fell at t={m['fall_time_s']} s"
    assert m["zmp_inside_support_ratio"] >= MIN_ZMP_INSIDE_RATIO
    assert m["swing_contact_ratio"] <= MAX_SWING_CONTACT_RATIO
    assert m["zmp_on_edge_ratio"] <= MAX_ZMP_ON_EDGE_RATIO
    r = walk3_result
    single = r.support != SUPPORT_DOUBLE
    swing_force = np.where(r.support == 1, r.grf_right, r.grf_left)
    airborne = single & (swing_force == 0.0)
    assert np.all(r.zmp_margin[airborne] >= -1e-6)
    # Every miss is a sample with the swing foot on the floor.
    assert 1.0 - m["zmp_inside_support_ratio"] <= m["swing_contact_ratio"] + 1e-12


def test_result_save_load_roundtrip(walk3_result: SimulationResult, tmp_path) -> None:
    path = walk3_result.save(tmp_path / "sim.npz")
    back = SimulationResult.load(path)
    for name, value in walk3_result.arrays().items():
        np.testing.assert_array_equal(getattr(back, name), value, err_msg=name)
    assert back.fell == walk3_result.fell
    assert back.fall_time == walk3_result.fall_time
    assert back.metrics() == walk3_result.metrics()


def test_load_missing_file(tmp_path) -> None:
    with pytest.raises(EzrError, match="does not exist"):
        SimulationResult.load(tmp_path / "nope.npz")


def test_pattern_without_joints_is_refused(walk3: Pattern) -> None:
    bare = dataclasses.replace(walk3, q=None, joint_names=None, base_pos=None, base_quat=None)
    with pytest.raises(SimulationError, match="ezr plan"):
        simulate(bare)


def test_fall_detector_stops_a_tilted_start(walk3: Pattern) -> None:
    pattern = _standing(walk3, 0.5)
    tilt = math.radians(40.0)
    assert pattern.base_quat is not None
    pattern.base_quat[:] = [math.cos(tilt / 2), math.sin(tilt / 2), 0.0, 0.0]
    result = simulate(pattern)
    assert result.fell
    assert result.fall_time == pytest.approx(0.0)
    assert result.meta["fall_reason"].startswith("torso tilt")
    assert len(result) == 1


def test_video_is_written_and_does_not_change_the_physics(walk3: Pattern, tmp_path) -> None:
    short = _standing(walk3, 0.1)
    short.support[:] = SUPPORT_DOUBLE
    plain = simulate(short)
    filmed = simulate(short, video_path=tmp_path / "walk.mp4", video_fps=10)
    video = tmp_path / "walk.mp4"
    assert filmed.meta["video_path"] == str(video)
    assert video.stat().st_size > 1000
    for name, value in plain.arrays().items():
        np.testing.assert_array_equal(getattr(filmed, name), value, err_msg=name)
    import imageio.v3 as iio

    frames = iio.imread(video)
    assert frames.shape[0] == 7  # t = 0, 0.1, ..., 0.6 s at 10 frames/s
    assert frames.shape[1:] == (360, 640, 3)
    assert frames[-1].std() > 5.0  # not a blank image


def test_viewer_without_display_says_so(walk3: Pattern, monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    from ezr.sim.simulate import view

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    with pytest.raises(SimulationError, match="no display"):
        view(walk3)


@pytest.fixture
def no_ffmpeg(monkeypatch: pytest.MonkeyPatch) -> None:
    """imageio's MP4 writer fails (as without a working ffmpeg); its GIF writer works."""
    import imageio.v2 as imageio

    real = imageio.get_writer

    def writer(uri, *args, **kwargs):
        if kwargs.get("format") == "FFMPEG":
            raise RuntimeError("ffmpeg is not available")
        return real(uri, *args, **kwargs)

    monkeypatch.setattr(imageio, "get_writer", writer)


@pytest.mark.usefixtures("no_ffmpeg")
def test_video_falls_back_to_gif_when_mp4_fails(walk3: Pattern, tmp_path) -> None:
    result = simulate(_standing(walk3, 0.1), video_path=tmp_path / "walk.mp4", video_fps=5)
    gif = tmp_path / "walk.gif"
    assert result.meta["video_path"] == str(gif)
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    assert not (tmp_path / "walk.mp4").exists()
    assert not list(tmp_path.glob(".*")), "partial files left behind"


def test_a_video_and_recorded_frames_at_once_are_refused(tmp_path):
    from ezr.sim.video import FrameRecorder

    pattern = plan_pattern(Config().replace(gait={"steps": 2}))
    with pytest.raises(SimulationError, match=r"video_path=.* and frames: give one"):
        simulate(pattern, video_path=tmp_path / "walk.mp4", frames=FrameRecorder(10))
    assert not list(tmp_path.iterdir())  # refused before the run: nothing written


def test_a_video_recorded_then_rendered_shows_the_frames_rendered_during_the_run(
    walk3: Pattern, tmp_path
) -> None:
    import imageio.v3 as iio

    from ezr.robots.model import load_model
    from ezr.sim.video import FrameRecorder, write_video

    short = _standing(walk3, 0.3)
    simulate(short, video_path=tmp_path / "during.mp4", video_fps=10)
    frames = FrameRecorder(10)
    simulate(short, frames=frames)
    poses = frames.poses()
    nq = load_model(scene=True).nq
    assert poses.shape == (len(iio.imread(tmp_path / "during.mp4")), nq)  # the same frames
    after = write_video("mari3", poses, tmp_path / "after.mp4", 10)
    assert after == tmp_path / "after.mp4"
    during, rendered = iio.imread(tmp_path / "during.mp4"), iio.imread(after)
    assert rendered.shape == during.shape
    # The same poses, a time step apart at most, through the same encoder.
    assert np.abs(rendered.astype(int) - during.astype(int)).mean() < 2.0


@pytest.mark.usefixtures("no_ffmpeg")
def test_a_video_rendered_after_the_run_is_an_mp4_or_an_error(tmp_path) -> None:
    from ezr.robots.model import load_model
    from ezr.sim.video import write_video

    stand = load_model(scene=True).key("stand").qpos
    with pytest.raises(SimulationError, match=r"walk\.mp4"):
        write_video("mari3", stand[None, :], tmp_path / "walk.mp4", 10)
    assert not list(tmp_path.iterdir()), "a file left behind"


def test_model_without_floor_is_refused(walk3: Pattern) -> None:
    from ezr.robots.model import load_model

    with pytest.raises(SimulationError, match="floor"):
        simulate(walk3, model=load_model(scene=False))


def test_servos_too_stiff_for_the_timestep_are_an_error_not_a_walk() -> None:
    # Semi-implicit Euler of the servo springs diverges from omega*h = 2 on: MARI-3 walks
    # at 6.5x its servo stiffness (omega*h = 1.96) and chatters off the floor at 8x
    # (2.17, airborne 0.7 s of 4 steps), which the fall detector alone did not call a fall.
    from ezr import walk
    from ezr.errors import SimulationError
    from ezr.sim.perturb import Perturbation
    from ezr.sim.stability import servo_frequency_step

    config = Config().replace(gait={"steps": 4})
    scene = walk.models("mari3").scene
    stand = scene.key("stand").qpos
    assert servo_frequency_step(scene, stand)[0] < 1.0  # the nominal robot: well inside
    six = Perturbation(servo_scale=6.5).apply(scene)
    assert 1.9 < servo_frequency_step(six, stand)[0] < 2.0
    assert not walk.run(config, perturb=Perturbation(servo_scale=6.5)).metrics["fell"]
    with pytest.raises(SimulationError, match=r"too stiff for the timestep.*omega\*h=2\.\d\d"):
        walk.run(config, perturb=Perturbation(servo_scale=8.0))
