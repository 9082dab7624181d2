"""Perturbations of the simulated world: model errors, friction, servo gains, a push, a slope.

What a robustness study varies (``perturb.*`` keys of an ``ezr sweep`` spec). The plan
and the controller keep the nominal model; :meth:`Perturbation.apply` changes only the
copy that MuJoCo simulates (before the simulation profile's own changes), and
:meth:`Perturbation.push` places a push in the planned walk.

==========================  ==========================================================
``mass_scale``              every link's mass and inertia ×s (a heavier or lighter
                            robot than planned, e.g. a payload spread over the links)
``inertia_scale``           every link's rotational inertia ×s, masses kept
``friction``                sliding friction of the floor and both soles (MuJoCo takes
                            the larger of two geoms'); every packaged scene's is 1.0
``servo_scale``             every position servo's stiffness and damping ×s
``sole_timeconst_s``        the soles' contact with the floor softened (or stiffened):
                            its time constant (MuJoCo ``solref``, damping ratio 1) on
                            both soles and the floor [s]; 0 keeps the scene's (0.02 s
                            on every packaged robot). A rubber sole is softer (the
                            ``hardware`` profile's 0.03 s, which then takes its place:
                            the two are refused together)
``backlash_rad``            every joint's gears with this backlash (the whole gap) [rad],
                            on top of the profile's (:func:`ezr.sim.profile.backlash_ctrl`)
``joint_compliance_rad_per_nm`` every joint's gears elastic, this compliance (1 /
                            stiffness) [rad/(N·m)] between the servo's motor and the
                            joint (:class:`ezr.sim.elastic.ElasticJoints`: a harmonic
                            drive's flexspline), 2e-5 to 0.1; 0: rigid. Not with backlash
``sensor_delay_ticks``      every sensor this many control ticks (1 ms each) later, on
                            top of the profile's own delay (only a stabilizer reads them)
``push_force_n``            a push of this magnitude [N] (0: none) on ``push_body`` ...
``push_direction_deg``      ... horizontal, at this heading: 0 forward (+x), 90 to the
                            left (+y), 180 backward, 270 to the right
``push_step``               ... during this single support, counted from 1 (0: the
                            middle one, ``ceil(steps / 2)``) ...
``push_phase``              ... starting at this share of it (0.5: mid single support)
``push_duration_s``         ... for this long
``push_body``               ... on this body, or on the body a site of this name is on:
                            the default, ``torso``, is the robot's torso (the body of
                            its model's ``torso`` site: ``torso`` on MARI-3,
                            ``torso_link`` on the G1, ``torso_2_link`` on Talos)
``floor_tilt_deg``          the floor plane tilted by this angle about the world origin
``floor_tilt_direction_deg`` the heading that goes uphill (0: the walk climbs)
==========================  ==========================================================
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ezr.errors import ConfigError
from ezr.limits import _check_range
from ezr.sim.loop import Push
from ezr.sim.profile import foot_contact_geoms, scale_servos

if TYPE_CHECKING:
    import mujoco

    from ezr.pattern import Pattern

__all__ = ["MAGNITUDES", "Perturbation", "push_body"]

#: The fields that measure how large a perturbation is (their default: none at all);
#: the others say where or when it acts.
MAGNITUDES: tuple[str, ...] = (
    "mass_scale",
    "inertia_scale",
    "friction",
    "servo_scale",
    "sole_timeconst_s",
    "sensor_delay_ticks",
    "backlash_rad",
    "joint_compliance_rad_per_nm",
    "push_force_n",
    "push_duration_s",
    "floor_tilt_deg",
)


@dataclass(frozen=True)
class Perturbation:
    """How the simulated world differs from the nominal one (the defaults: not at all).

    Attributes:
        mass_scale: factor on every link's mass and inertia [-].
        inertia_scale: factor on every link's rotational inertia [-].
        friction: sliding friction coefficient of the floor and the soles [-].
        servo_scale: factor on every position servo's stiffness and damping [-].
        sole_timeconst_s: time constant of the soles' contact with the floor [s]; 0
            keeps the scene's.
        sensor_delay_ticks: sensor delay added to the profile's, in control ticks.
        backlash_rad: the joints' backlash added to the profile's [rad].
        joint_compliance_rad_per_nm: the gears' compliance [rad/(N·m)]; 0 for rigid.
        push_force_n: magnitude of a horizontal push [N]; 0 for none.
        push_direction_deg: its heading from +x toward +y [deg].
        push_step: the single support it happens in, from 1; 0 for the middle one.
        push_phase: when it starts, as a share of that single support [-].
        push_duration_s: how long it lasts [s].
        push_body: the body pushed (at its CoM), or a site whose body is pushed; the
            default ``torso`` is the body of the model's ``torso`` site, the robot's own
            torso whatever its body is called.
        floor_tilt_deg: the floor's slope [deg].
        floor_tilt_direction_deg: the uphill heading, from +x toward +y [deg].
    """

    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    friction: float = 1.0
    servo_scale: float = 1.0
    sole_timeconst_s: float = 0.0
    sensor_delay_ticks: int = 0
    backlash_rad: float = 0.0
    joint_compliance_rad_per_nm: float = 0.0
    push_force_n: float = 0.0
    push_direction_deg: float = 0.0
    push_step: int = 0
    push_phase: float = 0.5
    push_duration_s: float = 0.1
    push_body: str = "torso"
    floor_tilt_deg: float = 0.0
    floor_tilt_direction_deg: float = 0.0

    def __post_init__(self) -> None:
        _check_range("perturb.mass_scale", self.mass_scale, 0.1, 10.0)
        _check_range("perturb.inertia_scale", self.inertia_scale, 0.1, 10.0)
        _check_range("perturb.friction", self.friction, 1e-3, 10.0)
        _check_range("perturb.servo_scale", self.servo_scale, 0.01, 100.0)
        if self.sole_timeconst_s != 0.0:
            _check_range("perturb.sole_timeconst_s", self.sole_timeconst_s, 0.002, 1.0)
        for name in ("sensor_delay_ticks", "push_step"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"perturb.{name}={value!r} must be an integer")
        _check_range("perturb.sensor_delay_ticks", self.sensor_delay_ticks, 0, 100)
        _check_range("perturb.backlash_rad", self.backlash_rad, 0.0, 0.2)
        if self.joint_compliance_rad_per_nm != 0.0:
            _check_range("perturb.joint_compliance_rad_per_nm",
                         self.joint_compliance_rad_per_nm, 2e-5, 0.1)  # fmt: skip
        if self.joint_compliance_rad_per_nm and self.backlash_rad:
            raise ConfigError(
                f"perturb.joint_compliance_rad_per_nm={self.joint_compliance_rad_per_nm} with "
                f"perturb.backlash_rad={self.backlash_rad}: vary one of the two"
            )
        _check_range("perturb.push_force_n", self.push_force_n, 0.0, 1e5)
        _check_range("perturb.push_direction_deg", self.push_direction_deg, -360.0, 360.0)
        _check_range("perturb.push_step", self.push_step, 0, 10**6)
        _check_range("perturb.push_phase", self.push_phase, 0.0, 1.0)
        _check_range("perturb.push_duration_s", self.push_duration_s, 1e-3, 10.0)
        if not isinstance(self.push_body, str) or not self.push_body:
            raise ConfigError(f"perturb.push_body={self.push_body!r} must be a body name")
        _check_range("perturb.floor_tilt_deg", self.floor_tilt_deg, -30.0, 30.0)
        _check_range(
            "perturb.floor_tilt_direction_deg", self.floor_tilt_direction_deg, -360.0, 360.0
        )

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> Perturbation:
        """From ``{field: value}``; an unknown field is a :class:`ConfigError`.

        Integers are accepted where a float is expected.

        Raises:
            ConfigError: ``values`` is not a mapping, or a field is unknown, of the wrong
                type or out of range.
        """
        if not isinstance(values, Mapping):
            raise ConfigError(
                f"perturb={_short(values)} must be a table of perturbations "
                f"(perturb.<field> = value), got {type(values).__name__}"
            )
        fields = {f.name: f for f in dataclasses.fields(cls)}
        checked = {}
        for key, value in values.items():
            if key not in fields:
                shown = key if _plain(key) else _short(key)
                raise ConfigError(
                    f"unknown perturbation perturb.{shown}: valid are "
                    + ", ".join(f"perturb.{k}" for k in fields)
                )
            default = fields[key].default
            if (
                isinstance(default, float)
                and isinstance(value, int)
                and not isinstance(value, bool)
            ):
                value = float(value)
            elif type(value) is not type(default):
                raise ConfigError(
                    f"perturb.{key}={_short(value)} has the wrong type: expected "
                    f"{type(default).__name__}"
                )
            checked[key] = value
        return cls(**checked)

    def to_dict(self) -> dict[str, Any]:
        """Every field by name (plain data)."""
        return dataclasses.asdict(self)

    def apply(self, model: mujoco.MjModel) -> mujoco.MjModel:
        """A copy of the simulated scene with the model changes (the model itself if none).

        Raises:
            ConfigError: the scene lacks the floor or a foot's collision geom.
        """
        import mujoco

        try:
            floor = model.geom("floor").id
            feet = [g for side in ("left", "right") for g in foot_contact_geoms(model, side)]
        except KeyError as exc:
            raise ConfigError(f"the scene has no geom {exc}: cannot perturb it") from None
        contact = [floor, *feet]
        if (
            self.mass_scale == 1.0
            and self.inertia_scale == 1.0
            and np.all(model.geom_friction[contact, 0] == self.friction)
            and self.servo_scale == 1.0
            and self.sole_timeconst_s == 0.0
            and self.floor_tilt_deg == 0.0
        ):
            return model
        m = copy.copy(model)
        m.body_mass[1:] *= self.mass_scale
        m.body_inertia[1:] *= self.mass_scale * self.inertia_scale
        scale_servos(m, self.servo_scale)
        m.geom_friction[contact, 0] = self.friction
        if self.sole_timeconst_s != 0.0:
            m.geom_solref[contact] = (self.sole_timeconst_s, 1.0)
        if self.floor_tilt_deg != 0.0:
            # Uphill along heading h: rotate the plane about the horizontal axis h + 90°.
            heading = math.radians(self.floor_tilt_direction_deg)
            axis = np.array([-math.sin(heading), math.cos(heading), 0.0])
            quat = np.zeros(4)
            mujoco.mju_axisAngle2Quat(quat, axis, -math.radians(self.floor_tilt_deg))
            m.geom_quat[floor] = quat
        mujoco.mj_setConst(m, mujoco.MjData(m))
        return m

    def push(self, pattern: Pattern, model: mujoco.MjModel | None = None) -> Push | None:
        """The push in ``pattern``'s time line (None without one).

        Args:
            pattern: the planned walk.
            model: the simulated scene, where ``push_body`` is looked up (see
                :func:`push_body`); default: the scene of ``pattern``'s robot.

        Raises:
            ConfigError: ``push_step`` is past the walk's single supports, or
                ``push_body`` is neither a body nor a site of the model.
        """
        if self.push_force_n == 0.0:
            return None
        singles = [p for p in pattern.phases if p["kind"] == "single"]
        step = self.push_step or math.ceil(len(singles) / 2)
        if step > len(singles):
            raise ConfigError(
                f"perturb.push_step={self.push_step} is past the walk: it has "
                f"{len(singles)} single supports"
            )
        phase = singles[step - 1]
        start = phase["t_start"] + self.push_phase * (phase["t_end"] - phase["t_start"])
        heading = math.radians(self.push_direction_deg)
        force = (
            self.push_force_n * math.cos(heading),
            self.push_force_n * math.sin(heading),
            0.0,
        )
        if model is None:
            model = _scene(pattern.robot)
        body = push_body(model, self.push_body, pattern.robot)
        return Push(force, float(start), self.push_duration_s, body)


def _plain(key: object) -> bool:
    """Whether ``key`` reads as it is in a message (a short printable string)."""
    return isinstance(key, str) and len(key) <= 40 and key.isprintable()


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}…({len(text)} characters)"


@functools.cache
def _scene(robot: str) -> mujoco.MjModel:
    """The simulated scene of a packaged robot, loaded once per process."""
    from ezr.robots.model import load_model

    return load_model(scene=True, robot=robot)


def push_body(model: mujoco.MjModel, name: str, robot: str = "the robot") -> str:
    """The body a push on ``name`` acts on: the body ``name``, else the body of site ``name``.

    So the default ``push_body = "torso"`` is each robot's torso, the body its model's
    ``torso`` site is on, whatever that body is called.

    Args:
        model: the simulated scene.
        name: a body or a site of it.
        robot: the robot's name, for the message.

    Raises:
        ConfigError: ``name`` is neither a body nor a site of ``model``.
    """
    import mujoco

    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0:
        return name
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
    if site >= 0:
        return str(model.body(int(model.site_bodyid[site])).name)
    bodies = [model.body(i).name for i in range(1, model.nbody)]
    listed = ", ".join(bodies[:12]) + (", …" if len(bodies) > 12 else "")
    raise ConfigError(
        f"perturb.push_body={name!r} is neither a body nor a site of {robot}'s model: "
        f"its bodies are {listed} (the default 'torso' is its torso site's body)"
    )
