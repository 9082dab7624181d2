"""The IAMR in Cartesian form and its split by plane, against plans and the spherical equations."""

from __future__ import annotations

import numpy as np
import pytest

import ezr
from ezr import Config
from ezr.config_file import load_config
from ezr.planning import _generated
from ezr.planning._generated_cartesian import cartesian_iamr
from ezr.planning.coupling import PARTS, coupling
from ezr.planning.derivation import GENERATED_CARTESIAN_PATH, generate_cartesian_source

SEED = 20100503
#: Inertia update of a MARI-3-like body: (x0, y0, z0), m, g, J (xx, yy, zz, xy, xz, yz).
BODY = (0.05, 0.03, 0.55, 40.0, 9.81, 3.83, 3.65, 0.47, 0.01, 0.27, -0.02)
FD_STEP_S = 1e-4


def test_the_generated_cartesian_form_is_up_to_date() -> None:

    committed = GENERATED_CARTESIAN_PATH.read_text(encoding="utf-8")
    assert committed == generate_cartesian_source(), "run python -m ezr.planning.derivation"


def _spherical_iamr(path, weights: tuple[float, float]) -> np.ndarray:  # type: ignore[no-untyped-def]
    """(L̇x, L̇y) at t = 0 of a CoM path ``path(t) -> (3,)`` by the spherical equations,
    θ and φ from the inverse of (3)-(5) and their rates by central differences."""
    h = FD_STEP_S

    def angles(t: float) -> np.ndarray:
        x, y, z = path(t)
        return np.array([np.arctan2(x, np.hypot(y, z)), np.arctan2(y, z)])

    a_m, a_0, a_p = angles(-h), angles(0.0), angles(h)
    rate = (a_p - a_m) / (2 * h)
    accel = (a_p - 2 * a_0 + a_m) / h**2
    z = path(0.0)[2]
    dz = (path(h)[2] - path(-h)[2]) / (2 * h)
    ddz = (path(h)[2] - 2 * z + path(-h)[2]) / h**2
    x0, y0, z0, m, g, *inertia = BODY
    state = (a_0[0], a_0[1], rate[0], rate[1], accel[0], accel[1])
    out = _generated.ss_iamr_vh(*state, z, x0, y0, z0, m, g, *inertia, 0.0, 0.0, *weights,
                                0.0, 0.0, dz, ddz)  # fmt: skip
    return np.array(out[:2])


def _cartesian(p, v, a, weights):  # type: ignore[no-untyped-def]
    return np.array(cartesian_iamr(*p, *v, *a, *BODY, *weights), dtype=float)


@pytest.mark.parametrize("weights", [(1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])
def test_each_part_matches_finite_differences_of_the_spherical_equations(weights) -> None:  # type: ignore[no-untyped-def]
    # A part is the IAMR of the motion with only its rates: its path through the same
    # point carries those rates and accelerations alone; the mixed part is what the
    # planar motion adds to the two planes' own, the vertical what the height adds.
    rng = np.random.default_rng(SEED)
    for _ in range(10):
        p = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.08, 0.08), rng.uniform(0.5, 0.6)])
        v, a = rng.uniform(-0.8, 0.8, 3), rng.uniform(-4.0, 4.0, 3)

        def path(mask, p=p, v=v, a=a):  # type: ignore[no-untyped-def]
            return lambda t: p + mask * v * t + mask * a * t * t / 2

        sag, lat, planar, full = (np.array(m, dtype=float) for m in
                                  ((1, 0, 0), (0, 1, 0), (1, 1, 0), (1, 1, 1)))  # fmt: skip
        spherical = {key: _spherical_iamr(path(mask), weights)
                     for key, mask in (("sag", sag), ("lat", lat), ("planar", planar),
                                       ("full", full))}  # fmt: skip
        cartesian = {key: _cartesian(p, mask * v, mask * a, weights)
                     for key, mask in (("sag", sag), ("lat", lat), ("planar", planar),
                                       ("full", full))}  # fmt: skip
        for key in spherical:
            np.testing.assert_allclose(cartesian[key], spherical[key], rtol=1e-5, atol=1e-6)
        mixed = cartesian["planar"] - cartesian["sag"] - cartesian["lat"]
        mixed_fd = spherical["planar"] - spherical["sag"] - spherical["lat"]
        np.testing.assert_allclose(mixed, mixed_fd, atol=1e-5)


def test_the_parts_are_the_terms_of_a_quadratic_form_in_the_rates() -> None:
    # L̇ = A(p) p̈ + ṗᵀ B(p) ṗ: a plane's own part scales as k² under (ṗ, p̈) -> (k ṗ, k² p̈),
    # and the mixed part is bilinear in ẋ and ẏ.
    p, v, a, w = np.array([0.03, 0.05, 0.55]), np.array([0.4, 0.3, 0.0]), np.zeros(3), (1.0, 0.0)
    sag = _cartesian(p, v * [1, 0, 0], a, w)
    np.testing.assert_allclose(_cartesian(p, 3 * v * [1, 0, 0], a, w), 9 * sag, rtol=1e-12)

    def mixed(vx: float, vy: float) -> np.ndarray:
        return (_cartesian(p, [vx, vy, 0], a, w) - _cartesian(p, [vx, 0, 0], a, w)
                - _cartesian(p, [0, vy, 0], a, w))  # fmt: skip

    np.testing.assert_allclose(mixed(0.8, 0.3), 2 * mixed(0.4, 0.3), rtol=1e-9)
    np.testing.assert_allclose(mixed(0.4, 0.9), 3 * mixed(0.4, 0.3), rtol=1e-9)


@pytest.mark.parametrize(
    "config",
    [
        Config().replace(gait={"steps": 4}),
        Config().replace(planner={"iamr_mode": "euler_inertia_rate"}, gait={"steps": 4}),
        Config().replace(
            gait={"steps": 4, "com_height_profile": "stance_rise", "com_rise_m": 0.005}
        ),
        load_config("examples/walks/arc.toml").replace(planner={"iamr_mode": "euler"}),
    ],
    ids=["euler", "euler_inertia_rate", "stance_rise", "arc"],
)
def test_the_parts_add_up_to_the_plans_own_iamr(config: Config) -> None:
    # On a one-body plan the Cartesian IAMR of its CoM motion is the IAMR it was planned
    # with, turned from the support foot's axes into the world's.
    pattern = ezr.plan(config)
    split = coupling(pattern)
    total = sum(split.iamr[part] for part in PARTS)
    yaw = np.zeros(pattern.t.shape[0])
    dt = pattern.meta["dt"]
    for phase in pattern.phases:
        if phase["kind"] == "single":
            rows = slice(round(phase["t_start"] / dt), round(phase["t_end"] / dt))
            yaw[rows] = phase["sole_yaw"]
    c, s = np.cos(yaw), np.sin(yaw)
    world = np.column_stack([c * total[:, 0] - s * total[:, 1], s * total[:, 0] + c * total[:, 1]])
    single = split.single
    assert single.sum() > 1000
    np.testing.assert_allclose(world[single], pattern.iamr[single], atol=1e-9)
    if config.gait.com_height_profile == "constant":
        assert np.all(split.iamr["vertical"][single] == 0.0)
    else:
        assert np.max(np.abs(split.iamr["vertical"][single])) > 1e-3


def test_a_fast_walk_moves_the_lateral_zmp_by_its_sagittal_motion_far_more() -> None:
    # The interference grows with the sagittal speed: the fast walk's lateral ZMP takes
    # millimetres from its sagittal motion, the default walk's a tenth of one.
    default = coupling(ezr.plan(Config().replace(gait={"steps": 6}))).summary()
    fast = coupling(ezr.plan(load_config("examples/fast.toml").replace(
        planner={"iamr_mode": "euler"}, gait={"steps": 6}))).summary()  # fmt: skip
    assert default["y_interference_rms_m"] < 2e-4 < 1e-3 < fast["y_interference_rms_m"]
    assert fast["y_interference_rms_m"] > 10 * default["y_interference_rms_m"]
    # Yet it is a small share of the whole IAMR's shift of the same ZMP.
    assert fast["y_interference_rms_m"] < 0.3 * fast["y_iamr_rms_m"]
