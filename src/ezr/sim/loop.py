"""The closed loop: servo targets at the control period, physics, and the raw records.

:func:`ezr.sim.simulate.simulate` drives it (its docstring gives the frames and
conventions of every measurement); :func:`ezr.sim.measure.measurements` turns the raw
records into a :class:`~ezr.sim.result.SimulationResult`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ezr.control.records import Reference, SensorRecord
from ezr.errors import ConfigError, SimulationError
from ezr.pattern import SUPPORT_DOUBLE, Pattern
from ezr.sim.elastic import GearTrain
from ezr.sim.profile import IDEAL, Profile, simulated_model
from ezr.sim.sensing import SensorReader
from ezr.sim.stability import check_servo_stability

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "CONTROL_DT_S",
    "FALL_COM_HEIGHT_RATIO",
    "FALL_TILT_RAD",
    "TAIL_S",
    "ProgressCallback",
    "Push",
    "Replanning",
    "Stabilizer",
    "control_reference",
]

#: Control period: the servo targets are updated this often [s].
CONTROL_DT_S = 0.001
#: Standing time simulated after the end of the pattern [s].
TAIL_S = 0.5
#: Fall: the torso's z axis tilts more than this from the vertical [rad] (30°).
FALL_TILT_RAD = math.radians(30.0)
#: Fall: the CoM height drops below this share of the reference CoM height.
FALL_COM_HEIGHT_RATIO = 0.6

ProgressCallback = Callable[[float, float], None]


class Stabilizer(Protocol):
    """A feedback controller that rewrites the servo targets from the robot's sensors.

    None is part of the paper. It sees the plan once (:meth:`start`) and then only a
    :class:`~ezr.control.records.SensorRecord` per tick, never the simulator's state.

    Attributes:
        name: a short name, written into every output of a run that uses it.
        gains: its parameters by name (with units in the name), written with it.
    """

    name: str
    gains: dict[str, float | bool]

    def start(self, reference: Reference) -> None:
        """Take the plan at the control ticks and reset the controller's state."""

    def __call__(self, k: int, record: SensorRecord, ctrl: NDArray[np.float64]) -> None:
        """Modify the tick's joint targets in place.

        ``ctrl`` is the (nj,) joint targets of tick ``k`` [rad], in the pattern's joint
        order.
        """

    def log(self, n: int | None = None) -> dict[str, NDArray[np.float64]]:
        """Internal signals of the first ``n`` ticks, by name (saved with the run)."""


class Replanning(Protocol):
    """Replans the walk online (:class:`ezr.control.replan.Replanner`).

    It is given the stabilizer once (:meth:`attach`), and called at every tick before
    the stabilizer; at a touch-down it rewrites the reference's arrays from that tick on
    from the stabilizer's estimate, never from the simulator's state.
    """

    def attach(self, stabilizer: Any) -> None:
        """Replan through this stabilizer, already started on the reference."""

    def __call__(self, k: int) -> None:
        """Tick ``k``: replan if it is a touch-down."""


@dataclass(frozen=True)
class Push:
    """An external force on a body for a while (a push).

    Attributes:
        force: (3,) force, world axes [N], applied at the body's CoM.
        start_s: when it begins [s].
        duration_s: how long it lasts [s].
        body: the body pushed.
    """

    force: tuple[float, float, float]
    start_s: float
    duration_s: float = 0.1
    body: str = "torso"

    def __post_init__(self) -> None:
        values = [*self.force, self.start_s, self.duration_s]
        if len(self.force) != 3 or not all(math.isfinite(float(v)) for v in values):
            raise ConfigError(f"push={self!r}: force must be 3 finite numbers, times finite")
        if self.duration_s <= 0.0:
            raise ConfigError(f"push duration_s={self.duration_s} must be > 0")

    def to_dict(self) -> dict[str, Any]:
        """The push as plain data (for the run's meta)."""
        return {"force_n": list(self.force), "start_s": self.start_s,
                "duration_s": self.duration_s, "body": self.body}  # fmt: skip


def control_reference(
    pattern: Pattern, model: mujoco.MjModel | None = None, profile: Profile = IDEAL
) -> Reference:
    """The plan at the control ticks as a stabilizer receives it (its ``start``).

    Args:
        pattern: a pattern with joint angles.
        model: the MuJoCo scene (the pattern's robot's when omitted).
        profile: the simulated robot's profile (its servo gains).
    """
    return _ClosedLoop(pattern, model, None, profile).reference


def _resample(t: NDArray[np.float64], t_pattern: NDArray[np.float64], values: Any) -> Any:
    """The pattern's (N, c) ``values`` linearly interpolated at the times ``t``: (len(t), c)."""
    values = np.asarray(values, dtype=float)
    return np.column_stack([np.interp(t, t_pattern, values[:, j]) for j in range(values.shape[1])])


def _check_pattern(pattern: Pattern) -> None:
    """Raise unless the pattern has its joint motion and pelvis pose, and is valid."""
    if pattern.q is None or pattern.joint_names is None or pattern.base_pos is None:
        raise SimulationError(
            "the pattern has no joint angles (q): run `ezr plan` (or "
            "ezr.pipeline.plan_pattern) to add them by inverse kinematics first"
        )
    if pattern.base_quat is None:
        raise SimulationError("the pattern has joint angles but no pelvis orientation")
    pattern.validate()  # finite joint targets, shapes, monotonic time: or PatternError


def _substeps(timestep: float) -> int:
    """The physics steps per control period; raise unless they divide it."""
    if timestep > CONTROL_DT_S + 1e-12:
        raise SimulationError(
            f"model timestep={timestep} s is too long: the physics step must be <= {CONTROL_DT_S} s"
        )
    substeps = round(CONTROL_DT_S / timestep)
    if abs(substeps * timestep - CONTROL_DT_S) > 1e-9:
        raise SimulationError(
            f"model timestep={timestep} s does not divide the control period {CONTROL_DT_S} s"
        )
    return substeps


class _ClosedLoop:
    """The model, its data and the pattern's servo targets at the control period."""

    def __init__(
        self,
        pattern: Pattern,
        model: mujoco.MjModel | None,
        stabilizer: Stabilizer | None,
        profile: Profile = IDEAL,
        seed: int = 0,
        push: Push | None = None,
        replanner: Replanning | None = None,
    ) -> None:
        from ezr.robots.model import load_model

        _check_pattern(pattern)
        if model is None:
            model = load_model(scene=True, robot=pattern.robot)
        self.profile = profile
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.model = simulated_model(model, profile, self.rng)  # the robot as built
        self.gears = GearTrain(self.model, profile, CONTROL_DT_S)  # backlash, elasticity
        self.substeps = _substeps(float(self.model.opt.timestep))
        self.stabilizer = stabilizer
        self.pattern = pattern
        self._columns(pattern)
        self._servo_targets(pattern)
        self.push = push
        self.push_body = -1
        if push is not None:
            try:
                self.push_body = self.model.body(push.body).id
            except KeyError:
                raise ConfigError(f"push body={push.body!r} is not a body of the model") from None
        self._initial_state(pattern)
        check_servo_stability(self.model, self.data.qpos)
        self.reader: SensorReader | None = None
        self.reference = self._reference(pattern)
        if stabilizer is not None:
            self.reader = SensorReader(self.model, profile, self.rng)
            stabilizer.start(self.reference)
        self.replanner = replanner
        if replanner is not None:
            if stabilizer is None:
                raise ConfigError("replanning online needs a stabilizer: its estimator's state")
            replanner.attach(stabilizer)
        self._scene_ids()
        self.cos_tilt = math.cos(FALL_TILT_RAD)
        self._force = np.zeros(6)
        self.k = 0

    def _columns(self, pattern: Pattern) -> None:
        """The pattern's joints' qpos addresses and each actuator's pattern column."""
        import mujoco

        m = self.model
        names = [str(n) for n in np.asarray(pattern.joint_names)]
        try:
            self.qpos_adr = np.array([m.jnt_qposadr[m.joint(n).id] for n in names])
        except KeyError as exc:
            raise SimulationError(f"pattern joint {exc} is not a joint of the model") from None
        column = {n: i for i, n in enumerate(names)}
        act_cols = []
        for a in range(m.nu):
            joint = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.actuator_trnid[a, 0]))
            if joint not in column:
                raise SimulationError(
                    f"actuator {a} drives joint {joint!r}, absent from the pattern"
                )
            act_cols.append(column[joint])
        self.act_cols = np.asarray(act_cols)
        self.joint_names = tuple(names)

    def _servo_targets(self, pattern: Pattern) -> None:
        """The servo targets and references at the control times: the walk, then standing."""
        t_pat = np.asarray(pattern.t, dtype=float)
        self.t_walk_end = float(t_pat[-1])
        n_ctrl = round((self.t_walk_end - t_pat[0] + TAIL_S) / CONTROL_DT_S) + 1
        self.t = t_pat[0] + CONTROL_DT_S * np.arange(n_ctrl)
        tc = np.minimum(self.t, self.t_walk_end)
        self.q_ctrl = _resample(tc, t_pat, np.asarray(pattern.q, dtype=float))
        self.com_ref = _resample(tc, t_pat, pattern.com_pos)
        self.zmp_ref = _resample(tc, t_pat, pattern.zmp_ref[:, :2])
        self.foot_left_ref = _resample(tc, t_pat, pattern.foot_left)
        self.foot_right_ref = _resample(tc, t_pat, pattern.foot_right)
        self._base_quat_ref = _resample(tc, t_pat, pattern.base_quat)
        self._base_pos_ref = _resample(tc, t_pat, pattern.base_pos)
        self.yaw_ref = None if pattern.yaw is None else _resample(tc, t_pat, pattern.yaw)
        self.pitch_ref = None if pattern.pitch is None else _resample(tc, t_pat, pattern.pitch)
        idx = np.clip(np.searchsorted(t_pat, self.t - 1e-9), 0, len(t_pat) - 1)
        support = np.asarray(pattern.support, dtype=np.int64)[idx]
        support[self.t > self.t_walk_end + 1e-9] = SUPPORT_DOUBLE
        self.support = support

    def _initial_state(self, pattern: Pattern) -> None:
        """The data at the pattern's first sample, from the model's ``stand`` keyframe."""
        import mujoco

        m = self.model
        assert pattern.base_pos is not None and pattern.base_quat is not None  # checked
        self.data = mujoco.MjData(m)
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand")
        if key < 0:
            raise SimulationError("the model has no 'stand' keyframe")
        mujoco.mj_resetDataKeyframe(m, self.data, key)
        self.data.qpos[0:3] = pattern.base_pos[0]
        self.data.qpos[3:7] = pattern.base_quat[0]
        self.data.qpos[self.qpos_adr] = np.asarray(pattern.q, dtype=float)[0]
        self.data.qvel[:] = 0.0
        self.data.time = float(self.t[0])
        self.data.ctrl[:] = self.q_ctrl[0, self.act_cols]
        self.gears.reset(self.data.ctrl)
        mujoco.mj_forward(m, self.data)

    def _reference(self, pattern: Pattern) -> Reference:
        """The plan at the control ticks, with the servo gains the robot runs."""
        m = self.model
        n = len(self.joint_names)
        # The servo gains the robot runs, by pattern column (0 for a joint without one).
        servo_kp = np.zeros(n)
        servo_kv = np.zeros(n)
        servo_kp[self.act_cols] = self.gears.servo_kp(m)
        servo_kv[self.act_cols] = -m.actuator_biasprm[:, 2]
        quat = self._base_quat_ref
        return Reference(
            t=self.t.copy(),
            joint_names=self.joint_names,
            q=self.q_ctrl,
            com=self.com_ref,
            com_vel=np.gradient(self.com_ref, CONTROL_DT_S, axis=0),
            zmp=self.zmp_ref,
            foot_left=self.foot_left_ref,
            foot_right=self.foot_right_ref,
            support=self.support,
            gravity=float(-m.opt.gravity[2]),
            base_pos=self._base_pos_ref,
            base_quat=quat / np.linalg.norm(quat, axis=1, keepdims=True),
            servo_kp=servo_kp,
            servo_kv=servo_kv,
            yaw=self.yaw_ref,
            pitch=self.pitch_ref,
        )

    def _scene_ids(self) -> None:
        """The ids of the floor, the feet's boxes, the soles, the torso and the pelvis."""
        m = self.model
        try:
            self.floor = m.geom("floor").id
            self.foot_geoms = (
                m.geom("left_foot_collision").id,
                m.geom("right_foot_collision").id,
            )
            self.foot_bodies = tuple(int(m.geom_bodyid[g]) for g in self.foot_geoms)
            self.sole_sites = (m.site("left_sole").id, m.site("right_sole").id)
            self.torso_site = m.site("torso").id
            self.pelvis = m.body("pelvis").id
        except KeyError as exc:
            raise SimulationError(
                f"the model lacks {exc}: expected the MARI-3 scene (ezr.robots.model.load_model())"
            ) from None

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def step(self) -> None:
        """Apply the servo targets of control step ``k`` and step the physics.

        Only the first physics substep is taken: afterwards the data's derived
        quantities (kinematics, contacts, contact forces) are still those of the state
        at time ``t[k]``, which :func:`simulate` records before :meth:`finish_step`
        takes the remaining substeps.
        """
        import mujoco

        k, d = self.k, self.data
        if self.replanner is not None:
            self.replanner(k)
        if self.stabilizer is not None and self.reader is not None:
            ctrl = self.q_ctrl[k].copy()
            self.stabilizer(k, self.reader.read(d, float(self.t[k])), ctrl)
            d.ctrl[:] = ctrl[self.act_cols]
        else:
            d.ctrl[:] = self.q_ctrl[k, self.act_cols]
        d.ctrl[:] = self.gears(d.ctrl, d)
        if self.push is not None:
            t = float(self.t[k])
            on = self.push.start_s <= t < self.push.start_s + self.push.duration_s
            d.xfrc_applied[self.push_body, 0:3] = self.push.force if on else 0.0
        mujoco.mj_step(self.model, d)

    def finish_step(self) -> None:
        """The remaining substeps of the control period."""
        import mujoco

        for _ in range(self.substeps - 1):
            self.data.ctrl[:] = self.gears.substep(self.data)
            mujoco.mj_step(self.model, self.data)
        self.k += 1

    def contact_cop(self) -> tuple[float, float, float, float, float, float, float, float, float]:
        """Normal force and force-weighted x, y sums: left, right, whole robot [N, N·m]."""
        import mujoco

        d = self.data
        left, right = self.foot_bodies  # a foot's contacts are those of its sole's body
        fl = xl = yl = fr = xr = yr = fa = xa = ya = 0.0
        force = self._force
        for i in range(d.ncon):
            con = d.contact[i]
            g1, g2 = int(con.geom1), int(con.geom2)
            if self.floor not in (g1, g2):
                continue
            mujoco.mj_contactForce(self.model, d, i, force)
            fn = float(force[0])
            px, py = float(con.pos[0]), float(con.pos[1])
            fa += fn
            xa += fn * px
            ya += fn * py
            other = int(self.model.geom_bodyid[g2 if g1 == self.floor else g1])
            if other == left:
                fl += fn
                xl += fn * px
                yl += fn * py
            elif other == right:
                fr += fn
                xr += fn * px
                yr += fn * py
        return fl, xl, yl, fr, xr, yr, fa, xa, ya
