"""Can the robot do this plan? Joint ranges, speeds, torques and the ankles' ZMP room.

A feasibility report (:func:`feasibility`) reads a planned joint motion against the
robot's model before anything is simulated:

* **joint ranges**: each limited joint the walk moves, its closest approach to its
  range [rad];
* **joint speeds**: each joint's fastest planned speed, against its URDF's velocity
  limit for a robot built from one (MuJoCo keeps none; an MJCF model such as MARI-3's has
  none, and the report says so);
* **joint torques**: the torques the planned motion needs, by the inverse dynamics of
  the plan (:func:`ezr.control.feedforward.inverse_dynamics`: the floor's wrench shared
  between the soles where the planned ZMP lies), against each actuator's force limit;
* **the ankles' ZMP room**: in single support the support ankle's pitch and roll torque
  limits hold the centre of pressure at most ``τ_max / F_z`` from the ankle; the plan's
  ZMP reference must lie within that and within the sole;
* **the knees' bend**: each knee's straightest planned flexion against
  :data:`ezr.robots.ik_protocol.MIN_KNEE_RAD`, the least bend the CoM-based IK accepts: the
  straight knee, the leg's singular posture. The margin is how far a walk is from its legs'
  reach (a negative one: a hyperextended knee).

Every finding names the joint, the time and the margin; :attr:`Report.problems` are the
ones past a limit. The sim's own counterpart is the ``torque_saturated_ratio`` metric.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.pattern import SUPPORT_LEFT, Pattern

if TYPE_CHECKING:
    import mujoco

__all__ = ["Finding", "Report", "feasibility"]

_FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Finding:
    """One check of one joint (or foot).

    Attributes:
        kind: ``range``, ``speed``, ``torque``, ``zmp_room`` or ``knee``.
        name: the joint (or ``left``/``right`` sole for the ZMP room).
        t: when the margin is smallest [s].
        value: the planned value there [rad, rad/s, N·m, m].
        limit: the limit it is measured against [same unit], None without one.
        margin: ``limit − |value|`` (for a range, the distance to its nearer end) [unit].
    """

    kind: str
    name: str
    t: float
    value: float
    limit: float | None
    margin: float | None

    @property
    def violated(self) -> bool:
        """Past its limit."""
        return self.margin is not None and self.margin < 0.0

    def line(self) -> str:
        """A one-line description, with units."""
        unit = {"range": "rad", "speed": "rad/s", "torque": "N·m", "zmp_room": "m",
                "knee": "rad"}[self.kind]  # fmt: skip
        limit = "no limit in the model" if self.limit is None else f"limit {self.limit:.4g}"
        margin = "" if self.margin is None else f", margin {self.margin:+.4g} {unit}"
        return (f"{self.kind} {self.name}: {self.value:+.4g} {unit} at t={self.t:.3f} s, "
                f"{limit}{margin}")  # fmt: skip


@dataclass(frozen=True)
class Report:
    """A plan's feasibility on its robot.

    Attributes:
        robot: the robot's name.
        findings: every check, the tightest per joint and kind.
    """

    robot: str
    findings: list[Finding] = field(default_factory=list)

    @property
    def problems(self) -> list[Finding]:
        """The findings past their limit."""
        return [f for f in self.findings if f.violated]

    def tightest(self, kind: str) -> Finding | None:
        """The finding of ``kind`` with the smallest margin against its limit's size.

        For ranges the margin itself [rad]; for torques and the ZMP room the margin over
        the limit. None if no finding of ``kind`` has a limit.
        """
        limited = [f for f in self.findings if f.kind == kind and f.margin is not None]
        if not limited:
            return None

        def share(f: Finding) -> float:
            if f.kind in ("range", "knee") or not f.limit:  # a range: its margin in rad
                return f.margin or 0.0
            return (f.margin or 0.0) / abs(f.limit)

        return min(limited, key=share)

    def summary(self) -> str:
        """What a user reads: the problems, or the tightest margin of each kind."""
        head = f"feasibility of the plan on {self.robot}: "
        if self.problems:
            lines = [f"  {f.line()}" for f in sorted(self.problems, key=lambda f: f.margin or 0)]
            return head + f"{len(self.problems)} problems\n" + "\n".join(lines)
        kinds = ("range", "speed", "torque", "zmp_room", "knee")
        tight = [t for k in kinds if (t := self.tightest(k))]
        speeds = [f for f in self.findings if f.kind == "speed"]
        fastest = max(speeds, key=lambda f: abs(f.value), default=None)
        lines = [f"  tightest {f.line()}" for f in tight]
        if fastest is not None and fastest.limit is None:
            lines.append(f"  fastest {fastest.line()}")
        return head + "within every limit\n" + "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """Plain data for ``metrics.json``."""
        return {
            "robot": self.robot,
            "problems": [f.line() for f in self.problems],
            "findings": [f.__dict__ for f in self.findings],
        }


def _ranges(pattern: Pattern, model: mujoco.MjModel) -> list[Finding]:
    from ezr.robots.model import joint_ranges

    out = []
    assert pattern.q is not None and pattern.joint_names is not None
    for i, name, low, high in joint_ranges(model, pattern.joint_names):
        q = pattern.q[:, i]
        if np.ptp(q) == 0.0:  # held where the standing posture puts it (an arm)
            continue
        room = np.minimum(q - low, high - q)
        k = int(np.argmin(room))
        out.append(Finding("range", str(name), float(pattern.t[k]), float(q[k]),
                           high if q[k] - low > high - q[k] else low, float(room[k])))  # fmt: skip
    return out


def _limit(model: mujoco.MjModel, actuator: int, joint: int) -> float | None:
    """The actuator's force limit (its own, or its joint's), None if unlimited."""
    limits = []
    if model.actuator_forcelimited[actuator]:
        limits.append(float(np.max(np.abs(model.actuator_forcerange[actuator]))))
    if model.jnt_actfrclimited[joint]:
        limits.append(float(np.max(np.abs(model.jnt_actfrcrange[joint]))))
    return min(limits) if limits else None


def _velocity_limits(robot: str) -> dict[str, float]:
    """The robot's joint velocity limits [rad/s]: its URDF's, none for an MJCF model."""
    from ezr.robots.urdf import velocity_limits

    try:
        return velocity_limits(robot)
    except (OSError, ValueError):  # the URDF's package is missing or unreadable
        return {}


def _reference(pattern: Pattern) -> Any:
    """The plan as the controller's inverse dynamics reads it (a reference at its samples)."""
    from ezr.control.records import Reference

    assert pattern.q is not None and pattern.base_pos is not None and pattern.base_quat is not None
    nj = pattern.q.shape[1]
    return Reference(
        t=pattern.t, joint_names=tuple(str(n) for n in np.asarray(pattern.joint_names)),
        q=pattern.q, com=pattern.com_pos, com_vel=pattern.com_vel, zmp=pattern.zmp_ref,
        foot_left=pattern.foot_left, foot_right=pattern.foot_right, support=pattern.support,
        gravity=pattern.config.planner.gravity_mps2, base_pos=pattern.base_pos,
        base_quat=pattern.base_quat, servo_kp=np.zeros(nj), servo_kv=np.zeros(nj),
        yaw=pattern.yaw,
        pitch=pattern.pitch,
    )  # fmt: skip


def _torques_and_speeds(pattern: Pattern, model: mujoco.MjModel) -> list[Finding]:
    from ezr.control.feedforward import inverse_dynamics
    from ezr.robots.registry import get_robot

    dynamics = inverse_dynamics(model, _reference(pattern), get_robot(pattern.robot).sole_sites)
    names = [str(n) for n in np.asarray(pattern.joint_names)]
    speeds = _velocity_limits(pattern.robot)
    driving = {int(model.actuator_trnid[a, 0]): a for a in range(model.nu)}
    out = []
    for i, name in enumerate(names):
        joint = model.joint(name).id
        speed = dynamics.qvel[:, i]
        k = int(np.argmax(np.abs(speed)))
        top = speeds.get(name)
        out.append(Finding("speed", name, float(pattern.t[k]), float(speed[k]), top,
                           None if top is None else top - abs(float(speed[k]))))  # fmt: skip
        actuator = driving.get(joint)
        if actuator is None:
            continue
        limit = _limit(model, actuator, joint)
        torque = dynamics.torque[:, i]
        k = int(np.argmax(np.abs(torque)))
        margin = None if limit is None else limit - abs(float(torque[k]))
        out.append(Finding("torque", name, float(pattern.t[k]), float(torque[k]), limit, margin))
    return out


def _zmp_room(pattern: Pattern, model: mujoco.MjModel) -> list[Finding]:
    """The support ankles' CoP room against the plan's ZMP, per sole, single support."""
    from ezr.robots.registry import get_robot

    robot = get_robot(pattern.robot)
    config = pattern.config
    weight = config.robot.mass_kg * config.planner.gravity_mps2
    headings = pattern.headings
    out = []
    for side, code, column in (("left", SUPPORT_LEFT, 1), ("right", SUPPORT_LEFT + 1, 2)):
        single = np.flatnonzero(pattern.support == code)
        if single.size == 0:
            continue
        pitch, roll = robot.leg_joints[side][4], robot.leg_joints[side][5]
        # The CoP offset each ankle's torque limit can hold the weight at: pitch along x,
        # roll along y [m].
        limits = (_joint_limit(model, pitch), _joint_limit(model, roll))
        room = [math.inf if limit is None else limit / weight for limit in limits]
        sole = (pattern.foot_left if side == "left" else pattern.foot_right)[single, :2]
        yaw = headings[single, column]
        rel = pattern.zmp_ref[single] - sole
        c, s = np.cos(yaw), np.sin(yaw)
        local = np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]])
        half = (config.robot.foot_length_m / 2, config.robot.foot_width_m / 2)
        for axis, label in ((0, "x"), (1, "y")):
            bound = min(room[axis], half[axis])
            k = int(np.argmax(np.abs(local[:, axis])))
            value = float(local[k, axis])
            out.append(Finding("zmp_room", f"{side} sole {label}", float(pattern.t[single[k]]),
                               value, bound, bound - abs(value)))  # fmt: skip
    return out


def _knees(pattern: Pattern) -> list[Finding]:
    """Each knee's straightest planned flexion against the IK's least bend (straight)."""
    from ezr.robots.ik_protocol import MIN_KNEE_RAD

    assert pattern.q is not None and pattern.joint_names is not None
    out = []
    for i, name in enumerate(np.asarray(pattern.joint_names)):
        if "knee" not in str(name):
            continue
        k = int(np.argmin(pattern.q[:, i]))
        bend = float(pattern.q[k, i])
        out.append(Finding("knee", str(name), float(pattern.t[k]), bend, MIN_KNEE_RAD,
                           bend - MIN_KNEE_RAD))  # fmt: skip
    return out


def _joint_limit(model: mujoco.MjModel, joint: str) -> float | None:
    jid = model.joint(joint).id
    for a in range(model.nu):
        if int(model.actuator_trnid[a, 0]) == jid:
            return _limit(model, a, jid)
    return None


def feasibility(pattern: Pattern, model: mujoco.MjModel | None = None) -> Report:
    """The feasibility report of a plan with its joint motion (module docstring).

    Args:
        pattern: the plan, with ``q`` and the pelvis pose.
        model: the robot's bare model (the packaged one when None).

    Raises:
        ValueError: the pattern has no joint motion.
    """
    from ezr.robots.model import load_model

    if pattern.q is None or pattern.base_pos is None or pattern.base_quat is None:
        raise ValueError("the pattern has no joint motion: call add_joints first")
    model = load_model(scene=False, robot=pattern.robot) if model is None else model
    findings = _ranges(pattern, model) + _torques_and_speeds(pattern, model)
    findings += _zmp_room(pattern, model) + _knees(pattern)
    return Report(pattern.robot, findings)
