"""Footstep lists in files (CSV, TOML): good ones read, every bad one named; round trips."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ezr.errors import ConfigError
from ezr.limits import MAX_FOOTSTEP_FILE_BYTES, MAX_FOOTSTEPS
from ezr.params import GaitParams, RobotParams, StepLimits
from ezr.planning.footstep_plan import (
    Footstep,
    FootstepPlan,
    arc,
    from_velocity,
    read_footsteps,
    straight,
    turn_in_place,
    write_footsteps_csv,
)

HEADER = "foot,x_m,y_m,yaw_deg"
GOOD = [HEADER, "left,0,0.08,0", "right,0,-0.08,0", "left,0.08,0.08,0", "right,0.08,-0.08,0"]


def _csv(tmp_path, lines, name="steps.csv"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_a_csv_list_with_comments_optional_columns_and_any_order(tmp_path):
    path = _csv(tmp_path, [
        "# a walk of two steps", "", "yaw_deg,foot,y_m,x_m,double_support_s,single_support_s",
        "0,left,0.08,0,,", "0,right,-0.08,0,,", "  # in between", "5,left,0.09,0.08,0.3,0.5",
        "5,right,-0.07,0.08,1.5,",
    ])  # fmt: skip
    plan = read_footsteps(path)
    assert plan.steps == 2 and plan.first_support == "right"
    assert plan.rows[2] == Footstep("left", 0.08, 0.09, 5.0, 0.5, 0.3)
    assert plan.rows[3] == Footstep("right", 0.08, -0.07, 5.0, None, 1.5)
    assert plan.durations(GaitParams()) == [(0.5, 0.3), (0.4, 1.5)]


def test_a_toml_list(tmp_path):
    path = tmp_path / "steps.toml"
    path.write_text(
        '[[step]]\nfoot = "left"\nx_m = 0\ny_m = 0.08\nyaw_deg = 0\n'
        '[[step]]\nfoot = "right"\nx_m = 0\ny_m = -0.08\nyaw_deg = 0\n'
        '[[step]]\nfoot = "left"\nx_m = 0.08\ny_m = 0.08\nyaw_deg = 0\nsingle_support_s = 0.5\n'
        '[[step]]\nfoot = "right"\nx_m = 0.08\ny_m = -0.08\nyaw_deg = 0\ndouble_support_s = 2\n'
    )
    plan = read_footsteps(path)
    assert plan == FootstepPlan((
        Footstep("left", 0, 0.08), Footstep("right", 0, -0.08),
        Footstep("left", 0.08, 0.08, 0, 0.5), Footstep("right", 0.08, -0.08, 0, None, 2.0),
    ))  # fmt: skip


@pytest.mark.parametrize(
    ("lines", "match"),
    [
        ([], r"has no header row"),
        (["foot,x_m,y_m,yaw,z"], r"line 1: unknown column 'yaw': valid are foot, x_m"),
        (["foot,x_m,y_m"], r"line 1: the header lacks column yaw_deg"),
        (["foot,x_m,x_m,y_m,yaw_deg"], r"line 1: column x_m is named twice"),
        ([*GOOD[:3], "left,0.08,abc,0", GOOD[4]],
         r"footstep 3 \(line 4\), column y_m: 'abc' is not a number"),
        ([*GOOD[:3], "left,0.08,0.08,nan", GOOD[4]],
         r"footstep 3 \(line 4\), column yaw_deg: 'nan' must be a finite number"),
        ([*GOOD[:3], "left,1e400,0.08,0", GOOD[4]],
         r"footstep 3 \(line 4\), column x_m: '1e400' must be a finite number"),
        ([*GOOD[:3], "left,,0.08,0", GOOD[4]],
         r"footstep 3 \(line 4\), column x_m: the cell is empty: a number is needed"),
        ([*GOOD[:3], "centre,0.08,0.08,0", GOOD[4]],
         r"footstep 3 \(line 4\), column foot: 'centre' is not valid: use left or right"),
        ([*GOOD[:3], "left,0.08,0.08", GOOD[4]],
         r"footstep 3 \(line 4\): 3 cells for the header's 4 columns"),
        ([*GOOD[:3], "left,2e4,0.08,0", GOOD[4]],
         r"footstep 3 \(line 4\): x_m=20000.0 is out of range: valid is \[-10000, 10000\]"),
        ([HEADER, GOOD[2], GOOD[1], GOOD[3], GOOD[4]],
         r"footstep 1 \(right\) must be the left foot: a plan starts with the soles it stands on"),
        ([*GOOD[:4], "left,0.16,0.08,0"], r"footstep 4 \(left\) follows a left landing"),
        (GOOD[:4], r"a footstep plan of 3 footsteps is too short"),
        (["foot,x_m,y_m,yaw_deg,single_support_s", "left,0,0.08,0,0.4", "right,0,-0.08,0,",
          "left,0.08,0.08,0,", "right,0.08,-0.08,0,"],
         r"footstep 1 \(left\) is a standing sole and takes no single_support_s"),
        (["foot,x_m,y_m,yaw_deg,single_support_s", *[f"{r}," for r in GOOD[1:3]],
          "left,0.08,0.08,0,-0.4", "right,0.08,-0.08,0,"],
         r"footstep 3 \(line 4\): single_support_s=-0.4 must be > 0"),
    ],
)  # fmt: skip
def test_every_bad_csv_names_the_file_the_footstep_and_the_column(tmp_path, lines, match):
    path = _csv(tmp_path, lines)
    with pytest.raises(ConfigError, match=r"^footstep list '.*steps.csv': " + match):
        read_footsteps(path)


def test_a_list_longer_than_the_cap_is_refused_at_the_row_past_it(tmp_path):
    rows = [
        f"{('left', 'right')[k % 2]},0,{(0.08, -0.08)[k % 2]},0" for k in range(MAX_FOOTSTEPS + 3)
    ]
    with pytest.raises(ConfigError, match=rf"footstep {MAX_FOOTSTEPS + 3}: the list is too long: "
                       rf"at most {MAX_FOOTSTEPS + 2} footsteps"):  # fmt: skip
        read_footsteps(_csv(tmp_path, [HEADER, *rows]))
    read_footsteps(_csv(tmp_path, [HEADER, *rows[: MAX_FOOTSTEPS + 2]]))  # the cap itself reads


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('[[step]]\nfoot = "left"\nx_m = 0\ny_m = 0\n', r"footstep 1 \(\[\[step\]\] 1\): key "
         r"yaw_deg is missing"),
        ('[[step]]\nfoot = "left"\nx_m = 0\ny_m = 0\nyaw_deg = 0\nz_m = 1\n',
         r"footstep 1 \(\[\[step\]\] 1\): unknown key 'z_m': valid are foot"),
        ('[[step]]\nfoot = "left"\nx_m = "0.1"\ny_m = 0\nyaw_deg = 0\n',
         r"footstep 1 \(\[\[step\]\] 1\), key x_m: '0.1' is a string: write a number"),
        ('[[step]]\nfoot = "left"\nx_m = true\ny_m = 0\nyaw_deg = 0\n',
         r"footstep 1 \(\[\[step\]\] 1\), key x_m: True is not a number"),
        ('[[step]]\nfoot = "left"\nx_m = inf\ny_m = 0\nyaw_deg = 0\n',
         r"footstep 1 \(\[\[step\]\] 1\), key x_m: inf must be a finite number"),
        ('[[step]]\nfoot = 1\nx_m = 0\ny_m = 0\nyaw_deg = 0\n',
         r"footstep 1 .*, key foot: 1 is not valid"),
        ('[[steps]]\nfoot = "left"\n', r"unknown key or table 'steps': a footstep list holds "
         r"\[\[step\]\] tables only"),
        ("step = 3\n", r"holds no \[\[step\]\] tables"),
        ("[[step]\n", r"is not valid TOML"),
    ],
)  # fmt: skip
def test_every_bad_toml_names_the_file_and_the_footstep(tmp_path, text, match):
    path = tmp_path / "steps.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"^footstep list '.*steps.toml': " + match):
        read_footsteps(path)


def test_files_that_are_not_footstep_lists(tmp_path):
    with pytest.raises(ConfigError, match=r"'.*nope.csv' does not exist"):
        read_footsteps(tmp_path / "nope.csv")
    (tmp_path / "dir.csv").mkdir()
    with pytest.raises(ConfigError, match=r"is not a regular file"):
        read_footsteps(tmp_path / "dir.csv")
    with pytest.raises(ConfigError, match=r"has suffix '.txt': give a .csv or .toml file"):
        read_footsteps(_csv(tmp_path, GOOD, "steps.txt"))
    big = tmp_path / "big.csv"
    big.write_bytes(b"#" * (MAX_FOOTSTEP_FILE_BYTES + 1))
    with pytest.raises(ConfigError, match=rf"is larger than {MAX_FOOTSTEP_FILE_BYTES} bytes"):
        read_footsteps(big)
    latin = tmp_path / "latin.csv"
    latin.write_bytes("\n".join(GOOD).encode() + b"\n# caf\xe9\n")
    with pytest.raises(ConfigError, match=r"is not UTF-8 text"):
        read_footsteps(latin)
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + "\n".join(GOOD).encode())  # as a spreadsheet writes it
    assert read_footsteps(bom).steps == 2


@pytest.mark.parametrize(
    "make",
    [
        lambda: straight(GaitParams(steps=7)),
        lambda: arc(GaitParams(), StepLimits(), 0.6, -75.0),
        lambda: turn_in_place(GaitParams(), StepLimits(), 135.0, robot=RobotParams()),
        lambda: from_velocity(GaitParams(), StepLimits(), 0.13, 0.02, 0.3, 4.0),
    ],
)
def test_write_then_read_is_the_same_plan(tmp_path, make):
    plan = make()
    timed = list(plan.rows)
    timed[3] = Footstep(timed[3].foot, timed[3].x_m, timed[3].y_m, timed[3].yaw_deg, 0.5, 0.25)
    for p in (plan, FootstepPlan(tuple(timed))):
        path = write_footsteps_csv(p, tmp_path / "out" / "plan.csv")
        assert read_footsteps(path) == p
    assert [f.name for f in (tmp_path / "out").iterdir()] == ["plan.csv"]  # no temporary left


@given(st.lists(st.tuples(st.sampled_from(["left", "right"]), st.floats(-50, 50),
                          st.floats(-50, 50), st.floats(-720, 720),
                          st.one_of(st.none(), st.floats(0.01, 5.0))),
                min_size=4, max_size=12))  # fmt: skip
def test_any_plan_round_trips_exactly(rows):
    footsteps = [Footstep(foot, x, y, yaw, *(() if i < 2 else (ss,))) for i, (foot, x, y, yaw, ss)
                 in enumerate(rows)]  # fmt: skip
    try:
        plan = FootstepPlan(tuple(footsteps))
    except ConfigError:
        return
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        assert read_footsteps(write_footsteps_csv(plan, Path(tmp) / "p.csv")) == plan


CELLS = st.one_of(
    st.sampled_from(["left", "right", "", "0", "0.08", "-0.08", "nan", "inf", "1e400", "x", "5"]),
    st.text(max_size=6),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)


HEADERS = [HEADER, HEADER + ",single_support_s", "foot,x_m", "x_m,foot,yaw_deg,y_m"]


@given(st.lists(st.lists(CELLS, min_size=3, max_size=7), max_size=8), st.sampled_from(HEADERS))
def test_any_csv_text_reads_or_is_refused_naming_the_list(tmp_path_factory, rows, header):
    path = tmp_path_factory.mktemp("h") / "steps.csv"
    text = header + "\n" + "\n".join(",".join(c.replace("\n", " ") for c in r) for r in rows)
    path.write_text(text, encoding="utf-8")
    try:
        plan = read_footsteps(path)
    except ConfigError as exc:
        assert str(exc).startswith("footstep list "), str(exc)
    else:
        assert all(math.isfinite(v) for r in plan.rows for v in (r.x_m, r.y_m, r.yaw_deg))
