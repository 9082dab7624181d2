"""Robot, gait and planner parameters, and their loading from TOML files.

All parameters are frozen dataclasses validated in ``__post_init__``: a bad value raises
:class:`~ezr.errors.ConfigError` naming the parameter, the value and what is valid.
Lengths are in metres, times in seconds, masses in kilograms, angles in radians.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal, get_args

import numpy as np
from numpy.typing import NDArray

from ezr.control.params import SimulationParams, StabilizerParams
from ezr.errors import ConfigError
from ezr.limits import (
    MAX_DOUBLE_SUPPORT_S,
    MAX_SAMPLES,
    MAX_SHOOTING_ITER,
    MAX_SINGLE_SUPPORT_OMEGA_T,
    MIN_PHASE_SAMPLES,
    MIN_RISE_SAMPLES,
    _check_table,
)

__all__ = [
    "IAMR_MODES",
    "Config",
    "GaitParams",
    "IamrMode",
    "PlannerParams",
    "RobotParams",
    "SimulationParams",
    "StabilizerParams",
    "as_config",
    "scaled_gait",
]

IamrMode = Literal["euler", "euler_inertia_rate", "zero", "multibody"]
IAMR_MODES: tuple[str, ...] = get_args(IamrMode)

#: Valid ranges of the robot's scalar figures (SI units): wide enough for any humanoid,
#: narrow enough that the arithmetic cannot overflow or divide by (almost) zero.
_ROBOT_RANGES: dict[str, tuple[float, float]] = {
    "mass_kg": (0.1, 1000.0),
    "com_height_m": (0.05, 5.0),
    "foot_length_m": (0.01, 1.0),
    "foot_width_m": (0.01, 1.0),
    "hip_width_m": (0.01, 2.0),
    "leg_length_m": (0.05, 5.0),
    "com_above_hip_m": (-1.0, 1.0),
}


@dataclass(frozen=True)
class RobotParams:
    """What the planner needs to know of the robot.

    Attributes:
        mass_kg: total mass m [kg].
        com_height_m: CoM height above the sole plane at the standing posture, held
            constant by the planner [m].
        inertia_kgm2: (3, 3) inertia tensor about the CoM at the standing posture, world
            axes [kg·m²] (tensor form: off-diagonal entries are -∫xy dm).
        foot_length_m: length of the rectangular sole along x [m]; the sole center is the
            rectangle's center.
        foot_width_m: width of the rectangular sole along y [m].
        hip_width_m: lateral distance between the two hip joints [m].
        leg_length_m: distance from the hip joint to the sole with the knee straight [m].
        com_above_hip_m: height of the CoM above the hip joints at the standing posture [m].
        name: the packaged robot (:mod:`ezr.robots`) whose MuJoCo model the joint motion,
            the multibody check and the simulation use; in a TOML file, ``[robot] name``
            also takes that robot's figures before the other ``[robot]`` keys override
            them.
    """

    # The defaults are MARI-3's figures at its ``stand`` keyframe, as MuJoCo computes them
    # (``robots/models/mari3/figures.json``; a test checks that the two agree).
    mass_kg: float = 40.0
    com_height_m: float = 0.5554631519255278
    inertia_kgm2: tuple[tuple[float, float, float], ...] = (
        (3.8299809658840567, 3.903127820947816e-18, 0.27503571146713046),
        (3.903127820947816e-18, 3.645055902685227, -1.3877787807814457e-17),
        (0.27503571146713046, -1.3877787807814457e-17, 0.4699549368011706),
    )
    foot_length_m: float = 0.22
    foot_width_m: float = 0.12
    hip_width_m: float = 0.16
    leg_length_m: float = 0.5900000000000001
    com_above_hip_m: float = 0.03046315192552873
    name: str = "mari3"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"robot name={self.name!r} must be a robot's name (ezr robots)")
        _check_table(self, _ROBOT_RANGES)
        inertia = np.asarray(self.inertia_kgm2, dtype=float)
        if inertia.shape != (3, 3):
            raise ConfigError(f"inertia_kgm2 has shape {inertia.shape}: expected (3, 3)")
        if not np.all(np.isfinite(inertia)) or np.abs(inertia).max() > 1e4:
            raise ConfigError(
                f"inertia_kgm2={inertia.tolist()} must be finite, entries within ±1e4 kg·m²"
            )
        if not np.allclose(inertia, inertia.T, atol=1e-12):
            raise ConfigError(f"inertia_kgm2={inertia.tolist()} must be symmetric")
        if np.linalg.eigvalsh(inertia).min() <= 0.0:
            raise ConfigError(f"inertia_kgm2={inertia.tolist()} must be positive definite")
        object.__setattr__(self, "inertia_kgm2", tuple(tuple(map(float, r)) for r in inertia))
        hip_height = self.com_height_m - self.com_above_hip_m
        if hip_height >= self.leg_length_m:
            raise ConfigError(
                f"com_height_m={self.com_height_m} is above leg reach: the hips would be at "
                f"{hip_height:.3f} m but leg_length_m={self.leg_length_m} (valid: "
                f"com_height_m < {self.leg_length_m + self.com_above_hip_m:.3f})"
            )

    @property
    def inertia(self) -> NDArray[np.float64]:
        """(3, 3) inertia tensor about the CoM at the standing posture [kg·m²]."""
        return np.array(self.inertia_kgm2, dtype=float)


@dataclass(frozen=True)
class GaitParams:
    """A straight walk from standing to standing.

    Attributes:
        steps: number of single-support phases (steps), at least 2.
        stride_m: step length, the forward distance between consecutive footsteps [m].
        step_width_m: lateral distance between the two feet's sole centers [m].
        single_support_s: duration of each single-support phase [s].
        double_support_s: duration of each double-support phase between steps [s].
        start_s: duration of the first double support, from standing to the first step [s].
        stop_s: duration of the last double support, from the last step to standing [s].
        zmp_x_m: ZMP reference ahead of the sole center in single support [m].
        zmp_y_m: ZMP reference offset from the sole center towards the other foot
            (inward) in single support [m]; negative values point outward.
        foot_height_m: peak height of the swing foot's sole above the floor [m].
        swing_rise_s: time the swing foot takes to rise to ``foot_height_m`` after
            lift-off (and to come down before touch-down) [s]; at most half of
            ``single_support_s``.
        first_support: which foot supports the first step, ``"right"`` or ``"left"``.
        double_support_order: 5 (position, velocity and acceleration at both ends) or 6
            (also the point-mass ZMP at mid-phase on the midpoint of the two adjacent ZMP
            references).
    """

    steps: int = 10
    stride_m: float = 0.08
    step_width_m: float = 0.16
    single_support_s: float = 0.4
    double_support_s: float = 0.2
    start_s: float = 1.0
    stop_s: float = 1.0
    zmp_x_m: float = 0.045
    zmp_y_m: float = 0.02
    foot_height_m: float = 0.04
    swing_rise_s: float = 0.1
    first_support: Literal["right", "left"] = "right"
    double_support_order: int = 5

    #: Valid range ``[low, high]`` of each field, checked in field order.
    _RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "steps": (2, 1000),
        "stride_m": (0.0, 2.0),
        "step_width_m": (0.0, 2.0),
        "single_support_s": (0.0, MAX_DOUBLE_SUPPORT_S),
        "double_support_s": (0.0, MAX_DOUBLE_SUPPORT_S),
        "start_s": (0.0, MAX_DOUBLE_SUPPORT_S),
        "stop_s": (0.0, MAX_DOUBLE_SUPPORT_S),
        "zmp_x_m": (-1.0, 1.0),
        "zmp_y_m": (-1.0, 1.0),
        "foot_height_m": (0.0, 0.5),
    }
    #: Fields that must be > 0 (checked before their range).
    _POSITIVE: ClassVar[frozenset[str]] = frozenset(
        {
            "step_width_m",
            "single_support_s",
            "double_support_s",
            "start_s",
            "stop_s",
            "swing_rise_s",
        }
    )
    #: Valid values of fields that take one of a few.
    _CHOICES: ClassVar[dict[str, tuple[Any, ...]]] = {
        "first_support": ("right", "left"),
        "double_support_order": (5, 6),
    }

    def __post_init__(self) -> None:
        if isinstance(self.steps, bool) or not isinstance(self.steps, int):
            raise ConfigError(f"steps={self.steps!r} must be an integer")
        _check_table(self, self._RANGES, self._POSITIVE)
        if self.swing_rise_s > self.single_support_s / 2 + 1e-12:
            raise ConfigError(
                f"swing_rise_s={self.swing_rise_s} is too long: valid is at most "
                f"single_support_s / 2 = {self.single_support_s / 2}"
            )
        if self.first_support not in self._CHOICES["first_support"]:
            raise ConfigError(
                f"first_support={self.first_support!r} is not valid: use 'right' or 'left'"
            )
        order = self.double_support_order
        if order not in self._CHOICES["double_support_order"] or isinstance(order, bool):
            raise ConfigError(
                f"double_support_order={self.double_support_order!r} is not valid: use 5 or 6"
            )


@dataclass(frozen=True)
class PlannerParams:
    """Numerical settings of the planner.

    Attributes:
        dt_s: control period and integration step [s].
        iamr_mode: ``euler`` (Euler's equations with the current inertia, the paper's
            Section II-A-2, the default), ``euler_inertia_rate`` (adds J̇·ω, footnote 1's
            d/dt{J·ω}), ``zero`` (IAMR set to zero: the 3-D linear inverted pendulum) or
            ``multibody`` (the IAMR is the whole robot's centroidal angular momentum rate
            along the planned joint motion, iterated to consistency; see
            :mod:`ezr.consistency`).
        gravity_mps2: gravitational acceleration g [m/s²].
        shooting_tol_m: end-position tolerance of the boundary-value solver [m].
        shooting_max_iter: iteration limit of the boundary-value solver.
        multibody_tol_m: the ``multibody`` iteration stops when the IAMR it planned with
            and the robot's centroidal L̇ along the resulting motion differ by at most
            this much, expressed as the ZMP shift ``|ΔL̇| / (m g)`` [m].
        multibody_max_iter: passes (plan, IK, centroidal dynamics) the ``multibody``
            iteration may take.
        multibody_anderson_depth: how many earlier passes Anderson acceleration combines
            to choose the next IAMR input; 0 is the plain fixed point (plan again with
            the robot's L̇ of the last pass).
    """

    dt_s: float = 0.001
    iamr_mode: IamrMode = "euler"
    gravity_mps2: float = 9.81
    shooting_tol_m: float = 1e-9
    shooting_max_iter: int = 50
    multibody_tol_m: float = 5e-5
    multibody_max_iter: int = 15
    multibody_anderson_depth: int = 2

    #: Valid range ``[low, high]`` of each field (``high = inf``: at least ``low``),
    #: checked in field order.
    _RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "dt_s": (1e-5, 0.05),
        "gravity_mps2": (0.1, 100.0),
        "shooting_tol_m": (1e-14, 1e-3),
        "shooting_max_iter": (1, MAX_SHOOTING_ITER),
        "multibody_tol_m": (1e-9, 0.01),
        "multibody_max_iter": (1, 100),
        "multibody_anderson_depth": (0, 10),
    }
    _CHOICES: ClassVar[dict[str, tuple[Any, ...]]] = {"iamr_mode": IAMR_MODES}

    def __post_init__(self) -> None:
        for name in ("shooting_max_iter", "multibody_max_iter", "multibody_anderson_depth"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{name}={value!r} must be an integer")
        if self.iamr_mode not in self._CHOICES["iamr_mode"]:
            raise ConfigError(
                f"iamr_mode={self.iamr_mode!r} is not valid: use one of {', '.join(IAMR_MODES)}"
            )
        _check_table(self, self._RANGES)


def _replace_checked(where: str, params: Any, values: Mapping[str, Any]) -> Any:
    """``dataclasses.replace`` whose type errors in the checks become a ``ConfigError``."""
    try:
        return dataclasses.replace(params, **values)
    except (TypeError, ValueError, OverflowError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"[{where}] {dict(values)!r} is not valid: {exc}") from None


def scaled_gait(robot: RobotParams, reference: RobotParams | None = None) -> GaitParams:
    """The default gait (made for MARI-3) scaled to another robot, Froude-matched.

    Lengths (stride, foot height) scale with the leg length ``L``, every duration with
    ``sqrt(L)`` (so that the Froude number v²/(g L) is MARI-3's), rounded to 10 ms; the step width
    is the robot's hip width and the ZMP offsets scale with its foot. The reference is
    the packaged MARI-3 model (the defaults of :class:`RobotParams`).
    """
    ref = RobotParams() if reference is None else reference
    base = GaitParams()
    if robot == ref:
        return base
    s = robot.leg_length_m / ref.leg_length_m

    def duration(value: float) -> float:
        return max(0.02, round(value * math.sqrt(s), 2))

    return dataclasses.replace(
        base,
        stride_m=round(base.stride_m * s, 4),
        step_width_m=round(max(robot.hip_width_m, robot.foot_width_m * 1.2), 4),
        single_support_s=duration(base.single_support_s),
        double_support_s=duration(base.double_support_s),
        start_s=duration(base.start_s),
        stop_s=duration(base.stop_s),
        swing_rise_s=duration(base.swing_rise_s),
        zmp_x_m=round(base.zmp_x_m * robot.foot_length_m / ref.foot_length_m, 4),
        zmp_y_m=round(base.zmp_y_m * robot.foot_width_m / ref.foot_width_m, 4),
        foot_height_m=round(base.foot_height_m * s, 4),
    )


@dataclass(frozen=True)
class Config:
    """Everything a walk needs: robot, gait, planner, and the closed loop's settings.

    The closed loop's are the stabilizer and the simulation profile.
    The default robot is the packaged MARI-3-class model, its mass, CoM height and CoM
    inertia computed by MuJoCo (:class:`RobotParams`' defaults). Another packaged robot's
    figures, scaled gait and gains come from its registry entry:
    ``ezr.robots.config("g1")``.
    """

    robot: RobotParams = field(default_factory=RobotParams)
    gait: GaitParams = field(default_factory=GaitParams)
    planner: PlannerParams = field(default_factory=PlannerParams)
    stabilizer: StabilizerParams = field(default_factory=StabilizerParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)

    def __post_init__(self) -> None:
        g, r, dt = self.gait, self.robot, self.planner.dt_s
        for name in ("single_support_s", "double_support_s", "start_s", "stop_s"):
            ratio = getattr(g, name) / dt
            if abs(ratio - round(ratio)) > 1e-6:
                raise ConfigError(
                    f"{name}={getattr(g, name)} is not a whole number of control periods dt_s={dt}"
                )
            if round(ratio) < MIN_PHASE_SAMPLES:
                raise ConfigError(
                    f"{name}={getattr(g, name)} is too short: a phase needs at least "
                    f"{MIN_PHASE_SAMPLES} control periods, {MIN_PHASE_SAMPLES * dt:g} s at "
                    f"dt_s={dt}"
                )
        if g.swing_rise_s < MIN_RISE_SAMPLES * dt - 1e-12:
            raise ConfigError(
                f"swing_rise_s={g.swing_rise_s} is too short: the swing foot needs at least "
                f"{MIN_RISE_SAMPLES} control periods to rise, {MIN_RISE_SAMPLES * dt:g} s at "
                f"dt_s={dt}"
            )
        omega_t = g.single_support_s * math.sqrt(self.planner.gravity_mps2 / r.com_height_m)
        if omega_t > MAX_SINGLE_SUPPORT_OMEGA_T:
            longest = MAX_SINGLE_SUPPORT_OMEGA_T * math.sqrt(
                r.com_height_m / self.planner.gravity_mps2
            )
            raise ConfigError(
                f"single_support_s={g.single_support_s} is too long for the pendulum: "
                f"valid is at most {longest:.3g} s ({MAX_SINGLE_SUPPORT_OMEGA_T:g} time "
                f"constants sqrt(com_height_m/gravity_mps2) at com_height_m="
                f"{r.com_height_m:.4g}); its boundary-value problem is too ill-conditioned"
            )
        durations = [g.start_s, g.stop_s, *[g.single_support_s] * g.steps]
        durations += [g.double_support_s] * (g.steps - 1)
        samples = sum(round(d / dt) for d in durations) + 1
        if samples > MAX_SAMPLES:
            raise ConfigError(
                f"the walk would have {samples} samples (steps={g.steps}, {sum(durations):g} s "
                f"at dt_s={dt}): at most {MAX_SAMPLES} are allowed; lower steps or the phase "
                "durations, or raise dt_s"
            )
        if abs(g.zmp_x_m) >= r.foot_length_m / 2:
            raise ConfigError(
                f"zmp_x_m={g.zmp_x_m} is outside the foot: valid is |zmp_x_m| < "
                f"{r.foot_length_m / 2} (half of foot_length_m={r.foot_length_m})"
            )
        if abs(g.zmp_y_m) >= r.foot_width_m / 2:
            raise ConfigError(
                f"zmp_y_m={g.zmp_y_m} is outside the foot: valid is |zmp_y_m| < "
                f"{r.foot_width_m / 2} (half of foot_width_m={r.foot_width_m})"
            )
        if g.step_width_m < r.foot_width_m:
            raise ConfigError(
                f"step_width_m={g.step_width_m} makes the feet overlap: valid is >= "
                f"foot_width_m={r.foot_width_m}"
            )
        if g.step_width_m - 2 * g.zmp_y_m <= 0.0:
            raise ConfigError(
                f"zmp_y_m={g.zmp_y_m} puts the ZMP references past each other: valid is "
                f"zmp_y_m < step_width_m / 2 = {g.step_width_m / 2}"
            )

    def replace(self, **sections: Any) -> Config:
        """Return a copy with fields of sections replaced, e.g. ``gait={"steps": 4}``.

        Raises:
            ConfigError: an unknown section or field, a section that is not a mapping, or
                a value its parameter class refuses.
        """
        names = [f.name for f in dataclasses.fields(self)]
        changes = {}
        for section, values in sections.items():
            if section not in names:
                raise ConfigError(
                    f"unknown section {section!r}: valid sections are {', '.join(names)}"
                )
            if not isinstance(values, Mapping):
                raise ConfigError(
                    f"section {section}={values!r} must be a mapping of parameters to values"
                )
            current = getattr(self, section)
            fields = {f.name for f in dataclasses.fields(current)}
            unknown = sorted(str(k) for k in values if k not in fields)
            if unknown:
                raise ConfigError(
                    f"unknown parameter [{section}] {unknown[0]}: valid are "
                    f"{', '.join(sorted(fields))}"
                )
            changes[section] = _replace_checked(section, current, values)
        return _replace_checked("config", self, changes)

    def reach_hint(self) -> str:
        """The gait and robot parameters that set the legs' reach, for an IK failure."""
        gait = self.gait
        return (
            f"stride_m={gait.stride_m} is out of reach for the model (the reach is set by "
            f"stride_m, step_width_m={gait.step_width_m}, foot_height_m="
            f"{gait.foot_height_m}, zmp_x_m={gait.zmp_x_m}, zmp_y_m={gait.zmp_y_m} and "
            f"com_height_m={self.robot.com_height_m:.4f})"
        )

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """All parameters as plain data, by section (as written in a TOML file)."""
        out: dict[str, dict[str, Any]] = {}
        for section in ("robot", "gait", "planner", "stabilizer", "simulation"):
            values = dataclasses.asdict(getattr(self, section))
            out[section] = {
                k: [list(row) for row in v] if isinstance(v, tuple) else v
                for k, v in values.items()
            }
        return out


def as_config(value: Any) -> Config:
    """``value`` if it is a :class:`Config`, the built-in defaults for None.

    Raises:
        ConfigError: anything else.
    """
    if value is None:
        return Config()
    if not isinstance(value, Config):
        raise ConfigError(
            f"config={value!r:.60} is not a Config: build one with ezr.Config(), "
            "ezr.robots.config(name) or ezr.load_config(path)"
        )
    return value
