"""Toe-off and heel strike: soles that roll about their toe and heel edges.

With ``[gait] toe_off_deg`` the trailing sole's heel rises through the double support
before each step: the sole pitches toe down about its toe edge, which stays on the floor,
to ``toe_off_deg`` at lift-off, and the swing starts from there. With ``heel_strike_deg``
the swing ends on the landing sole's heel edge, toe up by that angle, and the sole rolls
flat about that edge through the double support after. The swing blends the pitch with
the same smoothstep as its travel, so the toe clears the floor as the foot leaves and the
heel as it comes down. The rolls use the smoothstep too: zero rate at both ends.

A rolled sole's pitch ``β`` (toe down positive) puts its center at
``flat + sign(β) (l/2)(1 − cos β) ĥ + (l/2)|sin β| ẑ`` for the sole length ``l`` and
heading ``ĥ``: the toe edge (β > 0) or the heel edge (β < 0) where the flat sole's is. A
foot on an edge supports on that edge only (:func:`contact_corners`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.params import Config, GaitParams
from ezr.planning.footsteps import StepDesign
from ezr.planning.swing import smoothstep

__all__ = [
    "EDGE_LIFT_M",
    "MIN_ROLL_SAMPLES",
    "SoleRoll",
    "contact_corners",
    "lift_off_pitch",
    "roll_in",
    "rolled_sole",
]

#: A sole stands on an edge once its other end is this far above the floor [m].
EDGE_LIFT_M = 1e-3
#: The fewest samples a heel lift takes; a step with less room lifts off flat.
MIN_ROLL_SAMPLES = 10


def lift_off_pitch(gait: GaitParams) -> tuple[float, float]:
    """The swing's pitch at lift-off and at touch-down [rad] (toe down positive)."""
    return float(np.radians(gait.toe_off_deg)), -float(np.radians(gait.heel_strike_deg))


def rolled_sole(
    flat: ArrayLike, yaw: ArrayLike, pitch: ArrayLike, half_length: float
) -> NDArray[np.float64]:
    """(N, 3) centers of soles rolled by ``pitch`` about the toe or heel edge of ``flat``.

    Args:
        flat: (3,) or (N, 3) the flat sole's center, world [m].
        yaw: () or (N,) its heading [rad].
        pitch: (N,) the pitch, toe down positive [rad]: about the toe edge if positive,
            the heel edge if negative.
        half_length: half the sole's length [m].
    """
    beta = np.asarray(pitch, dtype=float).ravel()
    psi = np.broadcast_to(np.asarray(yaw, dtype=float), beta.shape)
    out = np.array(np.broadcast_to(np.asarray(flat, dtype=float), (beta.size, 3)))
    forward = np.sign(beta) * half_length * (1.0 - np.cos(beta))
    out[:, 0] += forward * np.cos(psi)
    out[:, 1] += forward * np.sin(psi)
    out[:, 2] += half_length * np.abs(np.sin(beta))
    return out


def roll_in(samples: int, start: float, end: float) -> NDArray[np.float64]:
    """(samples,) a pitch going from ``start`` by smoothstep toward ``end`` [rad].

    ``end`` is not reached: the sample after the last has it.
    """
    s = smoothstep(np.arange(samples) / samples)[0]
    return start + (end - start) * s


def contact_corners(
    boxes: NDArray[np.float64], pitch: NDArray[np.float64], length: float
) -> NDArray[np.float64]:
    """The sole boxes (M, 4, 2) reduced to the edge a pitched sole stands on.

    A sole whose raised end is more than :data:`EDGE_LIFT_M` above the floor supports on
    its toe edge (pitch > 0) or heel edge (pitch < 0) only: that edge's two corners, each
    given twice. The corners are counter-clockwise from the rear right, as
    :func:`ezr.planning.support_polygon.sole_boxes` writes them.
    """
    out = boxes.copy()
    lifted = length * np.abs(np.sin(pitch)) > EDGE_LIFT_M
    toe = lifted & (pitch > 0)
    heel = lifted & (pitch < 0)
    # corners: 0 rear right, 1 front right, 2 front left, 3 rear left.
    out[toe, 0], out[toe, 3] = boxes[toe, 1], boxes[toe, 2]
    out[heel, 1], out[heel, 2] = boxes[heel, 0], boxes[heel, 3]
    return out


class SoleRoll:
    """Toe-off and heel strike written into a walk's sampled feet (:mod:`ezr.planning.planner`).

    The heel rises only once the double support's ZMP path (from where the last single
    support left the ZMP to where the next one takes it) has passed the trailing sole's
    toe edge for good, since a sole on its toe edge carries nothing behind it: over the
    rest of the double support, at most ``double_support_s``. Likewise a landed sole rolls
    flat before that path passes its heel edge. A step whose path leaves less room than
    :data:`MIN_ROLL_SAMPLES` samples lifts off (or lands) flat: the first step from
    standing, whose ZMP moves sideways onto the support foot, lifts off flat. The swing
    turns the sole from its lift-off pitch to its touch-down pitch by a smoothstep between
    the end of its rise and the start of its descent (``swing_rise_s``), so it leaves and
    lands at those pitches.
    """

    def __init__(
        self,
        config: Config,
        n: int,
        ends: tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]],
        doubles: list[int],
    ) -> None:
        gait, dt = config.gait, config.planner.dt_s
        self.off, self.strike = lift_off_pitch(gait)
        self.on = bool(self.off or self.strike)
        self.half = config.robot.foot_length_m / 2
        self.window = round(gait.double_support_s / dt)
        self.rise_s, self.dt = gait.swing_rise_s, dt
        self.arrive, self.leave = ends
        self.pitch = {"left": np.zeros(n), "right": np.zeros(n)}
        self.landed: tuple[str, float] | None = None  # the foot that landed, its yaw
        self.lift = 0  # the heel lift's samples before the current step
        self.doubles = doubles  # every double support's samples, the start's first
        self.down = 0  # the landed sole's samples to roll flat in

    def swing_ends(self, d: StepDesign) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The swing's start and end: on the toe at lift-off, on the heel at touch-down."""
        start, end = np.asarray(d.swing_from_world), np.asarray(d.swing_to_world)
        if not self.on:
            return start, end
        k = d.index
        self.lift = self._room(k, start, d.swing_from_yaw, 1.0) if self.off else 0
        self.down = self._room(k + 1, end, d.swing_to_yaw, -1.0) if self.strike else 0
        lift = rolled_sole(start, d.swing_from_yaw, [self.off if self.lift else 0.0], self.half)
        land = rolled_sole(end, d.swing_to_yaw, [self.strike if self.down else 0.0], self.half)
        return lift[0], land[0]

    def _room(self, k: int, flat: NDArray[np.float64], yaw: float, edge: float) -> int:
        """The samples of double support ``k`` a sole can stand on an edge in (0: too few).

        ``edge`` 1: the toe edge, which the ZMP path must have passed (the last samples);
        -1: the heel edge, which it must not have passed yet (the first samples).
        """
        length = self.doubles[k]
        s = smoothstep(np.arange(length) / max(length, 1))[0][:, None]
        path = self.leave[k] + s * (self.arrive[k + 1] - self.leave[k])
        heading = np.array([np.cos(yaw), np.sin(yaw)])
        ahead = (path - (flat[:2] + edge * self.half * heading)) @ heading >= 0.0
        if edge > 0:
            behind = np.flatnonzero(~ahead)
            samples = length if behind.size == 0 else length - 1 - int(behind[-1])
        else:
            passed = np.flatnonzero(ahead)
            samples = length if passed.size == 0 else int(passed[0])
        samples = min(samples, self.window)
        return samples if samples >= MIN_ROLL_SAMPLES else 0

    def swing(
        self, feet: dict[str, NDArray[np.float64]], side: str, d: StepDesign, i0: int, m: int
    ) -> None:
        """The swing's pitch, and the heel lift of the double support before it."""
        if not self.on:
            return
        off = self.off if self.lift else 0.0
        strike = self.strike if self.down else 0.0
        rise = min(self.rise_s / (m * self.dt), 0.5)
        s = np.clip((np.arange(m) / m - rise) / max(1.0 - 2.0 * rise, 1e-9), 0.0, 1.0)
        self.pitch[side][i0 : i0 + m] = off + (strike - off) * smoothstep(s)[0]
        if self.lift:
            w = self.lift
            lift = roll_in(w, 0.0, off)
            self.pitch[side][i0 - w : i0] = lift
            feet[side][i0 - w : i0] = rolled_sole(
                d.swing_from_world, d.swing_from_yaw, lift, self.half
            )
        self.landed = (side, d.swing_to_yaw) if self.down else None

    def flatten(self, feet: dict[str, NDArray[np.float64]], i0: int) -> None:
        """The double support from ``i0``: the landed foot rolls flat about its heel."""
        if not self.on or self.landed is None:
            return
        side, yaw = self.landed
        w = self.down
        down = roll_in(w, self.strike, 0.0)
        self.pitch[side][i0 : i0 + w] = down
        feet[side][i0 : i0 + w] = rolled_sole(feet[side][i0], yaw, down, self.half)
        self.landed = None

    def pitches(self) -> NDArray[np.float64] | None:
        """(N, 2) left and right sole pitches [rad], None on flat feet."""
        return np.column_stack([self.pitch["left"], self.pitch["right"]]) if self.on else None
