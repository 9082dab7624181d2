"""The soft-servo corrections: pelvis inclination and the double support's load split."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ezr import robots, walk
from ezr.control.soft_servos import LoadSplit, PelvisInclination
from ezr.errors import ConfigError
from ezr.params.loop import StabilizerParams
from ezr.planning.frames import quat_roll_pitch


@pytest.mark.parametrize(
    ("yaw", "pitch", "roll"), [(0.0, 0.03, -0.02), (1.2, -0.1, 0.05), (-2.8, 0.2, 0.3)]
)
def test_roll_pitch_are_the_tilt_in_the_heading_frame(
    yaw: float, pitch: float, roll: float
) -> None:
    x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    assert quat_roll_pitch(w, x, y, z) == pytest.approx((roll, pitch), abs=1e-12)


@pytest.fixture(scope="module")
def g1_walk():  # type: ignore[no-untyped-def]
    config = robots.config("g1").replace(
        gait={"steps": 4}, planner={"iamr_mode": "multibody"}, stabilizer={"type": "dcm"}
    )
    models = walk.models("g1")
    planned = walk.plan(config, models)
    from ezr.sim.loop import _ClosedLoop

    loop = _ClosedLoop(planned.pattern, models.scene, None)
    return models.planning, loop.reference


def _dynamics(model, ref):  # type: ignore[no-untyped-def]
    from ezr.control.feedforward import inverse_dynamics

    return inverse_dynamics(model, ref, robots.get_robot("g1").sole_sites)


def test_pelvis_inclination_turns_the_support_legs_hips_against_the_tilt(g1_walk) -> None:  # type: ignore[no-untyped-def]
    model, ref = g1_walk
    legs = robots.get_robot("g1").leg_joints
    pelvis = PelvisInclination(model, ref, legs, gain_per_s=10.0, max_offset_rad=0.05)
    x, y, z, w = Rotation.from_euler("ZYX", [0.4, 0.02, -0.01]).as_quat()
    quat = np.array([w, x, y, z])
    names = list(ref.joint_names)
    col = {n: names.index(n) for n in names}
    ctrl = np.zeros(len(names))
    pelvis(1, quat, ctrl)  # left support: the left hips only
    dt = float(ref.t[1] - ref.t[0])
    assert ctrl[col["left_hip_pitch_joint"]] == pytest.approx(10.0 * 0.02 * dt)
    assert ctrl[col["left_hip_roll_joint"]] == pytest.approx(-10.0 * 0.01 * dt)
    assert ctrl[col["right_hip_pitch_joint"]] == 0.0 and ctrl[col["right_hip_roll_joint"]] == 0.0
    for _ in range(10_000):  # integrated, then held at the limit
        ctrl[:] = 0.0
        pelvis(0, quat, ctrl)
    assert ctrl[col["left_hip_pitch_joint"]] == pytest.approx(0.05)
    assert ctrl[col["right_hip_roll_joint"]] == pytest.approx(-0.05)
    with pytest.raises(ConfigError, match=r"left_hip_yaw_joint.* x axis"):
        PelvisInclination(model, ref, {**legs, "left": (legs["left"][0], legs["left"][0],
                          "left_hip_pitch_joint", *legs["left"][3:])}, 1.0, 0.1)  # fmt: skip


def test_load_split_rows_are_the_soles_vertical_jacobians(g1_walk) -> None:  # type: ignore[no-untyped-def]
    # (J_L,z - J_R,z) over the plan's joints, against central differences of the soles'
    # heights at a double-support tick.
    import mujoco

    model, ref = g1_walk
    split = LoadSplit(ref, _dynamics(model, ref), 1.0, 0.0)
    k = int(np.flatnonzero(ref.support == 0)[400])
    names = list(ref.joint_names)
    ids = [model.joint(n).id for n in names]
    qadr = model.jnt_qposadr[ids]
    data = mujoco.MjData(model)
    sites = [model.site(s).id for s in ("left_sole", "right_sole")]

    def heights(q: np.ndarray) -> float:
        data.qpos[:] = model.qpos0
        data.qpos[0:3], data.qpos[3:7] = ref.base_pos[k], ref.base_quat[k]
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        return float(data.site_xpos[sites[0], 2] - data.site_xpos[sites[1], 2])

    h = 1e-6
    fd = np.array([(heights(ref.q[k] + h * e) - heights(ref.q[k] - h * e)) / (2 * h)
                   for e in np.eye(len(names))])  # fmt: skip
    np.testing.assert_allclose(split.rows[k], fd, atol=1e-7)
    assert np.all(split.rows[ref.support != 0] == 0.0)


def test_load_split_moves_weight_only_when_the_corrected_split_differs(g1_walk) -> None:  # type: ignore[no-untyped-def]
    model, ref = g1_walk
    split = LoadSplit(ref, _dynamics(model, ref), 1.0, 0.5)
    k = int(np.flatnonzero(ref.support == 0)[400])
    soles = np.stack([ref.foot_left[k], ref.foot_right[k]])
    zmp = np.asarray(ref.zmp[k], dtype=float)
    share = float(np.dot(zmp - soles[1, :2], soles[0, :2] - soles[1, :2])
                  / np.sum((soles[0, :2] - soles[1, :2]) ** 2))  # fmt: skip
    force = np.array([share, 1.0 - share]) * 320.0
    ctrl = np.zeros(len(ref.joint_names))
    split(k, ref, zmp, soles, force, ctrl)  # the plan's split, carried as planned
    np.testing.assert_allclose(ctrl, 0.0, atol=1e-12)
    toward_left = zmp + 0.3 * (soles[0, :2] - zmp)
    split(k, ref, toward_left, soles, force, ctrl)
    moved = 1.5 * 0.3 * (1.0 - share) * 320.0  # g_t (s_d - s_p) F + g_f (s_d F - f_L)
    np.testing.assert_allclose(ctrl, -moved * split.rows[k] * split.inv_kp, rtol=1e-9)
    ctrl[:] = 0.0
    split(int(np.flatnonzero(ref.support == 1)[0]), ref, toward_left, soles, force, ctrl)
    assert np.all(ctrl == 0.0)  # single support: nothing


def test_soft_servo_settings_are_checked() -> None:
    for name in ("pelvis_gain_per_s", "max_pelvis_offset_rad", "load_split_gain",
                 "load_feedback_gain", "swing_pitch_share"):  # fmt: skip
        with pytest.raises(ConfigError, match=name):
            StabilizerParams(**{name: -1.0})
    with pytest.raises(ConfigError, match="swing_pitch_share"):
        StabilizerParams(swing_pitch_share=1.5)
    assert math.isclose(StabilizerParams().pelvis_gain_per_s, 0.0)  # off unless turned on
    assert math.isclose(StabilizerParams().swing_pitch_share, 0.0)


@pytest.mark.slow
def test_the_g1_at_its_vendors_gains_walks_four_steps_with_the_stabilizer() -> None:
    # At Unitree's PD gains the G1 cannot stand open loop (ankle 40 N·m/rad against m g l
    # ≈ 200 N·m/rad); its entry's soft-servo corrections walk it with `dcm`. Without the
    # pelvis, swing-hip and load-split corrections the same walk is 5 times further off
    # its CoM (3.4 mm RMS against 0.7).
    base = robots.config("g1").replace(
        gait={"steps": 4}, planner={"iamr_mode": "multibody"}, stabilizer={"type": "dcm"}
    )
    done = walk.run(base)
    metrics = done.metrics
    assert not metrics["fell"]
    assert metrics["zmp_inside_support_ratio"] > 0.99
    assert metrics["com_rms_error_m"] < 0.01
    bare = walk.run(base.replace(stabilizer={"pelvis_gain_per_s": 0.0, "load_split_gain": 0.0,
                                             "load_feedback_gain": 0.0,
                                             "swing_pitch_share": 0.0}))  # fmt: skip
    assert bare.metrics["com_rms_error_m"] > 2.0 * metrics["com_rms_error_m"]


@pytest.mark.parametrize("pitch", [0.06, -0.04])
def test_the_swing_hip_turned_back_keeps_its_foot_where_an_upright_pelvis_puts_it(  # type: ignore[no-untyped-def]
    g1_walk, pitch: float
) -> None:
    # On a pitched pelvis the swing sole (from the swing hip's anchor) moves by about the
    # leg's length times the pitch; with the swing hip pitch turned back by it, by a tenth
    # of that at most. The pelvis's roll is left to the support legs.
    roll = 0.0
    import mujoco

    model, ref = g1_walk
    legs = robots.get_robot("g1").leg_joints
    pelvis = PelvisInclination(model, ref, legs, gain_per_s=0.0, max_offset_rad=0.1,
                               swing_share=1.0)  # fmt: skip
    k = int(np.flatnonzero(ref.support == 1)[100])  # left support: the right leg swings
    names = list(ref.joint_names)
    qadr = model.jnt_qposadr[[model.joint(n).id for n in names]]
    data = mujoco.MjData(model)
    hip, sole = model.joint("right_hip_pitch_joint").id, model.site("right_sole").id

    def swing_sole(tilt: tuple[float, float], q: np.ndarray) -> np.ndarray:
        x, y, z, w = Rotation.from_euler("ZYX", [0.0, tilt[1], tilt[0]]).as_quat()
        data.qpos[:] = model.qpos0
        data.qpos[3:7], data.qpos[qadr] = (w, x, y, z), q
        mujoco.mj_kinematics(model, data)
        return data.site_xpos[sole] - data.xanchor[hip]

    upright = swing_sole((0.0, 0.0), ref.q[k])
    x, y, z, w = Rotation.from_euler("ZYX", [0.0, pitch, roll]).as_quat()
    ctrl = np.zeros(len(names))
    pelvis(1, np.array([w, x, y, z]), ctrl)
    support = [names.index(n) for n in legs["left"]]
    assert np.all(ctrl[support] == 0.0)  # no gain: the support leg untouched
    tilted = np.linalg.norm(swing_sole((roll, pitch), ref.q[k]) - upright)
    turned = np.linalg.norm(swing_sole((roll, pitch), ref.q[k] + ctrl) - upright)
    assert tilted > 0.5 * 0.5 * abs(pitch)  # half a metre of leg, at least half of it
    assert turned < 0.1 * tilted
    x, y, z, w = Rotation.from_euler("ZYX", [0.0, pitch, 0.05]).as_quat()
    rolled = np.zeros(len(names))
    pelvis(1, np.array([w, x, y, z]), rolled)
    assert rolled[names.index("right_hip_roll_joint")] == 0.0  # no roll on the swing hip
