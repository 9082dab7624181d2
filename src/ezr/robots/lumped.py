"""A floating biped's tree reduced to its pelvis and legs, the rest of the body lumped.

Where only the legs move (the generic leg IK, and the motions it makes), the bodies off
the sole sites' chains ride rigidly on the pelvis: one body with their total mass, CoM
and, for the dynamics, their composite inertia about it stands for them exactly, and
the forward recursions visit the legs' bodies only (the G1's 31 bodies become 14).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ezr.robots.tree import KinematicTree, _forward_into

__all__ = ["legs_only", "moving_bodies"]

_FloatArray = NDArray[np.float64]


def moving_bodies(tree: KinematicTree) -> list[int]:
    """The world, the pelvis and the bodies of the sole sites' chains, parents first."""
    keep = {0, 1}
    for body in tree.site_body:
        b = int(body)
        while b > 1:
            keep.add(b)
            b = int(tree.parent[b])
    return sorted(keep)  # MuJoCo's bodies come parents first


def legs_only(
    tree: KinematicTree, q: _FloatArray, inertia: _FloatArray | None = None
) -> tuple[KinematicTree, _FloatArray | None]:
    """The tree of :func:`moving_bodies`, the others lumped into the pelvis at hinges ``q``.

    The lumped pelvis has the pelvis's and the other bodies' total mass, their CoM (at
    ``q``, in the pelvis's frame) and, given the bodies' ``inertia`` ((nb, 3, 3) about
    their CoMs, body frames), their composite inertia about it. The hinge indices stay the
    full tree's, so a ``q`` or a ``qpos`` row keeps its size.

    Returns:
        The reduced tree, and its bodies' inertias (None without ``inertia``).
    """
    order = moving_bodies(tree)
    keep = set(order)
    nb = tree.parent.shape[0]
    xpos, xmat = np.zeros((nb, 3)), np.zeros((nb, 3, 3))
    _forward_into(
        np.ascontiguousarray(q, dtype=float), *tree[:8], xpos, xmat, np.zeros((nb, 3)),
        np.zeros((nb, 3)), np.empty((3, 3)), np.empty((3, 3)), np.zeros(nb), np.zeros((nb, 3)),
    )  # fmt: skip
    lumped = [b for b in range(1, nb) if b == 1 or b not in keep]
    masses = tree.mass[lumped]
    coms = np.array([xpos[b] + xmat[b] @ tree.ipos[b] for b in lumped])
    mass = float(masses.sum())
    com = masses @ coms / mass  # the pelvis is at the origin, level
    index = {old: new for new, old in enumerate(order)}
    fields = {
        name: np.ascontiguousarray(value[order])
        for name, value in tree._asdict().items()
        if name not in ("site_body", "site_pos")
    }
    fields["parent"] = np.array([index.get(int(tree.parent[b]), 0) for b in order], np.int64)
    fields["mass"][1] = mass
    fields["ipos"][1] = com
    fields["site_body"] = np.array([index[int(b)] for b in tree.site_body], dtype=np.int64)
    fields["site_pos"] = tree.site_pos.copy()
    reduced_inertia = None
    if inertia is not None:
        reduced_inertia = np.ascontiguousarray(inertia[order])
        composite = np.zeros((3, 3))
        for b, m, c in zip(lumped, masses, coms, strict=True):
            d = c - com
            composite += xmat[b] @ inertia[b] @ xmat[b].T + m * (d @ d * np.eye(3) - np.outer(d, d))
        reduced_inertia[1] = composite
    return KinematicTree(**fields), reduced_inertia
