"""`ezr sweep`: the spec, the Dask run, resuming, the tables, the report, perturbations."""

import math
from pathlib import Path

import mujoco
import numpy as np
import pyarrow.parquet as pq
import pytest

from ezr.cli import main
from ezr.errors import ConfigError
from ezr.sim.perturb import Perturbation
from ezr.sweep.report import _survived_range, write_report
from ezr.sweep.run import run_sweep
from ezr.sweep.spec import load_spec, spec_from_dict
from ezr.sweep.store import JOURNAL
from ezr.sweep.walk import run_walk

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# Two short walks per mode: one that walks, one whose stride is out of the legs' reach.
TINY = {
    "sweep": {"name": "tiny", "steps": 2, "modes": ["euler", "zero"]},
    "axis": [{"key": "gait.stride_m", "values": [0.06, 0.9]}],
}


def _same(row, other):
    keys = (set(row) | set(other)) - {"walk_wall_s"}
    return {k: row.get(k) for k in keys} == {k: other.get(k) for k in keys}


@pytest.fixture(scope="module")
def direct():
    """The TINY walks run in this process, by id."""
    return {w.id: run_walk(w.payload()) for w in spec_from_dict(TINY).walks()}


@pytest.mark.slow
def test_sweep_on_two_workers_equals_direct_runs_and_resumes(tmp_path, direct):
    spec = spec_from_dict(TINY)
    walks = spec.walks()
    assert len(walks) == 4
    errors = [r for r in direct.values() if r["error"]]
    assert len(errors) == 2 and all(r["error"] == "ConfigError" for r in errors)
    assert all("stride_m=0.9" in r["message"] for r in errors)

    # An interrupted sweep keeps every walk finished before the interruption.
    seen = []

    def interrupt(row):
        seen.append(row)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path, workers=2, progress=False, on_row=interrupt)
    table = pq.read_table(tmp_path / "results.parquet").to_pylist()
    assert len(table) >= 1 and table[0]["id"] == seen[0]["id"]
    assert (tmp_path / JOURNAL).read_text().count("\n") == len(table)

    # The rerun runs only the rest; every row equals the walk run directly.
    outcome = run_sweep(spec, tmp_path, workers=2, progress=False)
    assert outcome.ran == 4 - len(table) and outcome.skipped == len(table)
    assert outcome.walks == 4 and outcome.errors == 2
    assert outcome.report[0].name == "summary.md"
    assert all(p.exists() for p in outcome.report)
    rows = pq.read_table(tmp_path / "results.parquet").to_pylist()
    assert [r["id"] for r in rows] == [w.id for w in walks]
    for row in rows:
        assert _same({k: row[k] for k in direct[row["id"]]}, direct[row["id"]])
        assert row["gait.stride_m"] in (0.06, 0.9) and row["mode"] in ("euler", "zero")
    walked = [r for r in rows if not r["error"]]
    assert all(r["clean"] and not r["fell"] and r["mean_speed_mps"] > 0 for r in walked)
    # Two steps have no steady gait (the first and last two are left out): no Froude number.
    assert all(r["steady_speed_mps"] is None and r["froude"] is None for r in walked)
    csv_lines = (tmp_path / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 5 and csv_lines[0].startswith('"id","study","robot","mode"')

    # A rerun of the same spec runs nothing; one more axis value runs only its walks.
    assert run_sweep(spec, tmp_path, workers=2, progress=False).ran == 0
    grown = {**TINY, "axis": [{"key": "gait.stride_m", "values": [0.06, 0.9, 0.08]}]}
    outcome = run_sweep(spec_from_dict(grown), tmp_path, workers=2, progress=False)
    assert (outcome.ran, outcome.skipped, outcome.walks) == (2, 4, 6)
    summary = (tmp_path / "summary.md").read_text()
    assert "| mari3 | none | ideal | euler | 2 of 3 | gait.stride_m = 0.08 |" in summary
    assert (tmp_path / "tiny_lines.png").stat().st_size > 10_000
    assert "## Replays" not in summary

    # Replays: the walks that walked run again to write theirs; their rows are the same.
    before = pq.read_table(tmp_path / "results.parquet").to_pylist()
    outcome = run_sweep(spec_from_dict(grown), tmp_path, workers=2, progress=False, replays=True)
    assert (outcome.ran, outcome.skipped) == (4, 2)
    walked = [r for r in before if not r["error"]]
    for row in walked:
        assert (tmp_path / "replays" / f"{row['id']}.html").stat().st_size > 1_000_000
    after = pq.read_table(tmp_path / "results.parquet").to_pylist()
    assert all(_same(a, b) for a, b in zip(after, before, strict=True))
    summary = (tmp_path / "summary.md").read_text()
    assert summary.count("](replays/") == 4 and "## Replays" in summary
    assert run_sweep(spec_from_dict(grown), tmp_path, workers=2, progress=False,
                     replays=True).ran == 0  # fmt: skip


@pytest.mark.slow
def test_sweep_on_a_running_scheduler(tmp_path, direct):
    from dask.distributed import LocalCluster

    spec = spec_from_dict(TINY)
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=":0") as cluster:
        outcome = run_sweep(spec, tmp_path, scheduler=cluster.scheduler_address,
                            progress=False)  # fmt: skip
    assert (outcome.ran, outcome.workers) == (4, 1)
    for row in pq.read_table(tmp_path / "results.parquet").to_pylist():
        assert _same({k: row[k] for k in direct[row["id"]]}, direct[row["id"]])
    with pytest.raises(ConfigError, match="workers or scheduler, not both"):
        run_sweep(spec, tmp_path, workers=1, scheduler=cluster.scheduler_address)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"sweeps": {}}, r"'sweeps': unknown key"),
        ({"sweep": {"mode": ["euler"]}}, r"\[sweep\] 'mode': unknown key"),
        ({"axis": [{"key": "gait.strid_m", "values": [0.1]}]},
         r"key='gait.strid_m' is not a parameter: \[gait\] has .*stride_m"),
        ({"axis": [{"key": "walk.speed", "values": [0.1]}]}, r"no section 'walk'"),
        ({"axis": [{"key": "perturb.gravity", "values": [1.0]}]},
         r"'perturb.gravity' is not a parameter"),
        ({"axis": [{"key": "gait.stride_m", "values": []}]}, r"values=\[\] is empty"),
        ({"axis": [{"key": "gait.stride_m", "start": 0.1, "stop": 0.2, "num": 0}]},
         r"num=0 is empty"),
        ({"axis": [{"key": "gait.stride_m", "values": [0.1], "vals": 1}]},
         r"'vals': unknown key"),
        ({"axis": [{"key": "gait.stride_m", "values": ["long"]}]}, r"expected a number"),
        ({"axis": [{"key": "gait.stride_m", "values": [0.1, 0.1]}]}, r"repeated value"),
        ({"axis": [{"key": "planner.iamr_mode", "values": ["zero"]}]}, r"\[sweep\] modes"),
        ({"axis": [{"keys": ["gait.single_support_s", "gait.double_support_s"],
                    "values": [[0.3]]}]}, r"list of 2 values"),
        ({"axis": [{"key": "perturb.mass_scale", "low": 0.8, "high": 1.2}]},
         r"need samples >= 1"),
        ({"sweep": {"modes": ["eulr"]}}, r"'eulr' is not valid"),
        ({"sweep": {"robots": ["asimo"]}}, r"'asimo' is not valid"),
        ({"base": {"gait": {"stride": 0.1}}}, r"unknown parameter \[gait\] stride"),
        ({"study": [{"name": "a", "axes": []}]}, r"study a 'axes': unknown key"),
    ],
)  # fmt: skip
def test_bad_spec_is_refused_naming_it(data, match):
    with pytest.raises(ConfigError, match=match):
        spec_from_dict(data)


def test_bad_spec_file_cli_one_line(tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text('[[axis]]\nkey = "gait.stride"\nvalues = [0.1]\n')
    assert main(["sweep", "--spec", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "gait.stride" in err[0] and "ezr sweep: error" in err[0]
    assert not (tmp_path / "out").exists()
    assert main(["sweep", "--spec", str(tmp_path / "none.toml"), "--out", str(tmp_path)]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_shipped_specs_expand():
    envelope = load_spec(EXAMPLES / "envelope.toml")
    walks = envelope.walks()
    assert len(walks) == 8 * 4 * 3
    assert {w.labels["gait.stride_m"] for w in walks} == {0.04, 0.06, 0.08, 0.1, 0.12, 0.14,
                                                         0.16, 0.18}  # fmt: skip
    robustness = load_spec(EXAMPLES / "robustness.toml")
    names = [s.name for s in robustness.studies]
    assert names == ["push", "mass", "friction", "servo", "slope"]
    walks = robustness.walks()
    # A push of 0 N is one walk whatever its direction, and the nominal walk is shared.
    assert len({w.id for w in walks}) < len(walks)
    for name in (
        "stabilizer_envelope",
        "stabilizer_push",
        "stabilizer_push_seeds",
        "stabilizer_gains",
        "robots",
        "romeo",
        "g1_speed",
        "fast_envelope",
    ):
        assert load_spec(EXAMPLES / f"{name}.toml").walks()
    assert len(load_spec(EXAMPLES / "fast_envelope.toml").walks()) == 120
    # A bool axis (feed-forward off and on) gives distinct walks with their own settings.
    robots = [w for w in load_spec(EXAMPLES / "robots.toml").walks()
              if w.study == "feedforward"]  # fmt: skip
    assert len(robots) == 8 and len({w.id for w in robots}) == 8  # four robots, off and on
    settings = {w.payload()["config"]["stabilizer"]["feedforward"] for w in robots}
    assert settings == {False, True}


def test_random_axes_are_seeded_and_quantized():
    data = {
        "sweep": {"samples": 20, "seed": 3},
        "axis": [
            {"key": "perturb.mass_scale", "low": 0.8, "high": 1.2, "step": 0.05},
            {"key": "gait.stride_m", "values": [0.06, 0.08]},
        ],
    }
    first = spec_from_dict(data).walks()
    assert len(first) == 40
    assert [w.id for w in first] == [w.id for w in spec_from_dict(data).walks()]
    masses = [w.labels["perturb.mass_scale"] for w in first]
    assert all(0.8 <= m <= 1.2 and abs(m / 0.05 - round(m / 0.05)) < 1e-9 for m in masses)
    other = spec_from_dict({**data, "sweep": {"samples": 20, "seed": 4}}).walks()
    assert [w.labels for w in other] != [w.labels for w in first]


def test_walk_ids_follow_the_walk_not_the_spec():
    a = spec_from_dict(TINY).walks()
    linked = {
        "sweep": TINY["sweep"],
        "axis": [{"keys": ["gait.stride_m", "gait.foot_height_m"],
                  "values": [[0.06, 0.04], [0.9, 0.04]]}],
    }  # fmt: skip
    b = spec_from_dict(linked).walks()
    assert [w.labels["gait.stride_m"] for w in a] == [w.labels["gait.stride_m"] for w in b]
    assert [w.id for w in a] == [w.id for w in b]  # 0.04 m is the default foot height
    higher = {**linked, "axis": [{**linked["axis"][0], "values": [[0.06, 0.05], [0.9, 0.05]]}]}
    assert {w.id for w in a}.isdisjoint({w.id for w in spec_from_dict(higher).walks()})
    steps = {**TINY, "sweep": {**TINY["sweep"], "steps": 3}}  # a different walk
    assert {w.id for w in a}.isdisjoint({w.id for w in spec_from_dict(steps).walks()})
    ranged = {**TINY, "axis": [{"key": "gait.stride_m", "start": 0.06, "stop": 0.9, "num": 2}]}
    assert [w.id for w in spec_from_dict(ranged).walks()] == [w.id for w in a]


def test_survived_range_is_contiguous_from_nominal():
    def rows(key, values, fell):
        return [{key: v, "error": "", "fell": f} for v, f in zip(values, fell, strict=True)]

    push = rows("f", [0.0, 40.0, 80.0, 120.0], [False, False, True, False])
    assert _survived_range(push, "f", 0.0) == ("0 to 40", "80")
    mass = rows("m", [0.7, 0.8, 0.9, 1.0, 1.1, 1.3], [True, False, False, False, False, True])
    assert _survived_range(mass, "m", 1.0) == ("0.8 to 1.1", "1.3, 0.7")
    assert _survived_range(rows("m", [1.0, 1.2], [True, False]), "m", 1.0) == ("none", "-")


def test_report_heatmap_of_two_axes(tmp_path):
    spec = spec_from_dict({
        "sweep": {"modes": ["euler", "zero"]},
        "axis": [{"key": "gait.stride_m", "values": [0.06, 0.08]},
                 {"key": "perturb.push_force_n", "values": [0, 50]}],
    })  # fmt: skip
    rows = []
    for i, walk in enumerate(spec.walks()):
        fell = walk.labels["perturb.push_force_n"] > 0 and walk.mode == "zero"
        rows.append({"study": walk.study, "robot": walk.robot, "mode": walk.mode,
                     "stabilizer": "none", "profile": "ideal", **walk.labels,
                     "error": "KinematicsError" if i == 0 else "", "message": "out of reach",
                     "fell": fell, "clean": not fell and i != 0, "mean_speed_mps": 0.1 + i / 100,
                     "froude": 0.002})  # fmt: skip
    paths = write_report(spec, rows, tmp_path)
    assert [p.name for p in paths] == ["summary.md", "sweep_heatmap.png"]
    summary = paths[0].read_text()
    assert "| mari3 | none | ideal | euler | 3 of 4 | gait.stride_m = 0.08, " in summary
    assert "| KinematicsError | 1 | out of reach |" in summary
    assert "| zero | perturb.push_force_n | gait.stride_m = 0.06 | 0 | 50 | 0 | 50 | - |" in summary


def test_perturbation_changes_only_a_copy_of_the_scene():
    from ezr.robots.model import load_model

    scene = load_model()
    assert Perturbation().apply(scene) is scene
    mass = float(np.sum(scene.body_mass))
    perturbed = Perturbation(mass_scale=1.2, friction=0.3, servo_scale=0.5,
                             floor_tilt_deg=5.0).apply(scene)  # fmt: skip
    assert float(np.sum(perturbed.body_mass)) == pytest.approx(1.2 * mass)
    assert float(np.sum(scene.body_mass)) == pytest.approx(mass)
    floor = scene.geom("floor").id
    assert perturbed.geom_friction[floor, 0] == 0.3 and scene.geom_friction[floor, 0] == 1.0
    assert perturbed.actuator_gainprm[0, 0] == pytest.approx(0.5 * scene.actuator_gainprm[0, 0])
    # Uphill along +x: the floor's normal leans back, toward -x, by the tilt.
    data = mujoco.MjData(perturbed)
    mujoco.mj_kinematics(perturbed, data)
    normal = data.geom_xmat[floor].reshape(3, 3)[:, 2]
    assert normal == pytest.approx([-math.sin(math.radians(5)), 0, math.cos(math.radians(5))])


def test_push_lands_mid_single_support(patterns):
    pattern = patterns["euler"]  # 4 steps
    singles = [p for p in pattern.phases if p["kind"] == "single"]
    push = Perturbation(push_force_n=100.0, push_direction_deg=90.0).push(pattern)
    middle = singles[1]
    assert push.start_s == pytest.approx(0.5 * (middle["t_start"] + middle["t_end"]))
    assert push.force == pytest.approx((0.0, 100.0, 0.0), abs=1e-9)
    assert Perturbation().push(pattern) is None
    with pytest.raises(ConfigError, match="push_step=5 is past the walk"):
        Perturbation(push_force_n=1.0, push_step=5).push(pattern)
    with pytest.raises(ConfigError, match=r"perturb.friction=0.0 is out of range"):
        Perturbation(friction=0.0)
    with pytest.raises(ConfigError, match=r"unknown perturbation perturb\.mass"):
        Perturbation.from_dict({"mass": 1.0})


@pytest.mark.slow
def test_a_pushed_walk_carries_the_pendulums_bound():
    from ezr.config_file import config_from_dict
    from ezr.params.loop import StabilizerParams
    from ezr.pipeline import plan_pattern
    from ezr.sim.capture import push_bound

    spec = spec_from_dict({
        "sweep": {"steps": 2, "modes": ["multibody"], "stabilizers": ["none", "dcm"]},
        "axis": [{"key": "perturb.push_force_n", "values": [0, 30]},
                 {"key": "perturb.push_direction_deg", "values": [90]}],
    })  # fmt: skip
    rows = {(w.stabilizer, w.labels["perturb.push_force_n"]): run_walk(w.payload())
            for w in spec.walks()}  # fmt: skip
    walk = next(w for w in spec.walks() if w.labels["perturb.push_force_n"] == 30)
    pattern = plan_pattern(config_from_dict(walk.payload()["config"]))
    push = Perturbation(push_force_n=30.0, push_direction_deg=90.0).push(pattern)
    half = (0.11, 0.06)
    planned = push_bound(pattern, push, half).step_n  # the step as planned
    assert rows[("none", 30)]["push_bound_n"] == pytest.approx(planned)
    gains = StabilizerParams()
    stepping = push_bound(pattern, push, half, step_max_m=gains.step_max_m,
                          step_inward_m=gains.step_inward_m).step_n  # fmt: skip
    assert rows[("dcm", 30)]["push_bound_n"] == pytest.approx(stepping)
    assert stepping > rows[("none", 30)]["push_bound_n"]  # toward the swing foot a step helps
    assert rows[("dcm", 0)]["push_bound_n"] is None
