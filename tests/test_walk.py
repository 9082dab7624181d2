"""One walk, one path: ezr.walk plans, checks, simulates and measures; every job uses it."""

import time

import numpy as np
import pytest

from ezr import Config, walk
from ezr.errors import ConfigError, SimulationError
from ezr.pattern import Pattern
from ezr.sim.perturb import Perturbation
from ezr.sweep.walk import _deadline, run_walk


@pytest.fixture(scope="module")
def config() -> Config:
    return Config().replace(
        gait={"steps": 2, "start_s": 0.3, "stop_s": 0.3}, planner={"iamr_mode": "multibody"}
    )


@pytest.fixture(scope="module")
def done(config):
    return walk.run(config)


def test_a_walk_carries_its_typed_config_plan_check_and_measurements(done, config):
    assert done.config == config
    assert done.pattern.config == config  # typed, not a dict read back by key
    assert done.check["rms_x_m"] < 1e-3  # the multibody plan's own ZMP is its reference
    assert not done.metrics["fell"]
    assert done.metrics["multibody_zmp"] == done.check
    assert done.push is None


def test_the_robot_is_loaded_once_per_process(config):
    assert walk.models(config.robot.name) is walk.models(config.robot.name)


def test_a_walk_is_deterministic_and_its_pattern_round_trips(done, config, tmp_path):
    again = walk.run(config)
    np.testing.assert_array_equal(again.result.qpos, done.result.qpos)
    path = done.pattern.save(tmp_path / "pattern.npz")
    loaded = Pattern.load(path)
    assert loaded.config == config
    replayed, _ = walk.simulate(loaded)
    np.testing.assert_array_equal(replayed.qpos, done.result.qpos)


def test_the_sweep_row_is_the_same_walk(done, config):
    row = run_walk({"id": "x", "config": config.to_dict(), "perturb": {}})
    assert row["error"] == "", row["message"]
    for key in ("torso_roll_pp_deg", "com_rms_error_m", "zmp_inside_support_ratio"):
        assert row[key] == done.metrics[key]
    assert row["plan_zmp_rms_x_m"] == done.check["rms_x_m"]
    from ezr.sim.feasibility import feasibility

    problems = feasibility(done.pattern).problems
    assert row["plan_problems"] == len(problems)
    assert row["plan_problem_lines"] == ("; ".join(p.line() for p in problems) or None)


def test_a_push_reaches_the_walk(config):
    pushed = walk.run(config, perturb=Perturbation(push_force_n=50.0))
    assert pushed.push is not None and pushed.push.force[0] == pytest.approx(50.0)
    assert pushed.result.meta["push"]["force_n"][0] == pytest.approx(50.0)


def test_a_sweep_walk_past_its_wall_time_limit_stops():
    check = _deadline(time.perf_counter() - 10.0, 5.0)
    with pytest.raises(SimulationError, match=r"ran past the sweep's limit of 5 s"):
        check(0.1, 3.0)
    _deadline(time.perf_counter(), 5.0)(0.1, 3.0)  # within the limit: nothing


def test_bad_input_to_the_walk_is_a_config_error():
    with pytest.raises(ConfigError, match="is not a Config"):
        walk.run(5)  # type: ignore[arg-type]


def test_a_walk_on_ice_is_not_clean(config):
    # Friction 0.001: the feet slide in place; the fall detector may not fire in time,
    # the walk's verdict does (distance, slip or fall).
    from ezr.sim.verdict import not_clean

    iced = walk.run(config, perturb=Perturbation(friction=0.001))
    assert not_clean(iced.metrics) is not None
    assert not_clean(walk.run(config).metrics) is None


def test_the_steady_speed_is_the_gaits_not_the_walks_average():
    # Stride over step cycle on the steady steps (the first and last two left out): the
    # mean speed, start and stop included, is well below it.
    config = Config().replace(gait={"steps": 6})
    done = walk.run(config)
    gait = config.gait
    cycle = gait.single_support_s + gait.double_support_s
    m = done.metrics
    assert m["steady_speed_mps"] == pytest.approx(gait.stride_m / cycle, rel=0.03)
    assert m["mean_speed_mps"] < 0.8 * m["steady_speed_mps"]
    g, leg = 9.81, config.robot.leg_length_m
    assert m["froude"] == pytest.approx(m["steady_speed_mps"] ** 2 / (g * leg), rel=1e-3)
    short = walk.run(Config().replace(gait={"steps": 4})).metrics
    assert short["steady_speed_mps"] is None and short["froude"] is None


class _Renders:
    """A worker that renders: it keeps the jobs queued in it, to run them here."""

    renders = True

    def __init__(self):
        self.jobs = []

    def submit(self, fn, *args, draws=True):
        assert not draws  # a video: the process that waits may take it
        self.jobs.append((fn, args))


def test_a_worker_that_renders_gets_the_video_after_the_walk(done, tmp_path):
    import imageio.v3 as iio

    from ezr.sim.video import write_video

    worker = _Renders()
    result, _ = walk.simulate(done.pattern, video_path=tmp_path / "walk.mp4", worker=worker)
    assert result.meta["video_path"] == str(tmp_path / "walk.mp4")
    assert not (tmp_path / "walk.mp4").exists()  # not rendered during the walk
    [(fn, args)] = worker.jobs
    assert fn is write_video and args[0] == done.pattern.robot
    assert fn(*args) == tmp_path / "walk.mp4"
    frames = iio.imread(tmp_path / "walk.mp4")
    assert len(frames) == len(args[1]) == int(result.t[-1] * 30) + 1  # 30 a second
    plain, _ = walk.simulate(done.pattern)
    for name, value in plain.arrays().items():
        np.testing.assert_array_equal(getattr(result, name), value, err_msg=name)
