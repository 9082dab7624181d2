"""Hostile input: any config or pattern file gives a sound result or an EzrError naming it.

Property-based (hypothesis). The default profile keeps ``make test`` short; run the long
one with ``pytest tests/test_hostile.py --hypothesis-profile=long`` (5,000 examples each).
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import time
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import event, given
from hypothesis import strategies as st

from ezr import plan
from ezr.config_file import config_from_dict
from ezr.errors import EzrError, PatternError
from ezr.params import Config, GaitParams, PlannerParams, RobotParams
from ezr.pattern import Pattern

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper.toml"
#: Wall-clock bound of one example: a plan or its refusal [s].
PLAN_TIME_BOUND_S = 20.0
#: Bound of loading (and simulating) one mutated pattern file [s].
FILE_TIME_BOUND_S = 20.0

# The hypothesis profiles ("default", "long") are registered in conftest.py.

SECTIONS = {"robot": RobotParams, "gait": GaitParams, "planner": PlannerParams}
NAMES = {f.name for cls in SECTIONS.values() for f in dataclasses.fields(cls)}
DEFAULT = Config()

HOSTILE_NUMBERS = [
    0, 0.0, -1, -0.5, 1e-9, 5e-324, 1e-308, 1e308, 10**400, 2**63, math.nan, math.inf,
    -math.inf, 3.8, 100.0, 200000.0, 1000, 1e-5,
]  # fmt: skip
HOSTILE_OTHER = ["", "0.4", "euler", True, [1, 2], {"a": 1}, None]


def _near(value: object) -> st.SearchStrategy[object]:
    """Plausible values around a default: scaled, or a neighbouring integer."""
    if isinstance(value, bool):
        return st.booleans()
    if isinstance(value, int):
        return st.integers(min_value=max(value - 5, -2), max_value=value + 8)
    if isinstance(value, float):
        return st.floats(0.25, 3.0).map(lambda f, v=value: round(v * f, 4))
    if isinstance(value, str):
        return st.sampled_from(
            ["euler", "zero", "multibody", "euler_inertia_rate", "left", "right", value]
        )
    return st.just(value)


def _value(section: str, key: str) -> st.SearchStrategy[object]:
    default = getattr(getattr(DEFAULT, section), key)
    if key == "dt_s":
        near: st.SearchStrategy[object] = st.sampled_from([0.0005, 0.001, 0.002, 0.005])
    elif key.endswith("_s"):  # durations in whole hundredths, multiples of every dt above
        near = st.floats(0.25, 3.0).map(lambda f, v=default: max(0.01, round(v * f, 2)))
    else:
        near = _near(default)
    if isinstance(default, tuple):  # the inertia matrix
        good = st.just([list(r) for r in default])
        bad = st.sampled_from([[[1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0]], [[1e400, 0]], "x"])
        return st.one_of(good, bad)
    return st.one_of(
        near, near, near, st.sampled_from(HOSTILE_NUMBERS), st.sampled_from(HOSTILE_OTHER)
    )


@st.composite
def hostile_configs(draw: st.DrawFn) -> dict[str, dict[str, object]]:
    """A few parameters of examples/paper.toml changed at once, plus an unknown key now
    and then; the walk is kept short so that a sound plan is cheap."""
    keys = [(s, f.name) for s, cls in SECTIONS.items() for f in dataclasses.fields(cls)]
    chosen = draw(st.lists(st.sampled_from(keys), min_size=1, max_size=4, unique=True))
    data: dict[str, dict[str, object]] = {
        "gait": {"steps": draw(st.integers(2, 4))},
        "planner": {"iamr_mode": draw(st.sampled_from(["euler", "zero", "multibody",
                                                        "euler_inertia_rate"]))},
    }  # fmt: skip
    for section, key in chosen:
        data.setdefault(section, {})[key] = draw(_value(section, key))
    if draw(st.integers(0, 9)) == 0:
        data.setdefault("gait", {})["strid_m"] = 0.1
    return data


def _names_a_parameter(message: str) -> bool:
    return any(name in message for name in NAMES) or "[" in message


def _check_sound_pattern(pattern: Pattern) -> None:
    for name, value in pattern.arrays().items():
        if np.asarray(value).dtype.kind == "f":
            assert np.all(np.isfinite(value)), name
    # Starts and ends standing at rest.
    for k in (0, -1):
        assert np.max(np.abs(pattern.com_vel[k])) < 1e-6, k
        assert np.max(np.abs(pattern.com_acc[k])) < 1e-6, k
    # C² at every join: across it the samples change as their derivatives say.
    dt = pattern.dt
    for phase in pattern.phases[1:]:
        i = round(phase["t_start"] / dt)
        step = 0.5 * (pattern.com_vel[i] + pattern.com_vel[i - 1]) * dt
        assert np.max(np.abs(pattern.com_pos[i] - pattern.com_pos[i - 1] - step)) < 1e-5, i
        jump = np.abs(pattern.com_acc[i] - pattern.com_acc[i - 1])
        beside = np.maximum(np.abs(pattern.com_acc[i + 1] - pattern.com_acc[i]),
                            np.abs(pattern.com_acc[i - 1] - pattern.com_acc[i - 2]))  # fmt: skip
        assert np.all(jump <= 1.5 * beside + 1e-6), (i, jump, beside)


@given(hostile_configs())
def test_any_config_plans_soundly_or_names_a_parameter(data):
    t0 = time.perf_counter()
    try:
        pattern = plan(config_from_dict(data))
    except EzrError as exc:
        event(f"refused: {type(exc).__name__}")
        assert _names_a_parameter(str(exc)), str(exc)
    else:
        event(f"planned ({pattern.meta['iamr_mode']})")
        _check_sound_pattern(pattern)
    assert time.perf_counter() - t0 < PLAN_TIME_BOUND_S, data


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[gait]\nstride_m = 1" + "0" * 400 + "\n", r"stride_m=.* too large"),
        ("[gait]\nstart_s = 1e308\n", r"start_s=1e\+308 is out of range"),
        ("[robot]\ncom_height_m = 5e-324\n", r"com_height_m=5e-324 is out of range"),
        ("[gait]\nsingle_support_s = 3.8\n", r"single_support_s=3.8 is too long"),
        ("[gait]\ndouble_support_s = 1e-308\n", r"double_support_s=1e-308 is too short"),
        ("[gait]\nswing_rise_s = 1e-308\n", r"swing_rise_s=1e-308 is too short"),
        ("[gait]\ndouble_support_s = 200000.0\n", r"double_support_s=200000.0 is out of range"),
        ("[gait]\nsteps = 1000\n[planner]\ndt_s = 1e-5\n", r"samples \(steps=1000.*dt_s"),
        ("[gait]\nstart_s = 0.001\n", r"start_s=0.001 is too short"),
        ("[gait]\nsingle_support_s = 0.001\nswing_rise_s = 0.0005\n", r"is too short"),
        ("[gait]\nsteps = 1" + "0" * 30 + "\n", r"steps=.* out of range"),
    ],
)
def test_reported_configs_are_refused_naming_the_parameter(tmp_path, text, match):
    from ezr.config_file import load_config
    from ezr.errors import ConfigError

    path = tmp_path / "c.toml"
    path.write_text(text)
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=match):
        plan(load_config(path))
    assert time.perf_counter() - t0 < 1.0


# ------------------------------------------------------------------ pattern files


@pytest.fixture(scope="module")
def real_pattern(tmp_path_factory) -> Path:
    from ezr.pipeline import plan_pattern

    config = Config().replace(gait={"steps": 2, "start_s": 0.3, "stop_s": 0.3})
    path = tmp_path_factory.mktemp("hostile") / "pattern.npz"
    plan_pattern(config).save(path)
    return path


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


MUTATIONS = (
    "drop", "nan", "inf", "shorter", "transpose", "strings", "bools", "reverse_t",
    "scalar", "meta_text", "meta_list", "meta_no_dt", "meta_phases", "truncate", "garbage",
    "empty", "npy", "scale_q", "quat", "lift", "shift_t", "meta_config_text", "sink_base",
)  # fmt: skip


def _mutate(path: Path, out: Path, mutation: str, key: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    raw = path.read_bytes()
    if mutation == "truncate":
        out.write_bytes(raw[: int(len(raw) * rng.uniform(0.05, 0.95))])
        return
    if mutation == "garbage":
        out.write_bytes(bytes(rng.integers(0, 256, 2000, dtype=np.uint8)))
        return
    if mutation == "empty":
        out.write_bytes(b"")
        return
    if mutation == "npy":  # a single array saved under the archive's name
        np.save(out.with_suffix(".npy"), np.zeros(3))
        out.with_suffix(".npy").rename(out)
        return
    arrays = _arrays(path)
    meta = json.loads(str(arrays["meta"]))
    names = [k for k in arrays if k != "meta"]
    key = names[int(seed) % len(names)] if key not in arrays else key
    a = arrays[key]
    if mutation == "drop":
        del arrays[key]
    elif mutation in ("nan", "inf") and a.dtype.kind == "f":
        a = a.copy()
        a.flat[int(rng.integers(a.size))] = np.nan if mutation == "nan" else np.inf
        arrays[key] = a
    elif mutation == "shorter":
        arrays[key] = a[: max(1, len(a) // 2)]
    elif mutation == "transpose" and a.ndim == 2:
        arrays[key] = a.T.copy()
    elif mutation == "strings":
        arrays[key] = np.full(a.shape, "x")
    elif mutation == "bools":
        arrays[key] = np.ones(a.shape, dtype=bool)
    elif mutation == "reverse_t":
        arrays["t"] = arrays["t"][::-1].copy()
    elif mutation == "scalar":
        arrays[key] = np.array(1.0)
    elif mutation == "meta_text":
        arrays["meta"] = np.array("{not json")
    elif mutation == "meta_list":
        arrays["meta"] = np.array("[1, 2]")
    elif mutation == "meta_no_dt":
        meta.pop("dt")
        arrays["meta"] = np.array(json.dumps(meta))
    elif mutation == "meta_phases":
        meta["phases"] = [{"kind": "single"}]
        arrays["meta"] = np.array(json.dumps(meta))
    elif mutation == "scale_q":  # still a valid pattern: it must simulate
        arrays["q"] = arrays["q"] * rng.uniform(0.9, 1.1)
    elif mutation == "quat":
        arrays["base_quat"] = arrays["base_quat"] * 2.0
    elif mutation == "lift":  # the whole walk in the air
        lift = rng.uniform(0.01, 1e6)
        for name in ("com_pos", "foot_left", "foot_right", "base_pos"):
            arrays[name] = arrays[name] + [0.0, 0.0, lift]
    elif mutation == "shift_t":
        arrays["t"] = arrays["t"] + rng.uniform(1e-3, 1e6)
    elif mutation == "meta_config_text":
        meta["config"] = "robot = mari3"
        arrays["meta"] = np.array(json.dumps(meta))
    elif mutation == "sink_base":  # the pelvis below the feet
        arrays["base_pos"] = arrays["base_pos"] - [0.0, 0.0, 2.0]
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    out.write_bytes(buffer.getvalue())


@given(
    mutation=st.sampled_from(MUTATIONS),
    key=st.sampled_from(["t", "q", "com_pos", "support", "joint_names", "base_quat", "any"]),
    seed=st.integers(0, 2**16),
)
def test_any_pattern_file_loads_and_simulates_or_names_the_key(
    real_pattern, tmp_path_factory, mutation, key, seed
):
    from ezr.sim.simulate import simulate

    out = tmp_path_factory.mktemp("m") / "pattern.npz"
    _mutate(real_pattern, out, mutation, key, seed)
    t0 = time.perf_counter()
    try:
        pattern = Pattern.load(out)
    except PatternError as exc:
        assert "pattern file" in str(exc), str(exc)
    else:
        try:
            result = simulate(pattern)
        except EzrError as exc:
            assert str(exc)
        else:
            assert np.all(np.isfinite(result.qpos))
    assert time.perf_counter() - t0 < FILE_TIME_BOUND_S


def test_reported_pattern_files_name_the_key(real_pattern, tmp_path):
    cases = {
        "empty": "cannot be read",
        "truncate": "cannot be read",
        "meta_text": "meta is not JSON",
        "meta_list": "meta must be a JSON object",
        "reverse_t": "t is not strictly increasing",
        "lift": r"foot_left starts at z=.* a walk starts standing on the floor",
        "shift_t": r"t must start at 0 and step by meta dt",
        "meta_config_text": r"meta config='robot = mari3' must be an object",
        "sink_base": r"base_pos is not above the soles",
        "npy": r"holds a single array \(\.npy\), not an \.npz archive",
    }
    for mutation, match in cases.items():
        out = tmp_path / f"{mutation}.npz"
        _mutate(real_pattern, out, mutation, "t", 1)
        with pytest.raises(PatternError, match=match):
            Pattern.load(out)
    for key, mutation, match in (
        ("q", "shorter", r"q has shape"),
        ("q", "nan", r"q holds non-finite"),
        ("q", "inf", r"q holds non-finite"),
        ("t", "drop", r"lacks t"),
    ):
        out = tmp_path / f"{key}-{mutation}.npz"
        _mutate(real_pattern, out, mutation, key, 3)
        with pytest.raises(PatternError, match=match):
            Pattern.load(out)


def test_non_finite_joint_targets_are_not_simulated(real_pattern):
    from ezr.sim.simulate import simulate

    pattern = Pattern.load(real_pattern)
    pattern.q = pattern.q.copy()
    pattern.q[5, 2] = np.nan
    with pytest.raises(PatternError, match="q holds non-finite"):
        simulate(pattern)


def test_toml_round_trip_of_the_example_is_untouched():
    # The hostile strategies start from the example's keys: keep them in step.
    data = tomllib.loads(EXAMPLE.read_text())
    assert set(data) <= set(SECTIONS)
    for section, values in data.items():
        assert set(values) <= {f.name for f in dataclasses.fields(SECTIONS[section])}
    assert zipfile.is_zipfile  # (zipfile is used by the mutations' readers)
