"""How much of each ZMP the other plane's motion moves: the IAMR's interference, measured.

Along a planned walk's single supports, :func:`coupling` evaluates the one-body IAMR in
Cartesian form (:func:`ezr.planning.derivation.derive_cartesian`) on the plan's CoM
motion in the support foot's frame, split exactly by the motion each term carries, since
the IAMR is
``A(p) p̈ + ṗᵀ B(p) ṗ``:

* ``sagittal``: the terms in ``ẍ`` and ``ẋ²`` (the IAMR of the motion with ``ẏ = ÿ = 0``);
* ``lateral``: the terms in ``ÿ`` and ``ẏ²``;
* ``mixed``: the ``ẋ ẏ`` terms (the rest of the planar motion's IAMR);
* ``vertical``: the terms in ``z̈`` or ``ż`` (a varying CoM height; zero at a constant one).

Each part moves the ZMP by ``(ΔX, ΔY) = (−L̇y, L̇x) / (m (g + z̈))`` (the IAMR terms of
(13)). The *interference* (:attr:`Coupling.interference`) is what the other plane puts
into each ZMP: in ``ΔX`` the lateral and mixed parts, in ``ΔY`` the sagittal and mixed
ones. A planner that writes the ZMP equations plane by plane (the IAMR of each plane's
own motion only) leaves exactly that much ZMP error.

The IAMR is the one-body model's, ``w_euler (J ω̇ + ω × J ω) + w_rate J̇ ω`` with the
pattern's inertia update (its ``meta``): the plan's own for ``euler`` and
``euler_inertia_rate``; for a ``zero`` or ``multibody`` plan (whose IAMR is none, or the
whole robot's) ``euler``'s by default, the one-body IAMR of that plan's motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ezr.errors import PatternError
from ezr.pattern import Pattern
from ezr.planning._generated_cartesian import cartesian_iamr
from ezr.planning.dynamics import IAMR_WEIGHTS
from ezr.planning.frames import to_support

__all__ = ["PARTS", "Coupling", "coupling"]

_FloatArray = NDArray[np.float64]

#: The parts of the IAMR by the motion they carry (module docstring).
PARTS = ("sagittal", "lateral", "mixed", "vertical")


@dataclass(frozen=True)
class Coupling:
    """The IAMR of a plan's single supports, split by the motion each term carries.

    Attributes:
        t: (N,) the pattern's sample times [s].
        single: (N,) whether a sample is in single support (the others are NaN below).
        iamr: per part of :data:`PARTS`, (N, 2) its ``(L̇x, L̇y)`` [N·m] in the support
            foot's frame.
        load: (N,) ``m (g + z̈)`` [N].
        weights: the ``(w_euler, w_rate)`` evaluated.
    """

    t: _FloatArray
    single: NDArray[np.bool_]
    iamr: dict[str, _FloatArray]
    load: _FloatArray
    weights: tuple[float, float]

    @property
    def total(self) -> _FloatArray:
        """(N, 2) the whole IAMR ``(L̇x, L̇y)`` [N·m], the sum of the parts."""
        return np.asarray(sum(self.iamr[p] for p in PARTS), dtype=float)

    def zmp_shift(self, part: str) -> _FloatArray:
        """(N, 2) the ZMP shift ``(ΔX, ΔY)`` of one part [m] (:data:`PARTS`, or ``total``)."""
        ld = self.total if part == "total" else self.iamr[part]
        return np.column_stack([-ld[:, 1], ld[:, 0]]) / self.load[:, None]

    @property
    def interference(self) -> _FloatArray:
        """(N, 2) what the other plane's motion puts into ``(ΔX, ΔY)`` [m]."""
        lateral, sagittal, mixed = (self.zmp_shift(p) for p in ("lateral", "sagittal", "mixed"))
        return np.column_stack([lateral[:, 0] + mixed[:, 0], sagittal[:, 1] + mixed[:, 1]])

    def summary(self) -> dict[str, float]:
        """RMS and largest interference and IAMR shift of each ZMP over single support [m].

        Keys ``{x, y}_{interference, iamr}_{rms, max}_m``: ``x`` the sagittal ZMP, ``y``
        the lateral one; ``iamr`` the whole IAMR's shift.
        """
        out = {}
        for name, shift in (("interference", self.interference), ("iamr", self.zmp_shift("total"))):
            values = shift[self.single]
            for axis, label in ((0, "x"), (1, "y")):
                out[f"{label}_{name}_rms_m"] = float(np.sqrt(np.mean(values[:, axis] ** 2)))
                out[f"{label}_{name}_max_m"] = float(np.max(np.abs(values[:, axis])))
        return out


def coupling(pattern: Pattern, weights: tuple[float, float] | None = None) -> Coupling:
    """The IAMR of ``pattern``'s single supports split by plane (module docstring).

    Args:
        pattern: a planned walk (its ``meta`` carries the phases, mass, gravity and inertia).
        weights: ``(w_euler, w_rate)``; by default the pattern's mode's, ``euler``'s for a
            ``zero`` or ``multibody`` plan.

    Raises:
        PatternError: the pattern's meta lacks what the evaluation needs.
    """
    meta = pattern.meta
    try:
        mode, mass, gravity = str(meta["iamr_mode"]), float(meta["mass"]), float(meta["gravity"])
        inertia = np.asarray(meta["inertia_init"], dtype=float).reshape(3, 3)
        phases = [p for p in pattern.phases if p["kind"] == "single"]
    except (KeyError, TypeError, ValueError) as exc:
        raise PatternError(f"pattern meta has no {exc} for the IAMR's coupling") from None
    if weights is None:
        weights = IAMR_WEIGHTS.get(mode, (1.0, 0.0))
        weights = weights if weights != (0.0, 0.0) else IAMR_WEIGHTS["euler"]
    n = pattern.t.shape[0]
    iamr = {part: np.full((n, 2), np.nan) for part in PARTS}
    load = np.full(n, np.nan)
    single = np.zeros(n, dtype=bool)
    dt = float(meta["dt"])
    for phase in phases:
        i0 = round(phase["t_start"] / dt)
        i1 = min(round(phase["t_end"] / dt), n)  # the end sample opens the next phase
        rows = slice(i0, i1)
        single[rows] = True
        p, v, a = _in_support_frame(pattern, rows, phase)
        consts = (*phase["com_init_support"], mass, gravity, inertia[0, 0], inertia[1, 1],
                  inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2], *weights)  # fmt: skip
        parts = _split(p, v, a, consts)
        for part in PARTS:
            iamr[part][rows] = parts[part]
        load[rows] = mass * (gravity + a[:, 2])
    return Coupling(t=pattern.t, single=single, iamr=iamr, load=load, weights=weights)


def _in_support_frame(
    pattern: Pattern, rows: slice, phase: dict
) -> tuple[_FloatArray, _FloatArray, _FloatArray]:
    """The CoM's position, velocity, acceleration relative to the support sole, in its axes."""
    yaw = float(phase.get("sole_yaw", 0.0))
    rel = pattern.com_pos[rows] - np.asarray(phase["sole_center"], dtype=float)
    out = []
    for world in (rel, pattern.com_vel[rows], pattern.com_acc[rows]):
        local = np.array(world, dtype=float)
        local[:, :2] = to_support(yaw, world[:, :2])
        out.append(local)
    return out[0], out[1], out[2]


def _split(
    p: _FloatArray, v: _FloatArray, a: _FloatArray, consts: tuple[float, ...]
) -> dict[str, _FloatArray]:
    """The parts of :data:`PARTS` of the IAMR at states (M, 3) each, (M, 2) each."""
    zero = np.zeros(p.shape[0])

    def ld(vx, vy, vz, ax, ay, az):  # type: ignore[no-untyped-def]
        out = cartesian_iamr(p[:, 0], p[:, 1], p[:, 2], vx, vy, vz, ax, ay, az, *consts)
        return np.column_stack([np.broadcast_to(o, zero.shape) for o in out])

    sagittal = ld(v[:, 0], zero, zero, a[:, 0], zero, zero)
    lateral = ld(zero, v[:, 1], zero, zero, a[:, 1], zero)
    planar = ld(v[:, 0], v[:, 1], zero, a[:, 0], a[:, 1], zero)
    total = ld(v[:, 0], v[:, 1], v[:, 2], a[:, 0], a[:, 1], a[:, 2])
    return {"sagittal": sagittal, "lateral": lateral, "mixed": planar - sagittal - lateral,
            "vertical": total - planar}  # fmt: skip
