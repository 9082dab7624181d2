"""Everything a walk needs in one :class:`Config`, and the default gait scaled to a robot."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ezr.errors import ConfigError
from ezr.limits import (
    MAX_SAMPLES,
    MAX_SINGLE_SUPPORT_OMEGA_T,
    MIN_PHASE_SAMPLES,
    MIN_RISE_SAMPLES,
)
from ezr.params.footsteps import FootstepsParams, StepLimits
from ezr.params.gait import GaitParams
from ezr.params.loop import SimulationParams, StabilizerParams
from ezr.params.planner import PlannerParams
from ezr.params.robot import RobotParams

__all__ = ["Config", "as_config", "scaled_gait", "scaled_limits"]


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


def scaled_limits(robot: RobotParams, reference: RobotParams | None = None) -> StepLimits:
    """The default step limits (MARI-3's, :class:`StepLimits`) scaled to another robot.

    The step length and the lateral reach beyond the hips scale with the leg length
    ``L`` (as the stride does in :func:`scaled_gait`); the gap scales with the foot's
    width, and the narrowest stance is the robot's foot width plus that gap (two
    parallel soles just clear of each other); the widest is its hip width plus the
    scaled lateral reach. The yaw limit, an angle, is MARI-3's. The reference is the
    packaged MARI-3 model (the defaults of :class:`RobotParams`).
    """
    ref = RobotParams() if reference is None else reference
    base = StepLimits()
    if robot == ref:
        return base
    s = robot.leg_length_m / ref.leg_length_m
    gap = round(base.min_gap_m * robot.foot_width_m / ref.foot_width_m, 4)
    reach = base.max_width_m - ref.hip_width_m  # lateral reach beyond the hips
    return StepLimits(
        max_length_m=round(base.max_length_m * s, 4),
        min_width_m=round(robot.foot_width_m + gap, 4),
        max_width_m=round(robot.hip_width_m + reach * s, 4),
        max_yaw_deg=base.max_yaw_deg,
        min_gap_m=gap,
    )


@dataclass(frozen=True)
class Config:
    """Everything a walk needs: robot, gait, footsteps, planner, and the closed loop's settings.

    The closed loop's are the stabilizer and the simulation profile. The footsteps
    (``[footsteps]``) choose the footstep plan; the default is ``[gait]``'s straight walk.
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
    footsteps: FootstepsParams = field(default_factory=FootstepsParams)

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
        self._check_height_profile()
        if self.footsteps.walk == "straight":
            # Another walk's steps are its plan's: ezr.planning.footstep_plan counts them.
            self._check_straight_samples()
        if abs(g.zmp_x_m) >= r.foot_length_m / 2:
            raise ConfigError(
                f"zmp_x_m={g.zmp_x_m} is outside the foot: valid is |zmp_x_m| < "
                f"{r.foot_length_m / 2} (half of foot_length_m={r.foot_length_m})"
            )
        reach = abs(g.zmp_x_m) + g.zmp_travel_m / 2
        if reach >= r.foot_length_m / 2:
            raise ConfigError(
                f"zmp_travel_m={g.zmp_travel_m} takes the ZMP outside the foot: valid is "
                f"|zmp_x_m| + zmp_travel_m/2 < {r.foot_length_m / 2} (half of foot_length_m="
                f"{r.foot_length_m}; zmp_x_m={g.zmp_x_m})"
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

    def _check_straight_samples(self) -> None:
        """Refuse a straight walk of more than :data:`~ezr.limits.MAX_SAMPLES` samples."""
        g, dt = self.gait, self.planner.dt_s
        durations = [g.start_s, g.stop_s, *[g.single_support_s] * g.steps]
        durations += [g.double_support_s] * (g.steps - 1)
        samples = sum(round(d / dt) for d in durations) + 1
        if samples > MAX_SAMPLES:
            raise ConfigError(
                f"the walk would have {samples} samples (steps={g.steps}, {sum(durations):g} s "
                f"at dt_s={dt}): at most {MAX_SAMPLES} are allowed; lower steps or the phase "
                "durations, or raise dt_s"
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

    def _check_height_profile(self) -> None:
        """The stance rise within what gravity and the legs allow (``[gait]``)."""
        g, r = self.gait, self.robot
        g.check_rise(g.single_support_s, self.planner.gravity_mps2)
        hip = g.peak_com_height(r.com_height_m) - r.com_above_hip_m
        if hip >= r.leg_length_m:
            raise ConfigError(
                f"com_rise_m={g.com_rise_m} lifts the hips to {hip:.3f} m at mid single "
                f"support, past leg_length_m={r.leg_length_m} (valid: com_rise_m < "
                f"{r.leg_length_m + r.com_above_hip_m - r.com_height_m:.3f} at com_height_m="
                f"{r.com_height_m:.4f})"
            )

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
        for section in ("robot", "gait", "footsteps", "planner", "stabilizer", "simulation"):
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
