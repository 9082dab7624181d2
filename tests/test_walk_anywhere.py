"""Walking anywhere in closed loop: every generator, heading keeping, online replanning."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from ezr import Config, walk
from ezr.control.commands import Commands, read_commands
from ezr.control.heading import HeadingKeeper
from ezr.control.replan import Replanner
from ezr.errors import ConfigError
from ezr.planning.footstep_list import Footstep
from ezr.sim.footprints import footstep_metrics, landings

_MB_DCM = {"planner": {"iamr_mode": "multibody"}, "stabilizer": {"type": "dcm"}}


# ------------------------------------------------------------------ measurements
def test_landings_read_each_touch_down_against_the_plan_and_its_adjustment():
    n = 10
    t = np.arange(n) * 0.1
    support = np.array([0, 2, 2, 2, 0, 0, 1, 1, 0, 0])  # the left foot lands at 4, the right at 8
    sole = np.zeros((n, 2, 3))
    sole[:, 0] = [0.1, 0.1, 0.0]
    sole[:, 1] = [0.0, -0.1, 0.0]
    mat = np.tile(np.eye(3).ravel(), (n, 2, 1))
    c, s = math.cos(0.1), math.sin(0.1)
    mat[:, 0] = [c, -s, 0, s, c, 0, 0, 0, 1]  # the left sole landed turned by 0.1 rad
    feet = (np.tile([0.1, 0.102, 0.0], (n, 1)), np.tile([0.0, -0.1, 0.0], (n, 1)))
    offset = np.zeros((n, 2, 2))
    offset[4, 0] = [0.0, 0.002]  # the stabilizer moved the left landing 2 mm to the left
    table = landings(t, support, sole, mat, feet, None, offset, walked_s=1.0)
    assert table[:, 1].tolist() == [1.0, 2.0]
    m = footstep_metrics(table)
    assert m["footstep_error_max_m"] == pytest.approx(0.002)
    assert m["footstep_adjusted_error_max_m"] == pytest.approx(0.004)
    assert m["footstep_yaw_error_max_deg"] == pytest.approx(math.degrees(0.1))
    assert landings(t, support, sole, mat, feet, None, None, walked_s=0.5).shape[0] == 1


# ------------------------------------------------------------------ heading keeping
def _reference(n: int = 12):
    support = np.array([0, 0, 2, 2, 2, 2, 0, 0, 1, 1, 1, 0])[:n]
    return SimpleNamespace(t=np.arange(n) * 0.001, yaw=None, support=support)


def test_heading_keeping_turns_the_swing_foot_back_by_the_pelvis_error_at_lift_off():
    keeper = HeadingKeeper(_reference(), max_rad=0.2)
    out = [keeper(k, pelvis_yaw=-0.1, recovering=False).copy() for k in range(12)]
    assert np.array_equal(out[0], np.zeros(3))  # double support: the plan's
    # Right support (ticks 2-5): the left foot swings; by touch-down it has turned +0.1.
    assert out[2][1] == pytest.approx(0.0) and out[5][1] == pytest.approx(0.1)
    assert out[5][0] == 0.0 and out[5][2] == 0.0  # pelvis and support hip: the plan's
    capped = HeadingKeeper(_reference(), max_rad=0.05)
    last = [capped(k, pelvis_yaw=-0.1, recovering=False)[1] for k in range(6)][-1]
    assert last == pytest.approx(0.05)
    calm = HeadingKeeper(_reference(), max_rad=0.2)
    assert all(calm(k, -0.1, recovering=True)[1] == 0.0 for k in range(6))


# ------------------------------------------------------------------ commands
def test_a_commands_file_is_read_and_its_errors_name_what_is_wrong(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("horizon_steps = 2\n[[segment]]\nvx_mps = 0.1\nduration_s = 1.2\n")
    commands = read_commands(path)
    assert commands.segments == ((0.1, 0.0, 0.0, 1.2),) and commands.horizon_steps == 2
    assert commands.path() == pytest.approx((0.12, 0.0))
    assert commands.after(0.6) == ((0.1, 0.0, 0.0, pytest.approx(0.6)),)
    for text, word in (
        ("[[segment]]\nvx_mps = 0.1\n", "duration_s"),
        ("[[segment]]\nspeed = 1\nduration_s = 1\n", "speed"),
        ("horizon = 3\n[[segment]]\nduration_s = 1\n", "horizon"),
        ("horizon_steps = 0\n[[segment]]\nduration_s = 1\n", "horizon_steps"),
        ("[[segment]]\nvx_mps = 'fast'\nduration_s = 1\n", "vx_mps"),
        ("", "segment"),
    ):
        path.write_text(text)
        with pytest.raises(ConfigError, match=word):
            read_commands(path)


def test_commands_need_the_stabilizer():
    with pytest.raises(ConfigError, match="dcm"):
        walk.run_commands(Config(), Commands(((0.1, 0.0, 0.0, 1.2),)))


@pytest.fixture(scope="module")
def replanner():
    config = Config().replace(**_MB_DCM)
    models = walk.models("mari3")
    from ezr.robots.leg_ik import make_ik

    commands = Commands(((0.15, 0.0, 0.2, 2.4),), horizon_steps=2)
    return Replanner(config, commands, make_ik(models.planning, "mari3"), models.planning)


def test_replanning_an_undisturbed_walk_gives_back_its_plan(replanner):
    first = replanner.first_pattern()
    full = replanner._footsteps(replanner.commands.segments, None, None)
    sup = np.asarray(first.support)
    k0 = int(np.flatnonzero((sup[:-1] != 0) & (sup[1:] == 0))[0]) + 1
    yaw = first.headings[k0]
    stance = (Footstep("left", first.foot_left[k0, 0], first.foot_left[k0, 1],
                       math.degrees(yaw[1])),
              Footstep("right", first.foot_right[k0, 0], first.foot_right[k0, 1],
                       math.degrees(yaw[2])))  # fmt: skip
    period = 0.6
    again = replanner._footsteps(replanner.commands.after(period, 2 * period * (1 - 1e-9)),
                                 stance, "left" if sup[k0 - 1] == 2 else "right")  # fmt: skip
    for a, b in zip(full.rows[3:5], again.rows[2:4], strict=True):
        assert (a.foot, a.x_m, a.y_m) == (b.foot, pytest.approx(b.x_m), pytest.approx(b.y_m))
        assert a.yaw_deg == pytest.approx(b.yaw_deg)


@pytest.mark.slow
def test_a_command_walk_replans_from_the_estimate_not_the_simulators_state(monkeypatch):
    """Structurally (the replanner holds no simulator data) and by perturbing the estimate."""
    import ezr.control.replan as replan_module

    config = Config().replace(**_MB_DCM)
    commands = Commands(((0.15, 0.0, 0.0, 2.4),), horizon_steps=2)
    seen = []
    original = replan_module.Replanner._replan

    def spy(self, k0, landed):
        import mujoco

        assert not any(isinstance(v, mujoco.MjData) for v in vars(self).values())
        est, ref = self._stabilizer.estimator.estimate, self._stabilizer.ref
        est.sole[:, 0] += 0.003  # the estimate, moved 3 mm ahead of the truth
        before = ref.foot_left[k0, 0]
        original(self, k0, landed)
        if ref.foot_left[k0, 0] != before:  # it replanned (the last steps need none)
            seen.append((ref.foot_left[k0, 0], ref.foot_right[k0, 0], est.sole[:, 0].copy()))

    monkeypatch.setattr(replan_module.Replanner, "_replan", spy)
    done = walk.run_commands(config, commands)
    assert len(seen) >= 2 and not done.result.fell
    for left, right, estimated in seen:  # the replanned stance is the estimated one
        assert left == pytest.approx(estimated[0], abs=1e-9)
        assert right == pytest.approx(estimated[1], abs=1e-9)


@pytest.mark.slow
def test_velocity_commands_walk_and_follow_the_command():
    config = Config().replace(**_MB_DCM)
    commands = Commands(((0.0, 0.0, 0.0, 0.6), (0.15, 0.0, 0.25, 2.4)), horizon_steps=3)
    done = walk.run_commands(config, commands)
    m, tracking = done.result.metrics(), done.result.meta["commands"]
    assert not m["fell"] and m["zmp_inside_support_ratio"] > 0.99
    assert abs(tracking["heading_error_deg"]) < 5.0
    assert abs(tracking["path_error_ratio"]) < 0.15
    assert len(done.result.meta["replan_costs_s"]) >= 3 and not done.result.meta["replan_failures"]


# ------------------------------------------------------------------ every generator
_WALKS = {
    "arc": {"walk": "arc", "radius_m": 0.5, "turn_deg": 45.0},
    "turn_in_place": {"walk": "turn_in_place", "turn_deg": 60.0},
    "sidestep": {"walk": "sidestep", "distance_m": 0.1, "direction": "right"},
    "backward": {"walk": "backward", "distance_m": 0.16},
    "velocity": {"walk": "velocity", "vx_mps": 0.1, "wz_radps": -0.2, "duration_s": 1.8},
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(_WALKS))
def test_each_generated_walk_walks_on_its_footsteps_and_heading(name):
    config = Config().replace(footsteps=_WALKS[name], **_MB_DCM)
    done = walk.run(config)
    m = done.metrics
    assert done.check["rms_x_m"] < 5e-4 and done.check["rms_y_m"] < 5e-4  # consistent plan
    assert not m["fell"] and m["zmp_inside_support_ratio"] > 0.99
    assert m["footstep_error_rms_m"] < 0.01 and m["footstep_yaw_error_max_deg"] < 2.0
    assert abs(m["heading_error_final_deg"]) < 2.0
    assert done.check["yaw_friction_margin"] > 0.0


@pytest.mark.slow
def test_a_footstep_list_walks_open_loop_too(tmp_path):
    from ezr.config_file import load_config

    config = load_config("examples/walks/s_curve.toml").replace(stabilizer={"type": "none"})
    done = walk.run(config)
    assert not done.metrics["fell"]
    assert done.pattern.yaw is not None and np.ptp(done.pattern.headings[:, 0]) > 0.5


def _replanner_at_touchdown(mode):
    """A replanner attached to a started stabilizer (MARI-3) and its first touch-down tick."""
    from ezr.robots.leg_ik import make_ik
    from ezr.sim.loop import _ClosedLoop

    config = Config().replace(planner={"iamr_mode": mode}, stabilizer={"type": "dcm"})
    commands = Commands(((0.2, 0.0, 0.3, 4.8),), horizon_steps=3)
    models = walk.models("mari3")
    replanner = Replanner(config, commands, make_ik(models.planning, "mari3"), models.planning)
    pattern = replanner.first_pattern()
    stabilizer = walk.make_stabilizer(config, models)
    _ClosedLoop(pattern, models.scene, stabilizer, replanner=replanner)  # starts and attaches
    support = np.asarray(stabilizer.ref.support)
    touchdowns = np.flatnonzero((support[:-1] != 0) & (support[1:] == 0)) + 1
    return replanner, stabilizer, models, touchdowns


def _fk_error(models, ref, rows):
    """The largest distance of the CoM and soles that the joints of ``rows`` put them at
    (MuJoCo's forward kinematics) from the reference's CoM and soles [m]."""
    import mujoco

    from ezr.robots.registry import get_robot

    model, data = models.planning, mujoco.MjData(models.planning)
    sites = [model.site(get_robot("mari3").sole_sites[side]).id for side in ("left", "right")]
    worst = 0.0
    for k in range(rows.start, rows.stop, 7):
        data.qpos[:3], data.qpos[3:7], data.qpos[7:] = ref.base_pos[k], ref.base_quat[k], ref.q[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        got = [data.subtree_com[0], data.site_xpos[sites[0]], data.site_xpos[sites[1]]]
        want = [ref.com[k], ref.foot_left[k], ref.foot_right[k]]
        worst = max(worst, *(float(np.linalg.norm(g - w)) for g, w in zip(got, want, strict=True)))
    return worst


def test_a_replan_that_fails_hands_over_the_rest_of_the_last_plan_with_its_joints():
    """A one-body replan solves the joints of the rows the stabilizer takes at once, as
    the ticks come to them; when the next replan fails, the rest of its plan goes in with
    its joints solved then."""
    from ezr.control.reference_rows import AHEAD_TICKS
    from ezr.errors import KinematicsError

    replanner, stabilizer, models, touchdowns = _replanner_at_touchdown("euler")
    ref, k0, k1 = stabilizer.ref, int(touchdowns[0]), int(touchdowns[1])
    stabilizer.estimator.estimate.sole[:, 0] += 0.003  # the new plan 3 mm off the last
    replanner(k0)
    assert replanner._pending is not None and replanner._stale is not None
    first, stop = replanner._pending[1] + replanner._pending[2], replanner._stale[1]
    assert first < stop  # joints not solved yet for these rows
    ahead = k0 + AHEAD_TICKS + 1
    assert _fk_error(models, ref, slice(k0, ahead)) < 1e-6  # the first ticks' at once
    assert _fk_error(models, ref, slice(ahead, first)) > 1e-3  # the rest the plan's before
    for k in range(k0 + 1, k1):  # the ticks to the next touch-down, as the loop calls it
        replanner(k)
    assert _fk_error(models, ref, slice(k0, first)) < 1e-6
    replanner._pattern = lambda *args: (_ for _ in ()).throw(KinematicsError("injected"))
    replanner(k1)  # fails: the rest of the plan of k0 is taken
    assert [text for _, text in replanner.failures] == ["injected"]
    assert replanner._pending is None and replanner._stale is None
    assert _fk_error(models, ref, slice(first, stop)) < 1e-6


def test_a_multibody_replan_starts_from_the_references_l_dot_and_judges_what_it_writes(
    monkeypatch,
):
    """Its iteration starts from the L̇ the reference was planned with and judges its
    change over the rows the stabilizer takes at once: fewer passes than from rest, those
    rows as consistent as a whole plan's (the robot's L̇ along their joint motion)."""
    import ezr.consistency as consistency
    from ezr.robots.centroidal import Centroidal

    seen = []
    original = consistency.plan_multibody

    def spy(config, model, layout, iamr_start=None, judged=None):
        result = original(config, model, layout, iamr_start, judged)
        seen.append((iamr_start is not None, judged, result))
        return result

    monkeypatch.setattr(consistency, "plan_multibody", spy)
    passes, replans = {}, {}
    for warm in (True, False):
        replanner, stabilizer, models, touchdowns = _replanner_at_touchdown("multibody")
        if not warm:
            replanner._iamr = None  # as a replanner without the reference's L̇
        k0, estimate = int(touchdowns[0]), stabilizer.estimator.estimate
        estimate.sole[0], estimate.sole[1] = (
            stabilizer.ref.foot_left[k0],
            stabilizer.ref.foot_right[k0],
        )
        estimate.sole_yaw[:] = stabilizer.ref.yaw[k0, 1:]  # standing where planned
        replanner(k0)
        assert not replanner.failures
        started, judged, result = seen[-1]
        assert started == warm and judged is not None
        passes[warm], replans[warm] = len(result.passes), (judged, result.pattern)
    assert passes[True] < passes[False]
    config = Config()
    judged, p = replans[True]
    qpos = np.hstack([p.base_pos, p.base_quat, p.q])
    l_dot = Centroidal(models.planning).evaluate(p.t, qpos).angmom_rate[:judged, :2]
    weight = config.robot.mass_kg * config.planner.gravity_mps2
    assert np.abs(l_dot - p.iamr[:judged, :2]).max() / weight <= config.planner.multibody_tol_m


def test_a_later_stretch_of_joint_motion_out_of_reach_is_a_failure_not_a_crash():
    """The joint motion written as the ticks come: a stretch the legs cannot reach is a
    replan failure, and the reference keeps the joint motion it had from there on."""
    from ezr.control.reference_rows import AHEAD_TICKS
    from ezr.errors import KinematicsError

    replanner, stabilizer, _, touchdowns = _replanner_at_touchdown("zero")
    ref, k0 = stabilizer.ref, int(touchdowns[0])
    replanner(k0)
    rows = replanner._rows
    assert rows is not None and not replanner.failures
    kept = ref.q[k0 + AHEAD_TICKS + 1 :].copy()

    def out_of_reach(stop):
        raise KinematicsError("IK failed at t=1.2345 s (sample 99): out of the legs' reach")

    rows.series.solve = out_of_reach
    replanner(k0 + 1)
    assert replanner._rows is None
    assert [k for k, _ in replanner.failures] == [k0 + 1]
    assert f"tick {k0}'s plan" in replanner.failures[0][1]
    np.testing.assert_array_equal(ref.q[k0 + AHEAD_TICKS + 1 :], kept)


@pytest.mark.parametrize("mode", ["zero", "euler"])
def test_a_plan_sampled_up_to_a_sample_is_the_whole_plan_there(mode):
    """`plan(upto=)`: the phases that begin before the sample are the whole plan's, to the
    bit (a one-body replan samples only the rows it writes)."""
    from ezr.planning.footstep_velocity import from_schedule
    from ezr.planning.layout import footstep_layout
    from ezr.planning.planner import plan

    config = Config().replace(planner={"iamr_mode": mode})
    rows = from_schedule(config.gait, config.footsteps.limits, ((0.2, 0.0, 0.3, 2.4),)).rows
    layout = footstep_layout(config, rows)
    whole = plan(config, layout=layout)
    dt = config.planner.dt_s
    upto = round(whole.phases[1]["t_end"] / dt) + 4  # into the double support after a step
    part = plan(config, layout=layout, upto=upto)
    ends = [round(p["t_end"] / dt) for p in part.phases]
    assert ends[-1] >= upto > ends[-2] and len(part.phases) < len(whole.phases)
    for name in ("com_pos", "com_vel", "zmp_ref", "foot_left", "foot_right", "headings"):
        np.testing.assert_array_equal(
            getattr(part, name)[: ends[-1]], getattr(whole, name)[: ends[-1]]
        )
    assert not np.array_equal(part.com_pos, whole.com_pos)  # the rest is not sampled
