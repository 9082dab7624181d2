"""What "fell" and "clean" mean for a simulated walk.

*Fell*: the fall detector stopped the run (:func:`ezr.sim.simulate.simulate`): the torso
tilted past 30° or the CoM sank below 60 % of its planned height. A simulation whose
servos are too stiff for the timestep is not a walk at all but an error
(:mod:`ezr.sim.stability`).

*Clean*: it did not fall, and it walked the way it was planned, which a roboticist would
check by eye — every bound below holds:

* no support foot tilted more than ``tilt_limit_deg`` (the foot rolling over an edge;
  2° by default, ``[sweep] clean_tilt_deg`` in a sweep);
* both feet off the floor for at most :data:`CLEAN_AIRBORNE_S` in all (a walk has no
  flight phase; a robot that bounces or chatters on its soles is not walking);
* no planted foot slid more than :data:`CLEAN_SLIP_M`;
* the CoM travelled the plan's distance to within :data:`CLEAN_DISTANCE_TOL` of it (and
  at least :data:`CLEAN_DISTANCE_MIN_M`): a robot that slides or marks time in place
  has not walked the walk.

The bounds are an order of magnitude above what clean walks measure (the default 10-step
walk: airborne 0 s, slip 1-2 mm, distance within 2 % of the plan; the hardware-like
profile's: slip about 10 mm) and well below what a failing one does (a walk on a floor of
friction 0.001: 2 cm walked of 24 cm, slip 28 cm; a robot on servos too stiff for the
timestep: airborne 1-2 s).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = [
    "CLEAN_AIRBORNE_S",
    "CLEAN_DISTANCE_MIN_M",
    "CLEAN_DISTANCE_TOL",
    "CLEAN_SLIP_M",
    "CLEAN_TILT_DEG",
    "not_clean",
]

#: Default largest support-foot tilt of a clean walk [deg].
CLEAN_TILT_DEG = 2.0
#: Longest total time with both feet off the floor in a clean walk [s].
CLEAN_AIRBORNE_S = 0.05
#: Largest slip of a planted foot in a clean walk [m].
CLEAN_SLIP_M = 0.02
#: A clean walk's CoM travel differs from the plan's by at most this share of it …
CLEAN_DISTANCE_TOL = 0.25
#: … or by this much, whichever is larger [m].
CLEAN_DISTANCE_MIN_M = 0.02


def not_clean(metrics: Mapping[str, Any], tilt_limit_deg: float = CLEAN_TILT_DEG) -> str | None:
    """Why a walk is not clean, or None for a clean one (see the module docstring).

    Args:
        metrics: :meth:`ezr.sim.result.SimulationResult.metrics` of the walk.
        tilt_limit_deg: the largest support-foot tilt allowed [deg].

    Returns:
        The first bound broken, in words with the measured value, or None.
    """
    if metrics.get("fell"):
        return f"fell at t={metrics.get('fall_time_s')} s"
    tilt = metrics.get("foot_tilt_max_deg")
    if tilt is None:
        return "support foot tilt unknown"
    if tilt > tilt_limit_deg:
        return f"support foot tilted {tilt:.2f}° > {tilt_limit_deg:g}°"
    airborne = metrics.get("airborne_s") or 0.0
    if airborne > CLEAN_AIRBORNE_S:
        return f"both feet off the floor for {airborne:.3f} s > {CLEAN_AIRBORNE_S:g} s"
    slip = metrics.get("slip_max_m") or 0.0
    if slip > CLEAN_SLIP_M:
        return f"a planted foot slid {slip * 1e3:.1f} mm > {CLEAN_SLIP_M * 1e3:g} mm"
    walked, planned = metrics.get("distance_m"), metrics.get("planned_distance_m")
    if walked is None or planned is None:
        return "distance walked unknown"
    tolerance = max(CLEAN_DISTANCE_TOL * abs(planned), CLEAN_DISTANCE_MIN_M)
    if abs(walked - planned) > tolerance:
        return f"walked {walked:.3f} m of the plan's {planned:.3f} m"
    return None
