"""Hostile sweep specs, folders and arguments: a correct expansion or one clear refusal.

A reproducer of each class of issue 23 (round two), then property-based tests
(hypothesis) over random valid specs and mutations of them: ``spec_from_dict`` and
``load_spec`` either refuse with an :class:`~ezr.errors.EzrError` or give walks that match
the spec (expansion only, no walk is run), and then an end-to-end test of the command
line's refusals in a subprocess.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from ezr.config_file import MAX_TOML_BYTES, config_from_dict, load_config, read_toml
from ezr.errors import ConfigError, EzrError
from ezr.params import Config
from ezr.sim.perturb import Perturbation, push_body
from ezr.sweep.axes import MAX_AXIS_VALUES
from ezr.sweep.run import check_scheduler, max_workers, run_sweep
from ezr.sweep.spec import MAX_WALKS, Spec, load_spec, spec_from_dict
from ezr.sweep.store import JOURNAL, LOCK, WalkStore, folder_lock

ROOT = Path(__file__).resolve().parents[1]
#: Wall-clock bound of a refusal (and of one hypothesis example) [s].
REFUSAL_S = 5.0
#: A sweep that refuses never gets as far as a walk; this one would run 2.
TWO = {"sweep": {"name": "two", "steps": 2}, "axis": [{"key": "gait.stride_m",
                                                       "values": [0.06, 0.08]}]}  # fmt: skip


def _refused(data, match, root=None):
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=match):
        spec_from_dict(data, root)
    assert time.perf_counter() - start < REFUSAL_S


# -- Silent wrong results: a base choice is kept, or refused with the reason ----------


@pytest.mark.parametrize(
    ("section", "key", "value", "attribute"),
    [
        ("robot", "name", "g1", "robot"),
        ("planner", "iamr_mode", "multibody", "mode"),
        ("stabilizer", "type", "dcm", "stabilizer"),
        ("simulation", "profile", "hardware", "profile"),
    ],
)
@pytest.mark.parametrize("through_file", [False, True])
def test_a_base_choice_is_the_category_default(
    tmp_path, section, key, value, attribute, through_file
):
    if through_file:
        (tmp_path / "base.toml").write_text(f'[{section}]\n{key} = "{value}"\n')
        base = {"config": "base.toml"}
    else:
        base = {section: {key: value}}
    walks = spec_from_dict({**TWO, "base": base}, tmp_path).walks()
    assert len(walks) == 2
    assert all(getattr(w, attribute) == value for w in walks)
    assert all(w.config[section][key] == value for w in walks)


def test_a_base_choice_the_categories_leave_out_is_refused():
    base = {"robot": {"name": "g1"}, "planner": {"iamr_mode": "zero"}}
    _refused({**TWO, "base": base, "sweep": {"robots": ["mari3"]}},
             r"\[sweep\] robots=\['mari3'\] leaves out \[base.robot\] name='g1'")  # fmt: skip
    _refused({"base": base, "study": [{"name": "s", "modes": ["euler"]}]},
             r"study s modes=\['euler'\] leaves out \[base.planner\] iamr_mode='zero'")  # fmt: skip
    _refused({**TWO, "base": {"gait": {"steps": 4}}},
             r"steps=2 disagrees with \[base.gait\] steps=4")  # fmt: skip
    # Named in the list, the base's choice is one of the categories.
    walks = spec_from_dict({"base": base, "sweep": {"robots": ["g1", "mari3"]}}).walks()
    assert [(w.robot, w.mode) for w in walks] == [("g1", "zero"), ("mari3", "zero")]


@pytest.mark.parametrize(
    "axis",
    [
        {"key": "perturb.mass_scale", "values": [1.0, 20.0]},
        {"key": "perturb.friction", "start": 0.0, "stop": 1.0, "num": 3},
        {"key": "perturb.push_phase", "low": 0.5, "high": 1.5},
        {"key": "perturb.floor_tilt_deg", "low": -40.0, "high": 0.0},
        {"keys": ["perturb.push_force_n", "gait.stride_m"], "values": [[-5.0, 0.06]]},
    ],
)
def test_an_axis_perturbation_out_of_range_is_refused_up_front(axis):
    _refused({"sweep": {"samples": 2}, "axis": [axis]} if "low" in axis else {"axis": [axis]},
             r"out of range: valid is")  # fmt: skip


def test_quantized_draws_stay_within_high():
    axis = {"key": "perturb.mass_scale", "low": 8.0, "high": 10.0, "step": 1.5}
    walks = spec_from_dict({"sweep": {"samples": 200}, "axis": [axis]}).walks()
    assert {w.labels["perturb.mass_scale"] for w in walks} == {8.0, 9.5}


# -- Writes outside the output folder: names are safe file names ----------------------

BAD_NAMES = ["../escaped", "/tmp/abs", "a/b", "a\\b", "..", ".hidden", "a\x00b", "a\nb",
             "x" * 256, "", " ", 5]  # fmt: skip


@pytest.mark.parametrize("name", BAD_NAMES)
def test_an_unsafe_sweep_or_study_name_is_refused(name):
    _refused({**TWO, "sweep": {"name": name}},
             r"\[sweep\] name=.* (cannot name the sweep's files|must be a string)")  # fmt: skip
    _refused({"study": [{"name": name}]},
             r"study .*name=.* (cannot name the sweep's files|must be a string)")  # fmt: skip
    spec = spec_from_dict(TWO)
    with pytest.raises(ConfigError, match="cannot name the sweep's files"):
        Spec(name=name, base={}, studies=spec.studies)


# -- Tracebacks: every type is checked, one ConfigError names it ----------------------


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (5, r"sweep spec must be a table .* got int"),
        ([], r"sweep spec must be a table"),
        ({"sweep": 5}, r"sweep spec sweep=5 must be a table"),
        ({"sweep": {"name": 5}}, r"\[sweep\] name=5 must be a string"),
        ({"sweep": {"modes": [1]}}, r"\[sweep\] modes=\[1\] must be a name or a list of names"),
        ({"sweep": {"clean_tilt_deg": "x"}}, r"clean_tilt_deg='x' must be a number"),
        ({"base": {"config": 5}}, r"\[base\] config=5 must be a string"),
        ({"base": {"gait": 5}}, r"\[base\] gait=5 must be a table"),
        ({"base": {"perturb": [1]}}, r"\[base\] perturb=\[1\] must be a table"),
        ({"axis": 5}, r"axis=5 must be an array of tables"),
        ({"axis": [5]}, r"axis=\[5\] must be an array of tables"),
        ({"axis": [{"key": 5, "values": [1]}]}, r"axis 1 key=5 must be a string"),
        ({"axis": [{"key": "gait.stride_m", "num": "3"}]}, r"num='3' must be an integer"),
        ({"study": {"name": "a"}}, r"study=.* must be an array of tables"),
        ({"study": [{"name": "a", "axis": {"key": "x"}}]}, r"study a axis=.* array of tables"),
        ({"study": [{"axis": [{"keys": "gait.stride_m"}]}]}, r"keys='gait.stride_m' must be a"),
    ],
)
def test_a_spec_of_the_wrong_types_is_refused(data, match):
    _refused(data, match)


@pytest.mark.parametrize("table", ["perturb = 5", "gait = 5", "gait = [1, 2]", "walk = {}"])
def test_a_base_config_file_of_the_wrong_shape_is_refused(tmp_path, table):
    (tmp_path / "base.toml").write_text(table + "\n")
    _refused({"base": {"config": "base.toml"}}, r"\[base\] config .*base.toml", tmp_path)


def test_perturbation_from_a_non_mapping_is_a_config_error():
    for value in (5, "mass_scale", [("mass_scale", 1.0)], None):
        with pytest.raises(ConfigError, match="must be a table of perturbations"):
            Perturbation.from_dict(value)
    with pytest.raises(ConfigError, match=r"unknown perturbation perturb\.5"):
        Perturbation.from_dict({5: 1.0})


def test_a_journal_with_undecodable_lines_loads(tmp_path):
    good = json.dumps({"id": "a" * 16, "error": ""}).encode()
    (tmp_path / JOURNAL).write_bytes(b"\xff\xfe garbage\n" + good + b"\n[1, 2]\n\x00\n")
    assert list(WalkStore(tmp_path).rows) == ["a" * 16]


@pytest.mark.parametrize("address", ["not a url", "", "foo://h:1", "tcp://h", "h:0",
                                     "h:65536", "tcp://:8786", "tcp://h:1/x", 8786, 1.5,
                                     "tcp://h:1\n", "tcp://a b:1"])  # fmt: skip
def test_a_malformed_scheduler_address_is_refused_before_anything(tmp_path, address):
    out = tmp_path / "out"
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"is not an address: valid is tcp://host:port"):
        run_sweep(spec_from_dict(TWO), out, scheduler=address, progress=False)
    assert time.perf_counter() - start < REFUSAL_S
    assert not out.exists()


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "localhost:8786", "tls://h.x:1",
                                     "tcp://[::1]:8786", "ws://sched-1:80"])  # fmt: skip
def test_scheduler_address_forms(address):
    assert check_scheduler(address) == address


@pytest.mark.slow
def test_ctrl_c_to_the_process_group_prints_one_line(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text('[sweep]\nname = "c"\nsteps = 2\nmodes = ["euler", "zero"]\n[[axis]]\n'
                    'key = "gait.stride_m"\nvalues = [0.06, 0.07, 0.08, 0.09]\n')  # fmt: skip
    out = tmp_path / "out"
    process = subprocess.Popen(
        [sys.executable, "-m", "ezr.cli", "sweep", "--spec", str(spec), "--out", str(out),
         "--workers", "2", "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
        env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not (out / JOURNAL).exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)  # the workers are busy with walks
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=120)
    if process.returncode == 0:
        pytest.skip("the sweep ended before the Ctrl-C")
    assert process.returncode == 130
    assert err.decode().splitlines() == ["ezr sweep: interrupted"]


# -- Unbounded work: bounded reads, walks counted before anything is expanded ---------


def test_read_toml_reads_regular_files_of_at_most_1_mib(tmp_path):
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"^sweep spec '/dev/zero' is not a regular file: give"):
        read_toml("/dev/zero", "sweep spec")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(ConfigError, match="is not a regular file"):  # and does not block
        read_toml(fifo)
    with pytest.raises(ConfigError, match="is not a regular file"):
        read_toml(tmp_path)
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * MAX_TOML_BYTES + "\n")
    with pytest.raises(ConfigError, match=r"is larger than 1048576 bytes \(1 MiB\)"):
        read_toml(big)
    (tmp_path / "latin.toml").write_bytes(b'a = "\xe9"\n')
    with pytest.raises(ConfigError, match="is not UTF-8 text"):
        read_toml(tmp_path / "latin.toml")
    with pytest.raises(ConfigError, match="cannot be read"):
        read_toml("a\x00b.toml")
    _refused({"base": {"config": "/dev/zero"}}, r"\[base\] config '/dev/zero' is not a regular")
    with pytest.raises(ConfigError, match=r"config file '/dev/zero' is not a regular file"):
        load_config("/dev/zero")  # ezr plan --config
    assert time.perf_counter() - start < REFUSAL_S


@pytest.mark.parametrize(
    ("data", "match"),
    [
        # 10^6 walks: 100 x 100 x 100.
        ({"axis": [{"key": k, "start": 0.1, "stop": 0.2, "num": 100} for k in
                   ("gait.stride_m", "gait.foot_height_m", "perturb.mass_scale")]},
         r"expands to 1000000 walks: at most 100000"),
        ({"axis": [{"key": "gait.stride_m", "start": 0.0, "stop": 1.0, "num": 10**7}]},
         r"num=10000000: an axis has at most 10000 values"),
        ({"axis": [{"key": "gait.stride_m", "start": 0.0, "stop": 1.0, "num": 10**9}]},
         r"num=1000000000: an axis"),
        ({"axis": [{"key": "gait.stride_m", "values": list(range(MAX_AXIS_VALUES + 1))}]},
         r"values=10001 values: an axis has at most"),
        ({"sweep": {"samples": 10**9}, "axis": [{"key": "perturb.friction", "low": 0.5,
                                                 "high": 1.0}]},
         r"expands to 1000000000 walks"),
        ({"sweep": {"modes": ["euler", "zero"], "robots": ["mari3", "g1"]},
          "study": [{"name": f"s{i}", "axis": [{"key": "gait.stride_m", "start": 0.05,
                                                "stop": 0.1, "num": 10_000}]}
                    for i in range(3)]},
         r"expands to 120000 walks"),
    ],
)  # fmt: skip
def test_a_spec_too_large_is_refused_within_a_second(data, match):
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=match):
        spec_from_dict(data)
    assert time.perf_counter() - start < 1.0


def test_workers_are_bounded(tmp_path):
    for workers in (0, max_workers() + 1, 1000, True, 2.0):
        with pytest.raises(
            ConfigError, match=rf"workers=.* give an integer from 1 to {max_workers()}"
        ):
            run_sweep(spec_from_dict(TWO), tmp_path / "out", workers=workers, progress=False)
    assert not (tmp_path / "out").exists()


# -- Data: no table without a walk, a repaired journal, one sweep per folder ----------


@pytest.mark.slow
def test_a_failed_scheduler_connection_leaves_nothing(tmp_path):
    out = tmp_path / "new" / "out"
    with pytest.raises(EzrError, match="cannot be reached"):
        run_sweep(spec_from_dict(TWO), out, scheduler="tcp://127.0.0.1:1", progress=False)
    assert not (tmp_path / "new").exists()
    out.mkdir(parents=True)  # a folder that was there stays, as it was
    with pytest.raises(EzrError, match="cannot be reached"):
        run_sweep(spec_from_dict(TWO), out, scheduler="127.0.0.1:1", progress=False)
    assert list(out.iterdir()) == []


def test_a_cut_short_journal_line_does_not_swallow_the_next_row(tmp_path):
    first, second, third = ({"id": c * 16, "error": ""} for c in "abc")
    journal = tmp_path / JOURNAL
    journal.write_text(json.dumps(first) + "\n" + json.dumps(second)[:-7])  # a crash
    store = WalkStore(tmp_path)
    assert list(store.rows) == [first["id"]]
    store.add(third)
    assert list(WalkStore(tmp_path).rows) == [first["id"], third["id"]]
    assert journal.read_text().count("\n") == 2
    # A whole row that only lacks its newline is kept, and the next goes on its own line.
    journal.write_text(json.dumps(first))
    store = WalkStore(tmp_path)
    store.add(second)
    assert list(WalkStore(tmp_path).rows) == [first["id"], second["id"]]


def test_a_second_sweep_on_a_folder_in_use_is_refused(tmp_path):
    with folder_lock(tmp_path):
        assert (tmp_path / LOCK).exists()
        start = time.perf_counter()
        with pytest.raises(EzrError, match=r"is in use by another sweep"):
            run_sweep(spec_from_dict(TWO), tmp_path, workers=1, progress=False)
        assert time.perf_counter() - start < REFUSAL_S
        with pytest.raises(EzrError, match=r"is in use by another sweep"), folder_lock(tmp_path):
            pass
    assert not (tmp_path / LOCK).exists()  # released and removed
    with folder_lock(tmp_path):  # free again
        pass
    assert list(tmp_path.iterdir()) == []


def test_a_seed_has_one_valid_range_in_files_and_in_code():
    for seed in (0, 2_000_000_000, 2**32 - 1):
        assert config_from_dict({"simulation": {"seed": seed}}).simulation.seed == seed
        assert Config().replace(simulation={"seed": seed}).simulation.seed == seed
    for seed in (-1, 2**32, 10**20):
        with pytest.raises(ConfigError, match=r"seed=.* is out of range: valid is \[0, "):
            config_from_dict({"simulation": {"seed": seed}})
        with pytest.raises(ConfigError, match=r"seed=.* is out of range: valid is \[0, 2\*\*32\)"):
            Config().replace(simulation={"seed": seed})
    with pytest.raises(ConfigError, match=r"steps=10000000000 is out of range: valid is \["):
        config_from_dict({"gait": {"steps": 10**10}})


# -- The pushed body comes from the robot --------------------------------------------


@pytest.mark.parametrize(("robot", "body"), [("mari3", "torso"), ("g1", "torso_link"),
                                             ("talos", "torso_2_link")])  # fmt: skip
def test_the_default_push_body_is_the_robots_torso(robot, body):
    from ezr.robots.model import load_model

    scene = load_model(scene=True, robot=robot)
    assert push_body(scene, Perturbation().push_body, robot) == body
    assert push_body(scene, body, robot) == body  # a body is itself
    with pytest.raises(ConfigError, match=r"push_body='chest' is neither a body nor a site"):
        push_body(scene, "chest", robot)


def test_a_push_on_another_robot_lands_on_its_torso(patterns):
    from ezr.robots.model import load_model

    push = Perturbation(push_force_n=50.0)
    assert push.push(patterns["euler"]).body == "torso"  # the pattern's robot: mari3
    assert push.push(patterns["euler"], load_model(scene=True, robot="g1")).body == "torso_link"


# -- Property-based: random valid specs and mutations of them -------------------------

KEYS = {
    "gait.stride_m": st.sampled_from([0.04, 0.06, 0.08, 0.1]),
    "gait.foot_height_m": st.sampled_from([0.02, 0.04, 0.05]),
    "gait.steps": st.integers(2, 6),
    "stabilizer.feedforward": st.booleans(),
    "perturb.mass_scale": st.sampled_from([0.8, 1.0, 1.2]),
    "perturb.push_force_n": st.sampled_from([0.0, 20.0, 40.0]),
    "perturb.push_direction_deg": st.sampled_from([0.0, 90.0, 270.0]),
    "perturb.push_body": st.sampled_from(["torso", "pelvis"]),
}
RANGES = {"perturb.mass_scale": (0.5, 2.0), "perturb.friction": (0.2, 1.5),
          "gait.stride_m": (0.04, 0.12)}  # fmt: skip
NAMES = st.from_regex(r"[A-Za-z0-9][A-Za-z0-9._-]{0,12}", fullmatch=True)
HOSTILE = [5, -1, 0, 10**9, 10**30, 1e308, float("nan"), float("inf"), "", "../x", "a/b",
           "x" * 300, True, None, [], [1], {}, {"a": 1}, [[1, 2]], "\x00",
           # and plausible ones, so that many mutated specs are valid
           2, 3, 0.05, 0.5, "euler", "g1", ["euler"], ["g1", "mari3"], [0.06, 0.08]]  # fmt: skip


@st.composite
def grid_axis(draw):
    key = draw(st.sampled_from(sorted(KEYS)))
    if key in RANGES and draw(st.booleans()):
        low, high = RANGES[key]
        return {"key": key, "start": low, "stop": high, "num": draw(st.integers(1, 4))}
    values = draw(st.lists(KEYS[key], min_size=1, max_size=3, unique=True))
    return {"key": key, "values": values}


@st.composite
def spec_data(draw):
    sweep = {"name": draw(NAMES)}
    for key, valid in (
        ("modes", ["euler", "zero", "multibody"]),
        ("robots", ["mari3", "g1"]),
        ("stabilizers", ["none", "dcm"]),
        ("profiles", ["ideal", "hardware"]),
    ):
        if draw(st.booleans()):
            sweep[key] = draw(st.lists(st.sampled_from(valid), min_size=1, max_size=2,
                                       unique=True))  # fmt: skip
    if draw(st.booleans()):
        sweep["steps"] = draw(st.integers(2, 8))
    axes = draw(st.lists(grid_axis(), max_size=3, unique_by=lambda a: a["key"]))
    if draw(st.booleans()):
        key = draw(st.sampled_from(sorted(set(RANGES) - {a["key"] for a in axes})))
        axes.append({"key": key, "low": RANGES[key][0], "high": RANGES[key][1]})
        sweep["samples"] = draw(st.integers(1, 3))
        sweep["seed"] = draw(st.integers(0, 100))
    data = {"sweep": sweep, "axis": axes}
    if "gait.steps" in {a["key"] for a in axes}:
        sweep.pop("steps", None)
    if draw(st.booleans()):
        data["base"] = {"gait": {"foot_height_m": 0.03}, "perturb": {"friction": 0.9}}
    if draw(st.booleans()):  # a base robot: kept, or among the robots listed
        robot = draw(st.sampled_from(["mari3", "g1", "talos"]))
        data.setdefault("base", {})["robot"] = {"name": robot}
        if "robots" in sweep and robot not in sweep["robots"]:
            sweep["robots"].append(robot)
    if draw(st.booleans()):  # the same axes as one study
        data = {"sweep": {k: v for k, v in sweep.items() if k != "name"} | {"name": sweep["name"]},
                "study": [{"name": "s1", "axis": data.pop("axis")}],
                **({"base": data["base"]} if "base" in data else {})}  # fmt: skip
    return data


def _paths(node, path=()):
    yield path
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*path, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _paths(value, (*path, i))


@st.composite
def mutated(draw):
    data = draw(spec_data())
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(data) if p]
        if not paths:  # everything deleted: an empty spec is a mutation too
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for step in path[:-1]:
            parent = parent[step]
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "delete":
            del parent[path[-1]]
        elif action == "add" and isinstance(parent, dict):
            key = draw(st.sampled_from(["name", "num", "samples", "values", "bogus", "config",
                                        "steps", "key", "robots", "modes"]))  # fmt: skip
            parent[key] = copy.deepcopy(draw(st.sampled_from(HOSTILE)))
        else:
            parent[path[-1]] = copy.deepcopy(draw(st.sampled_from(HOSTILE)))
    return data


def _plain_id(walk):
    """A walk's id from its definition, without the expansion's cache."""
    try:
        resolved = config_from_dict(walk.config).to_dict()
    except ConfigError:
        resolved = {"invalid": walk.config}
    text = json.dumps({"config": resolved, "perturb": walk.perturb}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _check_expansion(data, spec):
    """The walks of an accepted spec match it."""
    total = sum(s.size for s in spec.studies)
    assert total <= MAX_WALKS
    if total > 2_000:  # valid, but too long to expand in a fast test
        event("large valid spec")
        return
    walks = spec.walks()
    assert len(walks) == total
    for walk in walks:
        study = next(s for s in spec.studies if s.name == walk.study)
        assert walk.robot in study.robots and walk.mode in study.modes
        assert walk.stabilizer in study.stabilizers and walk.profile in study.profiles
        config = walk.config
        assert config["robot"]["name"] == walk.robot
        assert config["planner"]["iamr_mode"] == walk.mode
        assert config["stabilizer"]["type"] == walk.stabilizer
        assert config["simulation"]["profile"] == walk.profile
        Perturbation.from_dict(walk.perturb)  # every perturbation checked up front
        assert walk.id == _plain_id(walk)
        for axis in study.axes:
            if axis.random:
                assert axis.low <= walk.labels[axis.keys[0]] <= axis.high
            else:
                assert tuple(walk.labels[k] for k in axis.keys) in axis.values
    base = data.get("base", {})
    robot = base.get("robot", {}).get("name")
    listed = [data.get("sweep", {}), *data.get("study", [])]
    if robot is not None and not any("robots" in table for table in listed):
        assert {w.robot for w in walks} <= {robot}
    if base.get("gait", {}).get("foot_height_m") is not None:
        varied = {k for s in spec.studies for a in s.axes for k in a.keys}
        if "gait.foot_height_m" not in varied:
            assert all(w.config["gait"]["foot_height_m"] == 0.03 for w in walks)


def _accepts_or_refuses(data):
    start = time.perf_counter()
    try:
        spec = spec_from_dict(data)
    except EzrError as exc:
        event(f"refused: {type(exc).__name__}")
        assert "\n" not in str(exc) or "\\n" in repr(exc)
    else:
        event("accepted")
        _check_expansion(data, spec)
    assert time.perf_counter() - start < REFUSAL_S


#: More examples than the default profile's 40 (the expansion is cheap); the ``long``
#: profile (``HYPOTHESIS_PROFILE=long``) searches 5,000 at random.
LONG = os.environ.get("HYPOTHESIS_PROFILE") == "long"
HOSTILE_SETTINGS = settings(
    derandomize=not LONG,
    max_examples=5000 if LONG else 150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)


@HOSTILE_SETTINGS
@given(spec_data())
def test_random_valid_specs_expand_to_their_walks(data):
    spec = spec_from_dict(data)  # valid by construction
    _check_expansion(data, spec)


@HOSTILE_SETTINGS
@given(mutated())
def test_mutated_specs_expand_or_are_refused(data):
    _accepts_or_refuses(data)


SPEC_TEXT = (ROOT / "examples" / "robustness.toml").read_bytes()


@settings(derandomize=not LONG, max_examples=5000 if LONG else 60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, len(SPEC_TEXT) - 1), st.binary(min_size=0, max_size=3)),
                min_size=1, max_size=4))  # fmt: skip
def test_mutated_spec_files_load_or_are_refused(tmp_path_factory, edits):
    text = bytearray(SPEC_TEXT)
    for at, new in edits:
        text[at : at + 1] = new
    path = tmp_path_factory.mktemp("spec") / "spec.toml"
    path.write_bytes(bytes(text))
    start = time.perf_counter()
    try:
        spec = load_spec(path)
    except EzrError:
        event("refused")
    else:
        event("accepted")
        assert sum(s.size for s in spec.studies) <= MAX_WALKS
    assert time.perf_counter() - start < REFUSAL_S


# -- The command line: one line, status 2, nothing written ----------------------------

CLI_REFUSALS = {
    "escape": ('[sweep]\nname = "../escaped"\n', [], "name='../escaped' cannot name"),
    "absolute": ('[[study]]\nname = "/tmp/ezr-escaped-abs"\n', [], "cannot name the sweep's"),
    "huge": ('[[axis]]\nkey = "gait.stride_m"\nstart = 0.0\nstop = 1.0\nnum = 1000000000\n', [],
             "num=1000000000: an axis has at most 10000 values"),
    "config": ("[base]\nconfig = 5\n", [], "[base] config=5 must be a string"),
    "perturb": ('[[axis]]\nkey = "perturb.mass_scale"\nvalues = [50.0]\n', [],
                "perturb.mass_scale=50.0 is out of range: valid is [0.1, 10.0]"),
    "scheduler": ('[sweep]\nsteps = 2\n', ["--scheduler", "not a url"],
                  "scheduler='not a url' is not an address"),
    "workers": ('[sweep]\nsteps = 2\n', ["--workers", "1000"],
                "workers=1000 is not valid: give an integer from 1 to"),
    "zero": (None, [], "sweep spec '/dev/zero' is not a regular file: give a TOML file"),
}  # fmt: skip


def test_cli_refusals_are_one_line_and_leave_nothing(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    script = (
        "import sys\nfrom ezr.cli import main\nfor args in sys.argv[1:]:\n"
        "    code = main(args.split('\\x1f'))\n    print(code, file=sys.stderr, flush=True)\n"
    )
    runs = []
    for name, (text, extra, _) in CLI_REFUSALS.items():
        spec = Path("/dev/zero") if text is None else tmp_path / f"{name}.toml"
        if text is not None:
            spec.write_text(text)
        out = tmp_path / name / "out"
        runs.append("\x1f".join(["sweep", "--spec", str(spec), "--out", str(out), *extra]))
    # One interpreter for all (each run is main() as the ezr command calls it), then one
    # ezr process per refusal for its exit status.
    result = subprocess.run([sys.executable, "-c", script, *runs], env=env, capture_output=True,
                            timeout=120, cwd=tmp_path)  # fmt: skip
    lines = result.stderr.decode().splitlines()
    assert result.returncode == 0 and len(lines) == 2 * len(runs), lines
    for (name, (*_, expected)), message, code in zip(CLI_REFUSALS.items(), lines[::2],
                                                     lines[1::2], strict=True):  # fmt: skip
        assert message.startswith("ezr sweep: error: ") and expected in message, (name, message)
        assert code == "2", (name, code)
        assert not (tmp_path / name).exists(), name
    assert not (tmp_path.parent / "escaped").exists() and not Path("/tmp/ezr-escaped-abs").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"{n}.toml" for n, (t, *_) in CLI_REFUSALS.items() if t is not None
    )
    single = subprocess.run(
        [sys.executable, "-m", "ezr.cli", "sweep", "--spec", str(tmp_path / "escape.toml"),
         "--out", str(tmp_path / "x")], env=env, capture_output=True, timeout=60,
    )  # fmt: skip
    assert single.returncode == 2
    assert single.stderr.decode().splitlines() == [
        "ezr sweep: error: sweep spec [sweep] name='../escaped' cannot name the sweep's files: "
        "use 1 to 100 letters, digits, '.', '_' or '-', starting with a letter or a digit"
    ]
    assert not (tmp_path / "x").exists()
