"""The planner's numerics: :class:`PlannerParams` (``[planner]``) and the IAMR modes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal, get_args

from ezr.errors import ConfigError
from ezr.limits import MAX_SHOOTING_ITER, _check_table

__all__ = ["IAMR_MODES", "IamrMode", "PlannerParams"]

IamrMode = Literal["euler", "euler_inertia_rate", "zero", "multibody"]
IAMR_MODES: tuple[str, ...] = get_args(IamrMode)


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
