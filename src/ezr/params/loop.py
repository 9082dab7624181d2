"""Parameters of the closed loop: the stabilizer's gains and the simulation profile.

Sections ``[stabilizer]`` and ``[simulation]`` of a configuration file. The documentation's
stabilizer page gives the reason for each default gain.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal, get_args

from ezr.errors import ConfigError
from ezr.limits import _check_table

__all__ = [
    "PROFILES",
    "STABILIZERS",
    "ProfileName",
    "SimulationParams",
    "StabilizerName",
    "StabilizerParams",
]

StabilizerName = Literal["none", "dcm"]
STABILIZERS: tuple[str, ...] = get_args(StabilizerName)
ProfileName = Literal["ideal", "hardware"]
PROFILES: tuple[str, ...] = get_args(ProfileName)


@dataclass(frozen=True)
class StabilizerParams:
    """The DCM stabilizer (:mod:`ezr.control.dcm`) and its estimator.

    Attributes:
        type: ``none`` (open-loop playback, the paper's) or ``dcm``.
        dcm_gain_per_s: rate ``k`` at which a DCM error decays, ``ė = -k e`` [1/s]; the
            corrected ZMP is ``p_ref + (1 + k/ω) e`` with ``ω = sqrt(g/z_c)``.
        dcm_integral_gain_per_s: gain of the DCM error's integral on the corrected ZMP
            [1/s] (removes a steady offset such as a mass error).
        zmp_margin_m: the corrected ZMP is kept this far inside the support polygon [m].
        max_com_offset_m: the largest horizontal CoM correction [m].
        ankle_damping_nms_per_rad: foot damping control's ``D``: ankle angle rate per
            ankle torque error, ``δθ̇ = Δτ / D - δθ / T`` [N·m·s/rad].
        ankle_recovery_s: its ``T``: how fast the ankle offset returns to the plan [s].
        double_support_damping_scale: foot damping's ``D`` in double support is ``D``
            times this (1: the same; larger is softer, 1e6 about none).
        max_ankle_offset_rad: the largest ankle offset of foot damping and levelling [rad].
        swing_level_gain_per_s: rate ``k`` at which a foot off the floor is turned level,
            ``δθ̇ = -k θ`` with ``θ`` its sole's measured tilt [1/s]; 0: its ankle offset
            decays to the plan's instead.
        force_gain_m_per_ns: foot force difference control in double support: leg length
            difference rate per normal force difference error [m/(N·s)].
        force_recovery_s: how fast the leg length difference and the swing-height
            correction return to the plan [s].
        swing_gain_per_s: rate at which the swing sole's height above the support sole's
            plane is brought to the plan's in single support [1/s].
        landing_clearance_m: the swing sole is held this much above its planned height
            during single support (it lands this much later, in double support, instead
            of touching the floor before the single support ends) [m]; before a double
            support shorter than 0.2 s, its share (:func:`ezr.control.dcm.landing_clearance`).
        landing_speed_mps: after touch-down the swing-height correction is let down onto
            the floor (time constant 20 ms) at most this fast [m/s]: the 1 cm a push's
            roll leaves would otherwise push the landed leg 4 mm into the floor within
            10 ms and throw the robot off the floor.
        max_height_offset_m: the largest foot height correction [m].
        observer_bandwidth_hz: bandwidth of the CoM velocity observer (the kinematic CoM
            corrects the accelerometer's integration) [Hz].
        external_force_s: time constant of the observer's estimate of an external
            horizontal force (a push): what the IMU's accelerometer reads beyond the
            floor's forces on the feet (from the F/T sensors), low-pass filtered [s]; 0:
            the accelerometer alone drives the observer.
        attitude_filter_s: time constant of the complementary filter on the pelvis's
            orientation (the gyro's integral pulled toward the IMU's quaternion) [s]; 0:
            the IMU's quaternion as it is.
        com_calibration_s: how long the robot's CoM offset against the controller's model
            is measured in the first double support, from 0.2 s on
            (:mod:`ezr.control.calibration`) [s]; after it the feed-forward torques and
            the load split are the calibrated model's. 0: not measured.
        contact_ratio: a foot is in contact while its F/T sensor carries more than this
            share of the robot's weight.
        step_max_m: the largest footstep adjustment forward, backward and outward [m];
            0 turns footstep adjustment off.
        step_inward_m: the largest footstep adjustment toward the support foot [m].
        step_deadband_m: the DCM error at touch-down left to the ankles before the
            landing foot moves [m].
        step_ankle_share: the share of the sole (from the planned ZMP to the edge less
            ``zmp_margin_m``) counted on for the ankles before stepping.
        step_freeze_s: the landing spot is fixed this long before touch-down [s].
        landing_follow: the share of a landed foot's position error (its estimated sole
            center against the plan's, adjustments included) that the plan is shifted by,
            as a footstep adjustment there would have shifted it, at touch-down and again
            when the foot takes the support (it settles in between); 0 (the default): the
            plan stays where it was planned.
        landing_return: the share of the plan's shift (the footstep adjustments and
            followed landings so far) each step gives back: the landing foot aims that
            much closer to its planned spot, so the walk steers back onto its planned
            path; 0 (the default): the shift stays.
        step_hold_s: step timing (:mod:`ezr.control.step_timing`): a single support whose
            DCM error toward the support foot's outside asks a landing more than
            ``step_hold_margin_m`` past ``step_inward_m`` toward the support foot is held
            this much longer, once [s]; 0 turns step timing off.
        step_hold_margin_m: how far past ``step_inward_m`` that landing must be [m].
        step_filter_s: time constant of the low-pass filter on the adjustment (the DCM
            estimate's noise, multiplied by up to ``e^{ω t}``, would shake the foot) [s].
        feedforward: add the plan's inverse-dynamics joint torques to the servo targets
            as offsets ``τ / kp`` (:mod:`ezr.control.feedforward`); on by default (off in
            the G1's registry entry, which falls with it).
        pelvis_gain_per_s: pelvis inclination control for soft servos
            (:mod:`ezr.control.soft_servos`): the pelvis's measured roll and pitch are
            integrated at this rate into the support legs' hip roll and pitch targets
            [1/s]; 0 (the default) turns it off.
        max_pelvis_offset_rad: the largest hip offset of pelvis inclination control [rad].
        swing_pitch_share: the swing leg's hip pitch target is turned back by this share
            of the pelvis's measured pitch (:mod:`ezr.control.soft_servos`), so that on a
            pelvis pitched by a push the swing foot still goes where the plan puts it in
            the world; 0 (the default) turns it off.
        load_split_gain: double support's load split by joint torques for soft servos
            (:mod:`ezr.control.soft_servos`): the share of the difference between the
            corrected ZMP's split of the weight between the feet and the plan's that the
            servos are given as torque offsets; 0 (the default) turns it off.
        load_feedback_gain: the same on the measured error of the left foot's load.
        heading_max_rad: heading keeping (:mod:`ezr.control.heading`): the swing foot is
            turned back by the pelvis's heading error at lift-off, at most this much [rad];
            0 (the default) turns heading keeping off: the IK takes the plan's
            headings (measured after pushes, docs: stabilizer, keeping did not bring the
            heading closer; benchmarks/results/walks.md).
    """

    type: StabilizerName = "none"
    dcm_gain_per_s: float = 2.0
    dcm_integral_gain_per_s: float = 0.0
    zmp_margin_m: float = 0.015
    max_com_offset_m: float = 0.01
    ankle_damping_nms_per_rad: float = 150.0
    ankle_recovery_s: float = 0.2
    double_support_damping_scale: float = 1.0
    max_ankle_offset_rad: float = 0.1
    swing_level_gain_per_s: float = 15.0
    force_gain_m_per_ns: float = 1e-4
    force_recovery_s: float = 0.5
    swing_gain_per_s: float = 50.0
    landing_clearance_m: float = 0.002
    landing_speed_mps: float = 0.1
    max_height_offset_m: float = 0.02
    observer_bandwidth_hz: float = 10.0
    external_force_s: float = 0.01
    attitude_filter_s: float = 0.0
    com_calibration_s: float = 0.0
    contact_ratio: float = 0.05
    step_max_m: float = 0.18
    step_inward_m: float = 0.02
    step_deadband_m: float = 0.02
    step_ankle_share: float = 0.5
    step_freeze_s: float = 0.1
    step_filter_s: float = 0.005
    step_hold_s: float = 0.4
    step_hold_margin_m: float = 0.1
    landing_follow: float = 0.0
    landing_return: float = 0.0
    feedforward: bool = True
    pelvis_gain_per_s: float = 0.0
    max_pelvis_offset_rad: float = 0.2
    swing_pitch_share: float = 0.0
    load_split_gain: float = 0.0
    load_feedback_gain: float = 0.0
    heading_max_rad: float = 0.0

    #: Valid range ``[low, high]`` of each field, checked in field order.
    _RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "dcm_gain_per_s": (0.0, 200.0),
        "dcm_integral_gain_per_s": (0.0, 100.0),
        "zmp_margin_m": (0.0, 0.2),
        "max_com_offset_m": (0.0, 0.5),
        "ankle_damping_nms_per_rad": (1e-3, 1e6),
        "ankle_recovery_s": (1e-3, 100.0),
        "double_support_damping_scale": (0.01, 1e6),
        "max_ankle_offset_rad": (0.0, 0.5),
        "swing_level_gain_per_s": (0.0, 500.0),
        "force_gain_m_per_ns": (0.0, 1e-2),
        "force_recovery_s": (1e-3, 100.0),
        "swing_gain_per_s": (0.0, 500.0),
        "landing_clearance_m": (0.0, 0.05),
        "landing_speed_mps": (1e-3, 100.0),
        "max_height_offset_m": (0.0, 0.1),
        "observer_bandwidth_hz": (0.1, 100.0),
        "external_force_s": (0.0, 1.0),
        "attitude_filter_s": (0.0, 100.0),
        "com_calibration_s": (0.0, 10.0),
        "contact_ratio": (0.001, 0.5),
        "step_max_m": (0.0, 0.3),
        "step_inward_m": (0.0, 0.3),
        "step_deadband_m": (0.0, 1.0),
        "step_ankle_share": (0.0, 1.0),
        "step_freeze_s": (0.0, 1.0),
        "step_filter_s": (1e-3, 1.0),
        "step_hold_s": (0.0, 2.0),
        "step_hold_margin_m": (0.0, 1.0),
        "landing_follow": (0.0, 1.0),
        "landing_return": (0.0, 1.0),
        "pelvis_gain_per_s": (0.0, 200.0),
        "max_pelvis_offset_rad": (0.0, 0.5),
        "swing_pitch_share": (0.0, 1.0),
        "load_split_gain": (0.0, 3.0),
        "load_feedback_gain": (0.0, 3.0),
        "heading_max_rad": (0.0, 1.0),
    }
    _CHOICES: ClassVar[dict[str, tuple[Any, ...]]] = {"type": STABILIZERS}

    @property
    def step_inward_limit_m(self) -> float:
        """The largest footstep adjustment toward the support foot the stabilizer makes [m].

        ``step_inward_m``, at most ``step_max_m``.
        """
        return min(self.step_inward_m, self.step_max_m)

    def __post_init__(self) -> None:
        if self.type not in self._CHOICES["type"]:
            raise ConfigError(
                f"[stabilizer] type={self.type!r} is not valid: use one of {', '.join(STABILIZERS)}"
            )
        _check_table(self, self._RANGES)
        if 0.0 < self.step_hold_s < 0.001:
            raise ConfigError(
                f"[stabilizer] step_hold_s={self.step_hold_s} is shorter than the 1 ms "
                "control tick: use 0 (step timing off) or at least 0.001 s"
            )
        if not isinstance(self.feedforward, bool):
            raise ConfigError(
                f"[stabilizer] feedforward={self.feedforward!r} must be true or false"
            )


@dataclass(frozen=True)
class SimulationParams:
    """How the simulated robot differs from the planning model (:mod:`ezr.sim.profile`).

    Attributes:
        profile: ``ideal`` (the model as planned, stiff servos, exact sensors) or
            ``hardware`` (softer servos, friction, sensor delay and noise, mass and CoM
            errors, softer feet).
        seed: seed of the profile's random draws (noise, mass and CoM errors): the same
            seed gives bit-identical runs.
    """

    profile: ProfileName = "ideal"
    seed: int = 0

    #: Valid range ``[low, high]`` of each field.
    _RANGES: ClassVar[dict[str, tuple[float, float]]] = {"seed": (0, 2**32 - 1)}
    _CHOICES: ClassVar[dict[str, tuple[Any, ...]]] = {"profile": PROFILES}

    def __post_init__(self) -> None:
        if self.profile not in self._CHOICES["profile"]:
            raise ConfigError(
                f"[simulation] profile={self.profile!r} is not valid: use one of "
                f"{', '.join(PROFILES)}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ConfigError(f"[simulation] seed={self.seed!r} must be an integer")
        low, high = self._RANGES["seed"]
        if not low <= self.seed <= high:
            raise ConfigError(f"[simulation] seed={self.seed} is out of range: valid is [0, 2**32)")
