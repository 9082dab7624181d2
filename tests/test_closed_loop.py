"""The closed loop: sensors, estimator, DCM stabilizer, simulation profiles, pushes."""

from __future__ import annotations

import ast
import copy
import dataclasses
import inspect
import typing
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ezr.control
from ezr.control.dcm import DcmStabilizer, clamp_to_feet
from ezr.control.estimator_groups import (
    ESTIMATE_DTYPE,
    MODEL_DTYPE,
    SENSORS_DTYPE,
    STATE_DTYPE,
)
from ezr.control.estimator_kernel import estimate
from ezr.control.feedback_kernel import DampingGains, FeedbackGains
from ezr.control.groups import field_views, new_group
from ezr.control.plan_arrays import PlanArrays
from ezr.control.records import SensorRecord
from ezr.control.step_kernel import StepGains
from ezr.errors import ConfigError
from ezr.params import Config
from ezr.params.loop import StabilizerParams
from ezr.pipeline import plan_pattern
from ezr.sim.loop import Push
from ezr.sim.simulate import simulate

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def walk4():  # type: ignore[no-untyped-def]
    return plan_pattern(Config().replace(gait={"steps": 4}, planner={"iamr_mode": "multibody"}))


@pytest.fixture(scope="module")
def walk6():  # type: ignore[no-untyped-def]
    # The push spec's walk (examples/stabilizer_push.toml): 6 steps, multibody plan.
    return plan_pattern(Config().replace(gait={"steps": 6}, planner={"iamr_mode": "multibody"}))


@pytest.fixture(scope="module")
def dcm_run(walk4):  # type: ignore[no-untyped-def]
    return simulate(walk4, stabilizer=DcmStabilizer(StabilizerParams(type="dcm")))


def _mid_single_support(pattern, number: int = 1) -> float:  # type: ignore[no-untyped-def]
    singles = [p for p in pattern.phases if p["kind"] == "single"]
    phase = singles[number]
    return 0.5 * (phase["t_start"] + phase["t_end"])


def test_estimator_recovers_com_and_dcm_against_ground_truth(dcm_run) -> None:  # type: ignore[no-untyped-def]
    m = dcm_run.metrics()
    # Stated tolerances (README): CoM within 1 mm RMS, DCM within 5 mm RMS over the walk.
    assert m["estimator_com_rms_m"] < 0.001
    assert m["estimator_dcm_rms_m"] < 0.005
    est = dcm_run.control["com_estimated"]
    # Height too: within 6 mm at every tick (the worst are a few ticks after a lift-off,
    # while the swing foot's inertia reads as a contact on its F/T sensor).
    assert np.max(np.abs(est[:, 2] - dcm_run.com[:, 2])) < 0.006


def _estimator_model(**values: float) -> np.ndarray:  # type: ignore[type-arg]
    """The estimator kernel's model for the synthetic postures of :func:`_odometry_tick`.

    Soles at sites 0, 1, F/T sensors at 2, 3, massless feet, a 40 kg robot; ``values``
    replace its constants.
    """
    constants = {"gravity": 9.81, "contact_force_n": 20.0, "dt": 0.001, "omega": 4.1,
                 "l1": 100.0, "l2": 1000.0, "half_length_m": 0.11, "half_width_m": 0.065,
                 "pivot_force_n": 200.0, "external_force_s": 0.0, "mass_kg": 40.0}  # fmt: skip
    return new_group(
        MODEL_DTYPE,
        sole_sites=np.array([0, 1]),
        ft_sites=np.array([2, 3]),
        foot_bodies=np.array([0, 1]),
        pelvis_body=2,
        ankle_joints=np.array([[0, 1], [2, 3]]),
        foot_mass=np.zeros(2),
        **(constants | values),
    )


def _odometry_tick(
    rel_soles: np.ndarray,  # type: ignore[type-arg]
    fz: tuple[float, float],
    state: dict,  # type: ignore[type-arg]
    sole_rot: np.ndarray | None = None,  # type: ignore[type-arg]
    cop: np.ndarray | None = None,  # type: ignore[type-arg]
    shear: np.ndarray | None = None,  # type: ignore[type-arg]
    imu_accel: np.ndarray | None = None,  # type: ignore[type-arg]
    model: np.ndarray | None = None,  # type: ignore[type-arg]
    out: dict | None = None,  # type: ignore[type-arg]
) -> np.ndarray:  # type: ignore[type-arg]
    """One call of the estimator's kernel on a synthetic posture; returns the pelvis.

    ``rel_soles`` (2, 3): sole centers relative to the pelvis, world axes; ``sole_rot``
    (2, 3, 3) their orientations (level and forward when omitted); ``cop`` (2, 3) the
    points, relative to the pelvis, where the floor pushes on each foot (under the
    sole centers when omitted), ``shear`` (2, 2) its horizontal forces on them (none);
    ``imu_accel`` (3,) the specific force (none). The F/T sites are 5 cm above the sole
    centers, aligned with the world; the feet weigh nothing; the robot 40 kg. ``out``
    gets the kernel's outputs by name.
    """
    rot = np.tile(np.eye(3), (2, 1, 1)) if sole_rot is None else sole_rot
    ft_pos = rel_soles + np.array([0.0, 0.0, 0.05])
    site_xpos = np.vstack([rel_soles, ft_pos])  # soles, F/T sites
    site_xmat = np.vstack([rot.reshape(2, 9), np.tile(np.eye(3).ravel(), (2, 1))])
    subtree_com = np.array([rel_soles[0], rel_soles[1], [0.0, 0.0, -0.1]])
    where = rel_soles if cop is None else cop
    floor_force = np.array([[0.0, 0.0, fz[0]], [0.0, 0.0, fz[1]]])
    if shear is not None:
        floor_force[:, :2] = shear
    ft_force = -floor_force  # what the foot exerts on the leg: the floor's, negated
    ft_torque = -np.cross(where - ft_pos, floor_force)
    state.setdefault("point", np.zeros((2, 2)))
    out = {} if out is None else out
    sensors = new_group(SENSORS_DTYPE, ft_force=ft_force, ft_torque=ft_torque,
                        imu_accel=np.zeros(3) if imu_accel is None else imu_accel)  # fmt: skip
    arrays = new_group(ESTIMATE_DTYPE, contact=True)
    kept = new_group(
        STATE_DTYPE, **{name: state[name] for name in ("anchor", "point", "was", "obs")}
    )
    estimate(site_xpos, site_xmat, subtree_com, np.zeros((4, 3)),
             np.tile(np.eye(3).ravel(), (4, 1)), sensors,
             _estimator_model() if model is None else model, kept, arrays)  # fmt: skip
    for name, view in field_views(kept).items():  # the state, kept in the caller's arrays
        state[name][...] = view
    out |= {name: view for name, view in field_views(arrays).items() if name != "contact"}
    return out["pelvis"]


def _yaw(angle: float) -> np.ndarray:  # type: ignore[type-arg]
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_the_observer_takes_the_feet_forces_and_the_accelerometer_for_a_push_only() -> None:
    # The thresholds are the default filter's (10 ms) on a 50 Hz shake: what they protect is
    # that the pelvis's shaking on the legs does not reach the velocity estimate while a
    # push the feet do not feel does, with the filter's lag.
    # Left single support, 40 kg. The observer's kinematic correction is off (gains 0),
    # so its velocity is the integral of the acceleration it uses.
    rel = np.array([[0.0, 0.08, -0.55], [0.0, -0.08, -0.25]])

    def velocity(tau: float, shear_x: float, accel: Callable[[int], float]) -> np.ndarray:  # type: ignore[type-arg]
        model = _estimator_model(l1=0.0, l2=0.0, external_force_s=tau)
        state = {"anchor": np.array([[0.0, 0.08, 0.0], [0.0, -0.08, 0.3]]),
                 "was": np.array([True, False]), "obs": np.zeros(7)}  # fmt: skip
        out: dict = {}  # type: ignore[type-arg]
        v = []
        for k in range(100):
            shear = np.array([[shear_x, 0.0], [0.0, 0.0]])
            imu = np.array([accel(k), 0.0, 9.81])
            _odometry_tick(rel, (392.4, 0.0), state, shear=shear, imu_accel=imu, model=model,
                           out=out)  # fmt: skip
            v.append(out["com_vel"][0])
        return np.array(v)

    # The floor pushes the robot forward at 1 m/s² (40 N); the pelvis, shaking on the
    # legs, reads that and ±3 m/s² at 50 Hz. With the feet's forces the velocity ramp
    # keeps a third of the shake's ripple (a 10 ms low-pass at 50 Hz); on the
    # accelerometer alone, all of it.
    t = np.arange(100) * 0.001

    def shaking(k: int) -> float:
        return 1.0 + 3.0 * np.sin(2 * np.pi * 50.0 * k * 0.001)

    ripple = {tau: np.ptp(velocity(tau, 40.0, shaking)[50:] - t[50:]) for tau in (0.0, 0.01)}
    assert ripple[0.01] < 0.35 * ripple[0.0]
    # A push of 200 N the feet do not feel: the accelerometer's 5 m/s² is taken in with
    # the filter's lag, v → a (t - τ), τ 9-10 ms (the 1 ms discrete filter's 9 ms).
    pushed = velocity(0.01, 0.0, lambda k: 5.0)
    lag = (5.0 * (t[50:] + 0.001) - pushed[50:]) / 5.0
    assert np.all((lag > 0.0085) & (lag < 0.0100))
    np.testing.assert_allclose(velocity(0.0, 0.0, lambda k: 5.0), 5.0 * (t + 0.001), rtol=1e-9)


def test_odometry_keeps_a_pivoting_foot_on_the_point_it_turns_about() -> None:
    # Left single support, the floor pushing at the sole's front inner corner (a push's
    # aftermath): the foot turns 25° about the vertical through that corner, and about
    # its toe 8° in pitch; the pelvis does not move. The odometry keeps the corner, where
    # the center of pressure is, on the floor: the pelvis estimate stays put while the
    # sole's center moves 5 cm. (Anchored at the sole's center, it moved with it.)
    pelvis = np.array([0.0, 0.0, 0.55])
    corner = np.array([0.11, 0.08 - 0.065, 0.0])
    to_center = np.array([-0.11, 0.065, 0.0])

    def posture(yaw: float, pitch: float) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[type-arg]
        c, s = np.cos(pitch), np.sin(pitch)
        rot = _yaw(yaw) @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        soles = np.array([corner + rot @ to_center, [0.0, -0.08, 0.3]]) - pelvis
        return soles, np.stack([rot, np.eye(3)])

    state = {"anchor": np.array([[0.0, 0.08, 0.0], [0.0, -0.08, 0.3]]),
             "was": np.array([True, False]), "obs": np.zeros(7)}  # fmt: skip
    cop = np.array([corner - pelvis, [0.0, 0.0, 0.0]])
    for k in range(51):
        soles, rot = posture(np.radians(-25.0) * k / 50, np.radians(8.0) * k / 50)
        estimated = _odometry_tick(soles, (390.0, 0.0), state, rot, cop)
        np.testing.assert_allclose(estimated, pelvis, atol=1e-9)
    assert np.hypot(*(soles[0, :2] - (np.array([0.0, 0.08]) - pelvis[:2]))) > 0.045
    np.testing.assert_allclose(state["anchor"][0, :2], corner[:2], atol=1e-12)
    # A foot that carries less than half the weight keeps its point (its CoP is the F/T
    # sensor's noise and the foot's inertia as much as a contact).
    light = {"anchor": np.array([[0.0, 0.08, 0.0], [0.0, -0.08, 0.0]]),
             "was": np.array([True, True]), "obs": np.zeros(7)}  # fmt: skip
    soles, rot = posture(0.0, 0.0)
    soles[1] = np.array([0.0, -0.08, 0.0]) - pelvis
    at = np.array([corner, [0.0, -0.08, 0.0]]) - pelvis
    _odometry_tick(soles, (150.0, 240.0), light, rot, at)
    np.testing.assert_array_equal(light["point"], 0.0)


def test_odometry_follows_the_foot_that_carries_the_load() -> None:
    # Both feet down, 360 N on the left, 40 N on the right. The lightly loaded right foot
    # slides 5 mm forward (a landing foot settling): the pelvis estimate stays where the
    # loaded foot says, within a few ticks, and the right foot's anchor moves with it.
    # If the loaded foot slides, the estimate goes with it (slip is not observable).
    rel = np.array([[0.0, 0.08, -0.55], [0.0, -0.08, -0.55]])
    state = {"anchor": np.array([[0.0, 0.08, 0.0], [0.0, -0.08, 0.0]]),
             "was": np.ones(2, dtype=bool), "obs": np.zeros(7)}  # fmt: skip
    np.testing.assert_allclose(_odometry_tick(rel, (360.0, 40.0), state), [0.0, 0.0, 0.55])
    slid = rel + np.array([[0.0, 0.0, 0.0], [0.005, 0.0, 0.0]])
    first = _odometry_tick(slid, (360.0, 40.0), state)
    assert -0.0006 < first[0] < -0.0004  # a tenth of the slide, for one tick
    for _ in range(10):
        pelvis = _odometry_tick(slid, (360.0, 40.0), state)
    assert abs(pelvis[0]) < 1e-9
    np.testing.assert_allclose(state["anchor"][1, :2], [0.005, -0.08], atol=1e-9)
    np.testing.assert_allclose(state["anchor"][0, :2], [0.0, 0.08])
    loaded_slid = slid + np.array([[0.005, 0.0, 0.0], [0.0, 0.0, 0.0]])
    for _ in range(12):
        pelvis = _odometry_tick(loaded_slid, (360.0, 40.0), state)
    assert abs(pelvis[0] + 0.005) < 1e-9


def test_a_foot_touching_down_takes_its_anchor_from_the_loaded_one() -> None:
    # The right foot swung 0.3 m forward; its anchor is still where it lifted off. It
    # lands hard (558 N against the left foot's 289 N): the pelvis estimate stays where
    # the left foot says, and the right foot's anchor is set from it. (Its stale anchor
    # used to enter the force-weighted average on the touch-down tick: a 10 mm jump.)
    rel = np.array([[0.0, 0.08, -0.55], [0.15, -0.08, -0.55]])
    state = {"anchor": np.array([[0.0, 0.08, 0.0], [-0.15, -0.08, 0.0]]),
             "was": np.array([True, False]), "obs": np.zeros(7)}  # fmt: skip
    np.testing.assert_allclose(_odometry_tick(rel, (289.0, 558.0), state), [0.0, 0.0, 0.55])
    np.testing.assert_allclose(state["anchor"][1, :2], [0.15, -0.08])
    np.testing.assert_allclose(_odometry_tick(rel, (289.0, 558.0), state), [0.0, 0.0, 0.55])


def test_odometry_carries_the_pelvis_through_a_flight_and_anchors_the_landing_foot() -> None:
    # Both feet leave the floor while the CoM moves at 0.5 m/s: no foot anchors the
    # pelvis, which moves on with the observer's CoM (the accelerometer reads no
    # horizontal acceleration). The foot that lands takes its anchor from there, not
    # from where it lifted off.
    rel = np.array([[0.0, 0.08, -0.55], [0.0, -0.08, -0.55]])
    state = {"anchor": np.array([[0.0, 0.08, 0.0], [0.0, -0.08, 0.0]]),
             "was": np.ones(2, dtype=bool), "obs": np.zeros(7)}  # fmt: skip
    np.testing.assert_allclose(_odometry_tick(rel, (200.0, 200.0), state), [0.0, 0.0, 0.55])
    state["obs"][2] = 0.5  # the CoM's velocity along x
    for k in range(1, 11):
        pelvis = _odometry_tick(rel, (0.0, 0.0), state)
        assert pelvis[0] == pytest.approx(0.5 * 0.001 * k, abs=1e-12)
    assert not state["was"].any()  # no anchor is kept through the flight
    landed = _odometry_tick(rel, (300.0, 0.0), state)  # the left foot lands
    assert landed[0] == pytest.approx(0.0055, abs=1e-12)
    np.testing.assert_allclose(state["anchor"][0, :2], [0.0055, 0.08], atol=1e-12)


def test_the_accelerometer_lets_the_dcm_estimate_follow_a_push(walk6) -> None:  # type: ignore[no-untyped-def]
    # 200 N forward for 0.1 s (hardware profile): the push is in no model of the robot,
    # but the IMU's accelerometer feels it, against the floor's forces on the feet. The
    # DCM estimate stays within 3.5 cm of the truth through the push (2.6 cm; 2.6-4.3 cm
    # on seeds 0-4; the accelerometer alone, 3.4-5.3 cm). A pendulum observer driven by
    # the measured ZMP, as before, fell 5.6 cm behind (5.1-6.4 cm).
    from ezr.sim.perturb import Perturbation

    push = Perturbation(push_force_n=180.0, push_direction_deg=0.0).push(walk6)
    assert push is not None
    run = simulate(walk6, push=push, profile="hardware",
                   stabilizer=DcmStabilizer(StabilizerParams(type="dcm")))  # fmt: skip
    omega = np.sqrt(run.meta["gravity"] / (run.com_ref[0, 2] - run.sole_left[0, 2]))
    truth = run.com[:, :2] + np.gradient(run.com[:, :2], run.t, axis=0) / omega
    during = (run.t >= push.start_s) & (run.t <= push.start_s + push.duration_s)
    error = np.linalg.norm(run.control["dcm"][during] - truth[during], axis=1)
    assert error.max() < 0.035


def test_dcm_short_walk_meets_the_shares(dcm_run) -> None:  # type: ignore[no-untyped-def]
    # The default gains on the unpushed 4-step walk. What the shares protect: the feet stay
    # flat (the ZMP inside the soles, hardly ever on an edge the foot would tip about),
    # the swing foot clears the floor, and it lands without a hammer blow (the floor's
    # peak force under twice the weight).
    m = dcm_run.metrics()
    assert not m["fell"]
    assert m["zmp_inside_support_ratio"] >= 0.995
    assert m["zmp_on_edge_ratio"] <= 0.01
    assert m["swing_contact_ratio"] <= 0.01
    assert m["airborne_s"] == 0.0  # a foot is always on the floor
    weight = dcm_run.meta["mass"] * dcm_run.meta["gravity"]
    peak = (dcm_run.grf_left + dcm_run.grf_right).max() / weight
    assert m["normal_force_peak_ratio"] == pytest.approx(peak)
    assert 1.0 < m["normal_force_peak_ratio"] < 2.0
    assert m["reach_limited_s"] == 0.0  # every correction within the legs' reach
    assert m["stabilizer"] == "dcm"
    assert dcm_run.meta["stabilizer_gains"]["dcm_gain_per_s"] == StabilizerParams().dcm_gain_per_s


def test_the_swing_foot_is_let_down_onto_the_floor_not_dropped(dcm_run) -> None:  # type: ignore[no-untyped-def]
    # The swing sole is held its landing clearance above the plan until touch-down; in
    # the double support that follows the offset decays over a few ticks. Dropped in one
    # tick (2.9 mm), it hammered the floor at 4.2x the weight and bounced both feet.
    heights = dcm_run.control["foot_height_offset"]
    assert np.abs(np.diff(heights, axis=0)).max() < 0.5e-3
    weight = dcm_run.meta["mass"] * dcm_run.meta["gravity"]
    assert (dcm_run.grf_left + dcm_run.grf_right).max() < 2.0 * weight


def test_dcm_survives_a_lateral_push_at_mid_single_support(walk4) -> None:  # type: ignore[no-untyped-def]
    # A small sideways push (40 N for 0.1 s, 4 N·s) that the ankles and CoM correction
    # absorb, no step needed.
    push = Push(force=(0.0, 40.0, 0.0), start_s=_mid_single_support(walk4), duration_s=0.1)
    closed = simulate(walk4, push=push, stabilizer=DcmStabilizer(StabilizerParams(type="dcm")))
    assert not closed.fell


def test_lateral_push_that_fells_open_loop_is_survived_with_dcm(walk4) -> None:  # type: ignore[no-untyped-def]
    # 160 N for 0.1 s at mid single support on the right foot, to the left (the swing
    # side): open loop falls; the stabilizer steps the left foot out and walks on.
    push = Push(force=(0.0, 160.0, 0.0), start_s=_mid_single_support(walk4, 2), duration_s=0.1)
    open_loop = simulate(walk4, push=push)
    closed = simulate(walk4, push=push, stabilizer=DcmStabilizer(StabilizerParams(type="dcm")))
    assert open_loop.fell
    assert not closed.fell
    assert closed.meta["push"]["force_n"] == [0.0, 160.0, 0.0]
    offset = closed.control["foot_offset"]
    assert np.nanmax(offset[:, 0, 1]) > 0.02  # the left foot landed further left
    # Without footstep adjustment the stabilizer falls too: the step is what saves it.
    ankles_only = StabilizerParams(type="dcm", step_max_m=0.0)
    assert simulate(walk4, push=push, stabilizer=DcmStabilizer(ankles_only)).fell


def test_the_levelled_swing_foot_stops_a_push_toward_the_support_foots_outside(walk6) -> None:  # type: ignore[no-untyped-def]
    # 140 N toward the support foot's outside (hardware profile seed 1, the push spec's
    # walk): the support foot rolls onto its outer edge and the robot with it. The swing
    # foot, turned level from its measured tilt, lands flat and the walk goes on; left
    # tilted, it lands on its own edge and the robot falls. (On seed 0 both survive
    # since the odometry keeps a pivoting foot's CoP on the floor.) Without step timing:
    # with its hold (ezr.control.step_timing) the unlevelled walk survives too.
    from ezr.sim.perturb import Perturbation

    push = Perturbation(push_force_n=140.0, push_direction_deg=270.0).push(walk6)

    def run(level: float):  # type: ignore[no-untyped-def]
        gains = StabilizerParams(type="dcm", swing_level_gain_per_s=level, step_hold_s=0.0)
        return simulate(walk6, push=push, profile="hardware", seed=1,
                        stabilizer=DcmStabilizer(gains))  # fmt: skip

    assert not run(StabilizerParams().swing_level_gain_per_s).fell
    assert run(0.0).fell


def test_hardware_push_toward_the_swing_foot_twice_what_open_loop_survives(walk6) -> None:  # type: ignore[no-untyped-def]
    # The push target on the hardware profile (examples/stabilizer_push.toml,
    # seed 0): 0.1 s on the torso at mid single support of step 3 of 6, on the right
    # foot, to the left. Open loop falls at 140 N; dcm survives 240 N, and the pendulum's
    # bound with its 18 cm steps (311 N on the whole sole) is not exceeded.
    from ezr.sim.capture import push_bound
    from ezr.sim.perturb import Perturbation

    pushes = {f: Perturbation(push_force_n=f, push_direction_deg=90.0).push(walk6)
              for f in (140.0, 240.0)}  # fmt: skip
    assert simulate(walk6, push=pushes[140.0], profile="hardware").fell
    gains = StabilizerParams(type="dcm")
    closed = simulate(walk6, push=pushes[240.0], stabilizer=DcmStabilizer(gains),
                      profile="hardware")  # fmt: skip
    assert not closed.fell
    assert np.nanmax(closed.control["foot_offset"][:, 0, 1]) > 0.08  # a long step left
    bound = push_bound(walk6, pushes[240.0], (0.11, 0.06), step_max_m=gains.step_max_m,
                       step_inward_m=gains.step_inward_m)  # fmt: skip
    assert 240.0 < bound.step_n


def test_hardware_forward_push_survived_once_the_landed_foot_is_let_down_slowly(walk6) -> None:  # type: ignore[no-untyped-def]
    # The same walk pushed forward with 220 N (open loop falls from 140 N): the step
    # lands on a foot held up 1-2 cm against the support foot's roll; let down with the
    # 20 ms time constant alone, that pushes the landed leg into the floor, the robot
    # hops and falls; at most 0.1 m/s (landing_speed_mps), it walks on.
    from ezr.sim.perturb import Perturbation

    push = Perturbation(push_force_n=220.0, push_direction_deg=0.0).push(walk6)
    runs = {speed: simulate(walk6, push=push, profile="hardware", stabilizer=DcmStabilizer(
                StabilizerParams(type="dcm", landing_speed_mps=speed)))
            for speed in (0.1, 100.0)}  # fmt: skip
    assert not runs[0.1].fell
    assert runs[100.0].fell
    assert runs[0.1].meta["stabilizer_gains"]["landing_speed_mps"] == 0.1
    # It still leaves the floor, briefly, and lands at about three times its weight
    # (with the pendulum observer and 12 cm steps at 200 N: 252 ms off the floor, at 4.7
    # times its weight).
    hops = runs[0.1].metrics()
    normal = runs[0.1].grf_left + runs[0.1].grf_right
    after_first_contact = normal[np.argmax(normal > 0.0) :]
    assert hops["airborne_s"] == pytest.approx(np.sum(after_first_contact <= 0.0) * 0.001)
    assert 0.0 < hops["airborne_s"] < 0.05
    assert 2.0 < hops["normal_force_peak_ratio"] < 3.5
    # 240 N forward, twice what open loop survives (120 N), is survived too.
    harder = Perturbation(push_force_n=240.0, push_direction_deg=0.0).push(walk6)
    gains = StabilizerParams(type="dcm")
    stab = DcmStabilizer(gains)
    assert not simulate(walk6, push=harder, profile="hardware", stabilizer=stab).fell


def test_corrections_past_the_legs_reach_are_scaled_back_and_the_walk_goes_on(walk6) -> None:  # type: ignore[no-untyped-def]
    # 260 N forward (hardware profile): the step of up to 18 cm leaves the legs' reach
    # (a knee straight). The online IK then takes the largest share of the corrections
    # that solves; the walk goes on (here to a fall, as a robot's would), not to an IK
    # exception.
    from ezr.errors import KinematicsError
    from ezr.sim.perturb import Perturbation

    push = Perturbation(push_force_n=260.0, push_direction_deg=0.0).push(walk6)
    stab = DcmStabilizer(StabilizerParams(type="dcm"))
    run = simulate(walk6, push=push, profile="hardware", stabilizer=stab)
    scale = run.control["reach_scale"][:, 0]
    walked = run.t <= (run.fall_time if run.fell else run.t[-1])
    assert np.all((scale[walked] >= 0.0) & (scale[walked] <= 1.0))
    assert run.metrics()["reach_limited_s"] == pytest.approx(np.sum(scale[walked] < 1.0) * 0.001)
    assert run.metrics()["reach_limited_s"] > 0.0
    # The scaled-back solve, checked on a target 30 cm past the plan's CoM height.
    k = int(np.searchsorted(stab.ref.t, 1.0))
    plan = (stab.ref.com[k], stab.ref.foot_left[k], stab.ref.foot_right[k])
    q_plan, _ = stab.ik.solve_sample(*plan, stab.ref.q[k], None)
    stab.q_last, stab.base_last = q_plan, None
    far = plan[0] + np.array([0.0, 0.0, 0.3])
    with pytest.raises(KinematicsError):
        stab.ik.solve_sample(far, plan[1], plan[2], q_plan, None)
    q, _ = stab._solve(k, far, np.array([plan[1], plan[2]]))
    share = float(stab._reach[0])
    assert 0.0 < share < 1.0

    def at(s: float) -> np.ndarray:  # type: ignore[type-arg]
        com = plan[0] + s * (far - plan[0])
        return stab.ik.solve_sample(com, plan[1], plan[2], q_plan, None)[0]

    np.testing.assert_array_equal(q, at(share))
    with pytest.raises(KinematicsError):  # a halving further would not have solved
        at(share + 1 / 16)


def test_no_footstep_adjustment_without_a_large_dcm_error(dcm_run) -> None:  # type: ignore[no-untyped-def]
    # The unpushed walk's DCM errors stay within what the ankles absorb: no foot moves,
    # and the plan the feedback tracks is the planned one.
    assert np.nanmax(np.abs(dcm_run.control["foot_offset"])) == 0.0


def test_controller_receives_a_sensor_record_not_the_simulator_state() -> None:
    hints = typing.get_type_hints(DcmStabilizer.__call__)
    assert hints["record"] is SensorRecord
    fields = {f.name for f in dataclasses.fields(SensorRecord)}
    assert fields == {"t", "encoders", "imu_quat", "imu_gyro", "imu_accel", "ft_force",
                      "ft_torque"}  # fmt: skip
    # No module of ezr.control imports the simulator side.
    for path in Path(inspect.getfile(ezr.control)).parent.glob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                assert not node.module.startswith("ezr.sim"), path.name
            if isinstance(node, ast.Import):
                assert not any(a.name.startswith("ezr.sim") for a in node.names), path.name


class _Recording:
    """A stabilizer passed through, keeping a copy of every sensor record and output."""

    def __init__(self, inner: DcmStabilizer) -> None:
        self.inner, self.name, self.gains = inner, inner.name, inner.gains
        self.ticks: list[tuple[int, SensorRecord, np.ndarray]] = []  # type: ignore[type-arg]

    def start(self, reference) -> None:  # type: ignore[no-untyped-def]
        # The plan as it came: a step timing hold rewrites the reference it was given.
        self.reference = copy.deepcopy(reference)
        self.inner.start(reference)

    def __call__(self, k: int, record: SensorRecord, ctrl: np.ndarray) -> None:  # type: ignore[type-arg]
        kept = SensorRecord(**{f.name: np.array(getattr(record, f.name), copy=True)
                               for f in dataclasses.fields(SensorRecord)})  # fmt: skip
        self.inner(k, record, ctrl)
        self.ticks.append((k, kept, ctrl.copy()))

    def log(self, n: int | None = None) -> dict:  # type: ignore[type-arg]
        return self.inner.log(n)


def test_the_stabilizer_replayed_on_its_sensor_records_alone_gives_the_same_targets(walk4) -> None:  # type: ignore[no-untyped-def]
    # A pushed hardware-profile walk in closed loop, then a fresh stabilizer fed only the
    # plan and the recorded sensor records, no simulator: its joint targets are the same
    # to the bit, so nothing of the simulator's state reaches the controller but them.
    params = StabilizerParams(type="dcm")
    recording = _Recording(DcmStabilizer(params))
    push = Push(force=(0.0, 120.0, 0.0), start_s=_mid_single_support(walk4))
    simulate(walk4, stabilizer=recording, profile="hardware", push=push)
    replay = DcmStabilizer(params)
    replay.start(recording.reference)
    for k, record, expected in recording.ticks:
        ctrl = np.array(replay.ref.q[k], dtype=float)  # its own plan, held as the other's
        replay(k, record, ctrl)
        np.testing.assert_array_equal(ctrl, expected)
    assert len(recording.ticks) == len(recording.reference.t)
    # The controller's own models: the estimator's data is of the stabilizer's model.
    assert replay.estimator.model is replay.model


def test_hardware_profile_is_bit_identical_for_the_same_seed(walk4) -> None:  # type: ignore[no-untyped-def]
    def run(seed: int):  # type: ignore[no-untyped-def]
        stab = DcmStabilizer(StabilizerParams(type="dcm"))
        return simulate(walk4, stabilizer=stab, profile="hardware", seed=seed)

    a, b, c = run(3), run(3), run(4)
    assert a.meta["profile"] == "hardware" and a.meta["seed"] == 3
    np.testing.assert_array_equal(a.qpos, b.qpos)
    np.testing.assert_array_equal(a.control["dcm"], b.control["dcm"])
    n = min(len(a), len(c))
    assert not np.array_equal(a.qpos[:n], c.qpos[:n])


def test_hardware_profile_changes_the_simulated_robot_only() -> None:
    import mujoco

    from ezr.robots.model import load_model
    from ezr.sim.profile import HARDWARE, simulated_model

    nominal = load_model()
    mass = float(mujoco.mj_getTotalmass(nominal))
    sim = simulated_model(nominal, HARDWARE, np.random.default_rng(0))
    assert float(mujoco.mj_getTotalmass(nominal)) == mass  # the planning model is untouched
    ratio = sim.body_mass[1:] / nominal.body_mass[1:]
    assert np.all(np.abs(ratio - 1.0) <= 0.05 + 1e-12) and np.any(ratio != 1.0)
    np.testing.assert_allclose(sim.actuator_gainprm[:, 0], 0.25 * nominal.actuator_gainprm[:, 0])


def test_ankle_sensor_gives_the_floor_wrench_when_standing() -> None:
    import mujoco

    from ezr.robots.model import load_model

    m = load_model()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    for _ in range(500):
        mujoco.mj_step(m, d)
    weight = mujoco.mj_getTotalmass(m) * 9.81
    foot = m.body_subtreemass[m.body("left_foot").id] * 9.81
    fz = -d.sensor("left_ft_force").data[2] - d.sensor("right_ft_force").data[2]
    assert fz + 2 * foot == pytest.approx(weight, rel=1e-3)


def test_clamp_to_feet() -> None:
    centers = np.array([[0.0, 0.08], [0.0, -0.08]])
    half = np.array([0.1, 0.05])
    np.testing.assert_allclose(clamp_to_feet(np.array([0.3, 0.1]), centers, half, (0,)),
                               [0.1, 0.1])  # fmt: skip
    inside = np.array([0.05, 0.0])
    np.testing.assert_allclose(clamp_to_feet(inside, centers, half, (0, 1)), inside)
    np.testing.assert_allclose(clamp_to_feet(np.array([0.0, -0.5]), centers, half, (0, 1)),
                               [0.0, -0.13])  # fmt: skip


def test_stabilizer_and_profile_parameters_are_checked() -> None:
    from ezr.config_file import config_from_dict

    with pytest.raises(ConfigError, match="type"):
        config_from_dict({"stabilizer": {"type": "lqr"}})
    with pytest.raises(ConfigError, match="profile"):
        config_from_dict({"simulation": {"profile": "real"}})
    with pytest.raises(ConfigError, match="dcm_gain_per_s"):
        config_from_dict({"stabilizer": {"dcm_gain_per_s": -1.0}})
    with pytest.raises(ConfigError, match="unknown parameter"):
        config_from_dict({"stabilizer": {"gain": 1.0}})
    with pytest.raises(ConfigError, match="duration_s"):
        Push(force=(1.0, 0.0, 0.0), start_s=1.0, duration_s=0.0)


def test_cli_simulate_with_dcm(tmp_path: Path) -> None:
    from ezr.cli import main

    plan = tmp_path / "plan"
    assert main(["plan", "--steps", "2", "--iamr", "multibody", "--out", str(plan)]) == 0
    out = tmp_path / "sim"
    args = ["simulate", "--pattern", str(plan / "pattern.npz"), "--out", str(out), "--no-video"]
    rc = main([*args, "--stabilizer", "dcm", "--profile", "hardware", "--seed", "1"])
    assert rc == 0
    assert (out / "stabilizer.png").is_file()
    import json

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["stabilizer"] == "dcm" and metrics["profile"] == "hardware"


@settings(max_examples=60)
@given(
    st.floats(-0.4, 0.4), st.floats(-0.4, 0.4), st.floats(-0.2, 0.2), st.floats(0.05, 0.3),
    st.floats(-0.8, 0.8), st.floats(-0.8, 0.8),
)  # fmt: skip
def test_clamp_is_the_nearest_point_of_the_two_feet_hull(px, py, dx, width, yl, yr) -> None:
    # The soles turned about the vertical by yl and yr (a robot that spun on a corner).
    centers = np.array([[dx, width / 2], [-dx, -width / 2]])
    half = np.array([0.1, 0.05])
    yaw = np.array([yl, yr])
    point = np.array([px, py])
    q = clamp_to_feet(point, centers, half, (0, 1), yaw)
    np.testing.assert_allclose(clamp_to_feet(q, centers, half, (0, 1), yaw), q, atol=1e-12)
    # Brute force: every point of either sole and of the segments between them.
    s = np.linspace(-1, 1, 41)
    sole = np.array([(a * half[0], b * half[1]) for a in s for b in s])
    left, right = (centers[i] + sole @ _yaw(yaw[i])[:2, :2].T for i in range(2))
    t = np.linspace(0, 1, 41)[:, None, None]
    between = t * left[None] + (1 - t) * right[None]
    candidates = np.concatenate([left, right, between.reshape(-1, 2)])
    nearest = np.min(np.hypot(*(candidates - point).T))
    assert np.hypot(*(q - point)) <= nearest + 1e-12
    # One foot: the nearest point of its turned sole.
    one = clamp_to_feet(point, centers, half, (1,), yaw)
    assert np.hypot(*(one - point)) <= np.min(np.hypot(*(right - point).T)) + 1e-12
    assert np.min(np.hypot(*(right - one).T)) < 0.006  # on the sole (the grid's spacing)


def test_landing_clearance_is_shared_out_by_the_next_double_support() -> None:
    from ezr.control.dcm import CLEARANCE_FULL_DS_S, landing_clearance, phase_timing

    dt = 0.01
    short = round(0.5 * CLEARANCE_FULL_DS_S / dt)
    support = np.array([0] * 5 + [1] * 4 + [0] * short + [2] * 4 + [0] * 30)
    got = landing_clearance(phase_timing(support, dt), 0.002)
    np.testing.assert_allclose(got[5:9], 0.001)  # before the half-length double support
    np.testing.assert_allclose(got[9 + short : 13 + short], 0.002)  # before the long one


def test_dcm_share_is_the_stable_solution_of_the_ramped_zmp() -> None:
    from ezr.control.step_kernel import dcm_share as _dcm_share

    omega, length = 4.1, 0.2
    s = np.linspace(-1.0, 8.0, 900_001)  # time from the start of the ramp [s]
    ramp = np.clip(s / length, 0.0, 1.0)
    for t in (-0.4, -0.1, 0.0, 0.05, 0.15, 0.2, 0.5):
        ahead = s >= t
        integrand = omega * np.exp(-omega * (s[ahead] - t)) * ramp[ahead]
        expected = np.trapezoid(integrand, s[ahead])
        assert _dcm_share(omega, length, t) == pytest.approx(expected, abs=1e-6)
    assert _dcm_share(omega, 0.0, -0.3) == pytest.approx(np.exp(-omega * 0.3))


def test_phase_timing_table() -> None:
    from ezr.control.dcm import phase_timing

    support = np.array([0, 0, 1, 1, 1, 0, 2, 2, 0, 0, 0])
    table = phase_timing(support, 0.1)
    np.testing.assert_allclose(table[:, 0], [0, 0.1, 0, 0.1, 0.2, 0, 0, 0.1, 0, 0.1, 0.2])
    np.testing.assert_allclose(table[:, 1], [0.2, 0.2, 0.3, 0.3, 0.3, 0.1, 0.2, 0.2, 0.3, 0.3, 0.3])
    np.testing.assert_allclose(table[:, 2], [0, 0, 0.1, 0.1, 0.1, 0, 0.3, 0.3, 0, 0, 0])
    np.testing.assert_allclose(table[:, 3], [1, 1, 0, 0, 0, 1, 0, 0, 0.5, 0.5, 0.5])


def _pushed_step(
    support: np.ndarray,  # type: ignore[type-arg]
    ds_cap: float,
    shifted: bool = True,
    follow: float = 0.0,
    landed_left: tuple[float, float] | None = None,
    settled_left: tuple[float, float] | None = None,
    back: float = 0.0,
) -> tuple[np.ndarray, list]:  # type: ignore[type-arg]
    """The step adjustment on a synthetic walk: the DCM 30 mm to the left of the
    (shifted, or with ``shifted`` false the unshifted) plan from mid single support on
    the right foot (ticks 400-600) to touch-down, on it elsewhere. Returns the feet's
    offsets per tick and the shifted plan (DCM, ZMP, CoM, left and right feet).
    ``landed_left``: where the left sole is estimated from touch-down on (x, y) [m],
    with ``follow`` the share of its landing error the plan follows; ``settled_left``:
    where it is estimated from 0.1 s after touch-down on (it settles); ``back``: the
    share of the plan's shift each step gives back."""
    from ezr.control.dcm import phase_timing
    from ezr.control.step_kernel import T_FOOT, T_SIZE, T_SUPPORT, step_adjust

    dt, omega = 0.001, 4.1
    n = support.size
    timing = phase_timing(support, dt)
    zeros2, zeros3 = np.zeros((n, 2)), np.zeros((n, 3))
    left = np.tile([0.0, 0.08, 0.0], (n, 1))
    right = np.tile([0.0, -0.08, 0.0], (n, 1))
    soles = np.array([[0.0, 0.08, 0.0], [0.0, -0.08, 0.0]])
    gains = StepGains(omega, dt, 0.08, 0.02, 0.02, 0.5, 0.1, 0.005, float(ds_cap),
                      follow, back).group()  # fmt: skip
    state = np.zeros(T_SIZE)
    state[T_SUPPORT] = -1.0
    plan = PlanArrays(zeros2, zeros2, zeros3, left, right).table()
    table = plan.copy()
    feet = np.zeros((n, 2, 2))
    for k in range(n):
        dcm = table["dcm"][k - 1].copy() if k and shifted else np.zeros(2)
        dcm[1] += 0.03 if 400 <= k < 600 else 0.0
        if landed_left is not None and k >= 600:
            soles[0, :2] = landed_left
        if settled_left is not None and k >= 700:
            soles[0, :2] = settled_left
        step_adjust(k, int(support[k]), dcm, soles, plan, timing, np.array([0.095, 0.045]),
                    gains, state, table)  # fmt: skip
        feet[k] = state[T_FOOT : T_FOOT + 4].reshape(2, 2)
    return feet, [table[name] for name in PlanArrays._fields]


def test_step_adjustment_moves_the_foot_smoothly_and_keeps_the_plan_consistent() -> None:
    dt, omega = 0.001, 4.1
    support = np.array([0] * 200 + [2] * 400 + [0] * 200 + [1] * 400 + [0] * 300)
    feet, out = _pushed_step(support, 0.2)
    plan_dcm, plan_zmp, plan_com = out[0], out[1], out[2]
    landed = feet[600, 0, 1]
    assert 0.02 < landed <= 0.08  # the left foot lands further left, within the limit
    assert np.all(feet[:400] == 0.0) and np.all(feet[:800, 1] == 0.0)
    # The plan is shifted whole: the right foot's next step carries the same offset.
    np.testing.assert_array_equal(feet[1200:, 1], feet[1200:, 0])
    assert np.max(np.abs(np.diff(feet[:, 0, 1]))) < 0.002  # no jump in the foot command
    np.testing.assert_allclose(out[3][:, 1] - 0.08, feet[:, 0, 1])
    # Once landed the offset stays; the shifted ZMP, DCM and CoM references agree with
    # each other: ξ̇ = ω (ξ - p) and ċ = ω (ξ - c) on the offsets.
    assert np.all(feet[600:, 0, 1] == landed)
    xi, p, c = plan_dcm[:, 1], plan_zmp[:, 1], plan_com[:, 1]
    frozen = slice(505, 1499)  # after the landing spot is fixed
    np.testing.assert_allclose(np.gradient(xi, dt)[frozen][1:-1],
                               (omega * (xi - p))[frozen][1:-1], atol=2e-3)  # fmt: skip
    np.testing.assert_allclose(np.gradient(c, dt)[frozen], (omega * (xi - c))[frozen], atol=2e-3)
    assert p[1100] == pytest.approx(landed)  # the ZMP plan moved with the foot


def test_a_landed_foot_s_error_shifts_the_plan_by_the_share_it_follows() -> None:
    # The pushed step lands 1 cm ahead of and 5 mm inside its adjusted spot (as a soft
    # swing leg lands). Following it (1), the plan is shifted as if the step had been
    # adjusted there: the landed foot's offset is its landing error, and the ZMP goes
    # over to where it is. Following half, half of it; not following, the plan stays.
    support = np.array([0] * 200 + [2] * 400 + [0] * 200 + [1] * 400 + [0] * 300)
    adjusted = _pushed_step(support, 0.2)[0][600, 0]
    landed = (0.01, 0.08 + adjusted[1] - 0.005)
    error = np.array([0.01, adjusted[1] - 0.005])
    for follow in (0.0, 0.5, 1.0):
        feet, out = _pushed_step(support, 0.2, follow=follow, landed_left=landed)
        expected = adjusted + follow * (error - adjusted)
        np.testing.assert_allclose(feet[600, 0], expected, atol=1e-12)
        np.testing.assert_allclose(out[1][800], expected, atol=1e-12)  # the ZMP is on it
    unfollowed = _pushed_step(support, 0.2, follow=0.0, landed_left=landed)[0]
    np.testing.assert_array_equal(unfollowed, _pushed_step(support, 0.2)[0])


def test_the_plan_follows_a_landed_foot_again_where_it_takes_the_support() -> None:
    # A soft swing leg's foot touches down short of its spot and settles on over the
    # double support (the G1 at its vendor's gains: 1.1 mm short, 1.2 mm on within
    # 0.1 s). The plan follows where it touched down, then where it is when it becomes
    # the support foot, each the same share of the way from the spot it was aimed at:
    # the single support's ZMP is on the settled foot.
    support = np.array([0] * 200 + [2] * 400 + [0] * 200 + [1] * 400 + [0] * 300)
    adjusted = _pushed_step(support, 0.2)[0][600, 0]
    landed = (0.01, 0.08 + adjusted[1] - 0.005)
    settled = (0.012, 0.08 + adjusted[1] - 0.004)
    for follow in (0.5, 1.0):
        feet, out = _pushed_step(support, 0.2, follow=follow, landed_left=landed,
                                 settled_left=settled)  # fmt: skip
        at_touch_down = adjusted + follow * (np.array([0.01, adjusted[1] - 0.005]) - adjusted)
        np.testing.assert_allclose(feet[600, 0], at_touch_down, atol=1e-12)
        error = np.array([0.012, adjusted[1] - 0.004])
        expected = adjusted + follow * (error - adjusted)
        np.testing.assert_allclose(feet[800, 0], expected, atol=1e-12)
        np.testing.assert_allclose(out[1][900], expected, atol=1e-12)  # the ZMP is on it
    unfollowed = _pushed_step(support, 0.2, landed_left=landed, settled_left=settled)[0]
    np.testing.assert_array_equal(unfollowed, _pushed_step(support, 0.2)[0])


def test_each_step_gives_back_its_share_of_the_plan_s_shift() -> None:
    # The pushed step lands its adjusted spot; the next step (the right foot's, ticks
    # 800-1200, no DCM error left) aims ``back`` of that shift closer to its planned
    # spot, and the plan's ZMP goes over to it.
    support = np.array([0] * 200 + [2] * 400 + [0] * 200 + [1] * 400 + [0] * 300)
    shifted = _pushed_step(support, 0.2)[0]
    assert shifted[600, 0, 1] > 0.02 and np.all(shifted[1200:, 1] == shifted[600, 0])
    for back in (0.25, 1.0):
        feet, out = _pushed_step(support, 0.2, back=back)
        np.testing.assert_array_equal(feet[:800], shifted[:800])  # the pushed step alike
        aimed = np.broadcast_to((1.0 - back) * feet[600, 0], feet[1200:, 1].shape)
        np.testing.assert_allclose(feet[1200:, 1], aimed, atol=1e-12)
        # The last double support ramps the ZMP half-way over to the right foot's offset
        # (its last tick 299/300 of that).
        ramp = 0.5 * 299 / 300
        np.testing.assert_allclose(out[1][-1], (1.0 - ramp * back) * feet[600, 0], atol=1e-12)
        assert np.max(np.abs(np.diff(feet[:, 1, 1]))) < 0.002  # no jump in the foot command


def test_the_last_step_counts_its_share_over_a_walking_double_support() -> None:
    # A DCM error of 30 mm before the walk's last, 1.5 s double support: the DCM takes
    # a sixth of a step by touch-down over its slow ramp (over a 0.2 s one: 0.68), so the
    # step counted over it alone saturates (8 cm); counted over the walking double
    # support's 0.2 s it is the step a walking double support gets. The last double
    # support has the time to leave the rest to the ankles.
    walking = np.array([0] * 200 + [2] * 400 + [0] * 200 + [1] * 400 + [0] * 300)
    last = np.array([0] * 200 + [2] * 400 + [0] * 1500)
    step = _pushed_step(walking, 0.2, shifted=False)[0][600, 0, 1]
    assert 0.02 < step < 0.05
    assert _pushed_step(last, 0.2, shifted=False)[0][600, 0, 1] == pytest.approx(step, abs=1e-12)
    assert _pushed_step(last, np.inf, shifted=False)[0][600, 0, 1] == pytest.approx(0.08)


@pytest.fixture(scope="module")
def walk4_dynamics(walk4):  # type: ignore[no-untyped-def]
    from ezr.control.feedforward import inverse_dynamics
    from ezr.robots.model import load_model
    from ezr.sim.loop import control_reference

    ref = control_reference(walk4)
    model = load_model(scene=False)
    return ref, model, inverse_dynamics(model, ref, {"left": "left_sole", "right": "right_sole"})


def test_inverse_dynamics_wrenches_obey_newton_and_put_the_cop_on_the_plan(walk4_dynamics) -> None:  # type: ignore[no-untyped-def]
    ref, model, dyn = walk4_dynamics
    mass = float(model.body_subtreemass[1])
    force = dyn.wrench[:, 0, :3] + dyn.wrench[:, 1, :3]
    acc = np.gradient(np.gradient(ref.com, 0.001, axis=0), 0.001, axis=0)
    inner = slice(5, -5)  # central differences at the ends are one-sided
    # Newton on the whole robot: the floor force is m (c̈ - g), from the plan's own CoM.
    np.testing.assert_allclose(force[inner, 2], mass * (ref.gravity + acc[inner, 2]), atol=0.2)
    np.testing.assert_allclose(force[inner, :2], mass * acc[inner, :2], atol=0.2)
    # The wrenches' centre of pressure on the floor is the planned (multibody) ZMP.
    soles = np.stack([ref.foot_left, ref.foot_right], axis=1)
    moment = np.sum(dyn.wrench[:, :, 3:] + np.cross(soles, dyn.wrench[:, :, :3]), axis=1)
    cop = np.stack([-moment[:, 1], moment[:, 0]], axis=1) / force[:, 2:3]
    error = np.linalg.norm(cop - ref.zmp, axis=1)[inner]
    assert np.sqrt(np.mean(error**2)) < 2e-4 and error.max() < 2e-3
    # In single support the swing foot carries nothing.
    swing_left = ref.support == 2
    assert np.max(np.abs(dyn.wrench[swing_left, 0])) < 1e-9


def test_inverse_dynamics_takes_the_plans_velocities(walk4_dynamics) -> None:  # type: ignore[no-untyped-def]
    # The feed-forward's joint velocities are the plan's own (its finite differences),
    # none read back from a simulation; the same plan gives the same torques.
    from ezr.control.feedforward import inverse_dynamics

    ref, model, dyn = walk4_dynamics
    np.testing.assert_array_equal(dyn.qvel, np.gradient(ref.q, float(ref.t[1] - ref.t[0]), axis=0))
    again = inverse_dynamics(model, ref, {"left": "left_sole", "right": "right_sole"})
    np.testing.assert_array_equal(again.torque, dyn.torque)


def test_servo_offsets_are_the_servo_lag_of_the_torques(walk4_dynamics) -> None:  # type: ignore[no-untyped-def]
    from ezr.control.feedforward import servo_offsets

    ref, _, dyn = walk4_dynamics
    offsets = servo_offsets(dyn, ref)
    driven = ref.servo_kp > 0
    expected = (dyn.torque + ref.servo_kv * dyn.qvel)[:, driven] / ref.servo_kp[driven]
    np.testing.assert_allclose(offsets[:, driven], expected)
    assert np.all(offsets[:, ~driven] == 0.0)
    knee = list(ref.joint_names).index("left_knee")
    assert 1e-4 < np.max(np.abs(offsets[:, knee])) < 0.01  # 60 N·m on 60000 N·m/rad


def test_feedforward_keeps_the_soft_servos_swing_foot_off_the_floor(walk4) -> None:  # type: ignore[no-untyped-def]
    # The hardware profile's soft servos sag under the swing leg's weight; the planned
    # torques as servo offsets lift it clear: at least halve the time it drags.
    runs = {
        ff: simulate(walk4, profile="hardware",
                     stabilizer=DcmStabilizer(StabilizerParams(type="dcm", feedforward=ff)))
        for ff in (False, True)
    }  # fmt: skip
    without, with_ff = (runs[ff].metrics() for ff in (False, True))
    assert not with_ff["fell"]
    assert with_ff["swing_contact_ratio"] < 0.5 * without["swing_contact_ratio"]
    assert runs[True].meta["stabilizer_gains"]["feedforward"] is True


def test_double_support_damping_scale_softens_foot_damping_only_in_double_support() -> None:
    from ezr.control.feedback_kernel import foot_damping

    def ankle_rate(support: int, scale: float) -> np.ndarray:
        ankle = np.zeros((2, 2))
        ctrl = np.zeros(4)
        foot_damping(0, support, np.array([True, True]), np.array([200.0, 200.0]),
                     np.array([[0.01, 0.09], [0.02, -0.07]]),  # CoPs off the sole centers
                     np.array([[0.0, 0.08, 0.0], [0.0, -0.08, 0.0]]), np.zeros(2),
                     np.tile(np.eye(2), (2, 1, 1)), np.zeros((2, 2)), np.zeros(2),
                     np.zeros((1, 2)), np.array([0.095, 0.045]),
                     DampingGains(150.0, 0.2, 0.1, 0.001, scale, 15.0).group(),
                     ankle, np.arange(4), ctrl, np.zeros((2, 2)))  # fmt: skip
        return ankle

    np.testing.assert_allclose(ankle_rate(0, 4.0), ankle_rate(0, 1.0) / 4.0)
    assert np.abs(ankle_rate(0, 1.0)).max() > 0.0
    np.testing.assert_array_equal(ankle_rate(1, 4.0), ankle_rate(1, 1.0))
    with pytest.raises(ConfigError, match="double_support_damping_scale"):
        StabilizerParams(double_support_damping_scale=0.0)


def test_double_support_cops_that_sum_to_the_corrected_zmp_leave_the_ankles_still() -> None:
    from ezr.control.feedback_kernel import foot_damping

    # The plan's ZMP 3 cm ahead of the sole centers (a ZMP offset in the gait), the
    # corrected ZMP 1 cm beyond it; the left foot carries 60 %. Each foot's CoP at its
    # sole center plus the corrected ZMP's offset from the loads' point between the
    # centers: the CoPs sum to the corrected ZMP and foot damping has nothing to do.
    soles = np.array([[0.0, 0.08, 0.0], [0.0, -0.08, 0.0]])
    load = np.array([240.0, 160.0])
    desired = np.array([0.04, 0.005])
    between = (load[:, None] * soles[:, :2]).sum(axis=0) / load.sum()
    cops = soles[:, :2] + (desired - between)
    np.testing.assert_allclose((load[:, None] * cops).sum(axis=0) / load.sum(), desired)

    def rate(foot_cop: np.ndarray) -> np.ndarray:
        ankle = np.zeros((2, 2))
        foot_damping(0, 0, np.array([True, True]), load, foot_cop, soles, np.zeros(2),
                     np.tile(np.eye(2), (2, 1, 1)), np.zeros((2, 2)), desired,
                     np.array([[0.03, 0.0]]), np.array([0.095, 0.045]),
                     DampingGains(150.0, 0.2, 0.1, 0.001, 1.0, 15.0).group(),
                     ankle, np.arange(4), np.zeros(4), np.zeros((2, 2)))  # fmt: skip
        return ankle

    np.testing.assert_allclose(rate(cops), 0.0, atol=1e-15)
    # CoPs on the sole centers (what the plan's ZMP offset was ignored into before):
    # both ankles pitch to bring them forward, x toward +y rotation.
    moved = rate(soles[:, :2].copy())
    assert np.all(moved[:, 1] > 0.0)


def test_a_foot_in_the_air_is_turned_level_and_a_support_foot_is_not() -> None:
    from ezr.control.feedback_kernel import foot_damping

    # The sole's tilt as the estimator reads it: a sole rolled 0.05 rad about world x.
    roll = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(0.05), -np.sin(0.05)],
                     [0.0, np.sin(0.05), np.cos(0.05)]])  # fmt: skip
    xmat = np.tile(np.eye(3).ravel(), (4, 1))
    xmat[1] = roll.ravel()
    out = new_group(ESTIMATE_DTYPE, contact=True)
    estimate(np.zeros((4, 3)), xmat, np.zeros((3, 3)), np.zeros((4, 3)), xmat,
             new_group(SENSORS_DTYPE), _estimator_model(), new_group(STATE_DTYPE, was=True),
             out)  # fmt: skip
    tilt = out["sole_tilt"][0]
    np.testing.assert_allclose(tilt, [[0.0, 0.0], [0.05, 0.0]], atol=1e-12)

    def tick(gain: float, ankle: np.ndarray) -> np.ndarray:
        ctrl = np.zeros(4)
        # Left support, on the floor at its sole center; the right foot swings, tilted.
        foot_damping(0, 1, np.array([True, False]), np.array([400.0, 0.0]),
                     np.array([[0.0, 0.08], [np.nan, np.nan]]),
                     np.array([[0.0, 0.08, 0.0], [0.1, -0.08, 0.05]]), np.zeros(2),
                     np.tile(np.eye(2), (2, 1, 1)), tilt + np.array([[0.03, 0.0], [0.0, 0.0]]),
                     np.array([0.0, 0.08]), np.array([[0.0, 0.08]]), np.array([0.095, 0.045]),
                     DampingGains(150.0, 0.2, 0.1, 0.001, 1.0, gain).group(), ankle,
                     np.arange(4), ctrl, np.zeros((2, 2)))  # fmt: skip
        return ctrl

    ankle = np.zeros((2, 2))
    for _ in range(100):  # 0.1 s at 15 /s: the offset goes against the tilt
        ctrl = tick(15.0, ankle)
    np.testing.assert_allclose(ankle[1], [-15.0 * 0.05 * 0.1, 0.0])
    np.testing.assert_allclose(ctrl[2:], ankle[1])  # identity axes: joint = world offset
    np.testing.assert_allclose(ankle[0], 0.0)  # the support foot's CoP is where it should be
    held = np.array([[0.0, 0.0], [0.02, 0.0]])
    tick(0.0, held)  # without levelling the offset decays, as before
    np.testing.assert_allclose(held[1], [0.02 * (1.0 - 0.001 / 0.2), 0.0])


def test_the_landed_foot_is_let_down_no_faster_than_the_landing_speed() -> None:
    from ezr.control.feedback_kernel import S_SWING_DZ, S_SWING_FOOT, feedback

    def let_down(dz: float, speed: float) -> float:
        """The swing-height offset after one double-support tick that starts at ``dz``."""
        state = np.zeros(9)
        state[S_SWING_DZ], state[S_SWING_FOOT] = dz, 0.0
        feet = np.array([[0.0, 0.08, 0.0]])
        gains = FeedbackGains(2.0, 0.0, 0.01, 0.0, 0.5, 0.01, 50.0, 0.001, 4.2, 0.02, speed)
        plan = PlanArrays(np.zeros((1, 2)), np.zeros((1, 2)), np.array([[0.0, 0.0, 0.55]]), feet,
                          -feet).table()  # fmt: skip
        feedback(0, 0, np.zeros(2), np.zeros(3), np.array([[0.0, 0.08, 0.0], [0.0, -0.08, 0.0]]),
                 np.zeros(2), np.array([200.0, 200.0]), plan, np.array([0.095, 0.045]),
                 gains.group(), np.zeros(1), state, np.zeros(2), np.zeros(3),
                 np.zeros((2, 3)))  # fmt: skip
        return float(state[S_SWING_DZ])

    # The 2 mm landing clearance comes down as before (20 ms time constant, 0.1 m/s at
    # first); the 1 cm held up against a push's roll at 0.1 m/s, not 0.5 m/s.
    assert let_down(0.002, 0.1) == pytest.approx(0.002 * (1.0 - 0.001 / 0.02))
    assert let_down(0.002, 0.1) == let_down(0.002, 1e9)
    assert let_down(0.01, 0.1) == pytest.approx(0.01 - 0.1 * 0.001)
    assert let_down(-0.01, 0.1) == pytest.approx(-0.01 + 0.1 * 0.001)
    assert let_down(0.01, 1e9) == pytest.approx(0.01 * (1.0 - 0.001 / 0.02))
    with pytest.raises(ConfigError, match=r"landing_speed_mps=0\.0 is out of range"):
        StabilizerParams(landing_speed_mps=0.0)


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"feedforward": 1}, "feedforward=1 must be true or false"),
        ({"swing_level_gain_per_s": -1.0}, "swing_level_gain_per_s=-1.0 is out of range"),
        ({"external_force_s": -0.01}, "external_force_s=-0.01 is out of range"),
        ({"step_max_m": -0.01}, "step_max_m=-0.01 is out of range"),
        ({"step_inward_m": 0.5}, "step_inward_m=0.5 is out of range"),
        ({"step_ankle_share": 1.5}, "step_ankle_share=1.5 is out of range"),
        ({"step_filter_s": 0.0}, "step_filter_s=0.0 is out of range"),
    ],
)
def test_bad_footstep_and_feedforward_settings_are_refused(values, match) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError, match=match):
        StabilizerParams(**values)
