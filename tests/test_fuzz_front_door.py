"""The fuzzed front door: scene files, trajectory files and CLI arguments.

Every generated input is invalid by construction (a mutation of a valid scene or
trajectory that breaks a documented rule, garbage, a bad argument). Each must be
rejected with exit 2 and one line naming the problem, no traceback, nothing written,
within 5 s. The profile in ``tests/conftest.py`` fixes the examples in CI (``ci``) or
draws ten times as many fresh ones (``HYPOTHESIS_PROFILE=thorough``). Huge files, FIFOs
and directories are checked one by one (with the child process's peak memory).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from desk_tamp.errors import InputError
from desk_tamp.motion.trajectory import load as load_trajectory
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.scene.io import scene_to_dict

from .fuzz_helpers import (
    COLD_START_S,
    MAX_CASE_S,
    MAX_PEAK_RSS_MB,
    assert_rejected,
    call_cli,
    listing,
    run_child,
)


@pytest.fixture(scope="module", autouse=True)
def _imports_done():
    """Import what each command imports once, so the 5 s bound times the rejection, not
    a cold start of pybullet, OpenCV and Open3D on a loaded machine."""
    import desk_tamp.cli.observers
    import desk_tamp.cli.perceive
    import desk_tamp.perception.pipeline
    import desk_tamp.sim.experiments.sweep
    import desk_tamp.sim.rollout  # noqa: F401


VALID_SCENE: dict[str, Any] = scene_to_dict(builtin_scene("demo"))
"""Every object kind, stacks on books and paper: the scene the mutations start from."""

Path_ = tuple[str | int, ...]


def _leaves(value: Any, path: Path_ = ()) -> list[tuple[Path_, Any]]:
    if isinstance(value, dict):
        return [leaf for k, v in value.items() for leaf in _leaves(v, (*path, k))]
    if isinstance(value, list):
        return [leaf for i, v in enumerate(value) for leaf in _leaves(v, (*path, i))]
    return [(path, value)]


def _dicts(value: Any, path: Path_ = ()) -> list[Path_]:
    out = [path] if isinstance(value, dict) else []
    children = (value.items() if isinstance(value, dict)
                else enumerate(value) if isinstance(value, list) else ())
    for k, v in children:
        out += _dicts(v, (*path, k))
    return out


def _get(data: Any, path: Path_) -> Any:
    for part in path:
        data = data[part]
    return data


def _set(data: Any, path: Path_, value: Any) -> Any:
    copy = json.loads(json.dumps(data))
    if not path:
        return value
    _get(copy, path[:-1])[path[-1]] = value
    return copy


WRONG_TYPES = [None, [], {}, True, "0.5", [1, 2]]
BAD_NUMBERS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e7, *WRONG_TYPES]
BAD_STRINGS = {
    "id": ["", "1pen", "a b", "table", "holder", "l3", "d12", "x" * 65, 5, None, []],
    "kind": ["", "pencil", "PEN", 3, None, {}],
    "format": ["desk-tamp-scenes", "", 1, None],
    "on": ["nosuchthing", "pen1", "", 5, None],
    "name": [5, None, [], "n" * 201],
    "description": [5, None, {}, "d" * 2001],
}
REQUIRED = {(): ["format", "version", "table", "pen_holder", "objects"],
            ("table",): ["top_z_m", "outline_m"],
            ("pen_holder",): ["x_m", "y_m", "radius_m", "height_m"]}
REQUIRED_IN_OBJECT = ["id", "kind", "pose", "size"]
REQUIRED_IN_POSE = ["x_m", "y_m", "yaw_rad"]
SCENE_LEAVES = _leaves(VALID_SCENE)
SCENE_DICTS = _dicts(VALID_SCENE)


def _bad_leaf(path: Path_, value: Any) -> list[Any]:
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        return WRONG_TYPES[:3]
    if isinstance(value, str):
        return BAD_STRINGS.get(str(path[-1]), WRONG_TYPES)
    if path[-1] == "version":
        return [2, 0, "1", None]
    return BAD_NUMBERS


@st.composite
def scene_mutations(draw: st.DrawFn) -> tuple[str, bytes]:
    """(what was done, the file's bytes): one rule of the scene format broken."""
    text = json.dumps(VALID_SCENE)
    how = draw(st.sampled_from(["leaf", "missing", "unknown", "duplicate", "deep", "encoding",
                                "garbage", "truncated", "geometry", "objects"]))
    if how == "leaf":
        path, value = draw(st.sampled_from(SCENE_LEAVES))
        bad = draw(st.sampled_from(_bad_leaf(path, value)))
        return f"{path} = {bad!r}", json.dumps(_set(VALID_SCENE, path, bad)).encode()
    if how == "missing":
        i = draw(st.integers(0, len(VALID_SCENE["objects"]) - 1))
        options = ([(p, k) for p, ks in REQUIRED.items() for k in ks]
                   + [(("objects", i), k) for k in REQUIRED_IN_OBJECT]
                   + [(("objects", i, "pose"), k) for k in REQUIRED_IN_POSE]
                   + [(("objects", i, "size"), "length_m")])
        parent, key = draw(st.sampled_from(options))
        data = json.loads(text)
        del _get(data, parent)[key]
        return f"without {parent}.{key}", json.dumps(data).encode()
    if how == "unknown":
        parent = draw(st.sampled_from(SCENE_DICTS))
        key = draw(st.sampled_from(["colour", "x", "Z_M", "id2", "extra"]))
        data = json.loads(text)
        _get(data, parent)[key] = draw(st.sampled_from([0, "x", None]))
        return f"{parent}.{key} added", json.dumps(data).encode()
    if how == "duplicate":
        parent = draw(st.sampled_from([p for p in SCENE_DICTS if _get(VALID_SCENE, p)]))
        block = _get(VALID_SCENE, parent)
        key = draw(st.sampled_from(sorted(block)))
        inner = json.dumps(block)[1:-1]
        twice = "{" + inner + ", " + json.dumps(key) + ": " + json.dumps(block[key]) + "}"
        marker = "__DUPLICATE__"
        return f"{parent}.{key} twice", json.dumps(_set(VALID_SCENE, parent, marker)).replace(
            json.dumps(marker), twice).encode()
    if how == "deep":
        depth = draw(st.integers(33, 5000))
        path, _ = draw(st.sampled_from(SCENE_LEAVES))
        nest = draw(st.sampled_from(["[", '{"a":']))
        close = "]" if nest == "[" else "}"
        marker = "__DEEP__"
        body = json.dumps(_set(VALID_SCENE, path, marker))
        return f"{path} nested {depth} deep", body.replace(
            json.dumps(marker), nest * depth + "0" + close * depth).encode()
    if how == "encoding":
        codec = draw(st.sampled_from(["utf-16", "utf-32", "utf-16-le", "cp1252", "latin-1"]))
        data = dict(VALID_SCENE, name="café ø")
        return f"encoded {codec}", json.dumps(data, ensure_ascii=False).encode(codec)
    if how == "garbage":
        return "garbage", draw(st.binary(max_size=3000))
    if how == "truncated":
        cut = draw(st.integers(0, len(text) - 1))
        return f"truncated at {cut}", text[:cut].encode()
    if how == "geometry":
        i = draw(st.integers(0, len(VALID_SCENE["objects"]) - 1))
        what = draw(st.sampled_from(["off-table", "out-of-reach", "twin", "self-support"]))
        data = json.loads(text)
        obj = data["objects"][i]
        if what == "off-table":
            obj["pose"]["x_m"] = 3.0
        elif what == "out-of-reach":
            obj["pose"]["x_m"], obj["pose"]["y_m"] = 0.02, 0.0
        elif what == "twin":
            data["objects"].append(dict(json.loads(json.dumps(obj)), id="twin1"))
        else:
            obj["on"] = obj["id"]
        return f"objects[{i}] {what}", json.dumps(data).encode()
    count = draw(st.integers(201, 400))
    data = json.loads(text)
    data["objects"] = [dict(data["objects"][0], id=f"o{k}x") for k in range(count)]
    return f"{count} objects", json.dumps(data).encode()


def _scene_argv(path: Path, out: Path, command: str) -> list[str]:
    if command == "plan":
        return ["plan", str(path), "--out", str(out / "t.json"), "--emit-pddl", str(out / "p")]
    if command == "perceive":
        return ["perceive", "--from-sim", str(path), "--save", str(out / "snap")]
    return ["run", str(path), "--video", str(out / "v.gif")]


@given(case=scene_mutations(), command=st.sampled_from(["plan", "run", "perceive"]))
def test_every_broken_scene_file_is_rejected_in_one_line(case, command):
    what, content = case
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        path = root / "scene.json"
        path.write_bytes(content)
        before = listing(root)
        result = call_cli(_scene_argv(path, root, command))
        assert_rejected(result, what=what)
        assert listing(root) == before, what


def _trajectory() -> dict[str, Any]:
    q0 = [3.14, -1.57, 1.57, -1.57, -1.57, 0.0]
    q1 = [3.0, -1.5, 1.5, -1.5, -1.5, 0.1]
    zeros = [0.0] * 6

    def segment(t0: float, a: list[float], b: list[float], kind: str) -> dict[str, Any]:
        return {"kind": kind, "label": kind, "t_s": [t0, t0 + 0.1], "q_rad": [a, b],
                "qd_rad_s": [zeros, zeros], "qdd_rad_s2": [zeros, zeros]}

    return {"format": "desk-tamp-trajectory", "version": 1,
            "joint_names": ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                            "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"],
            "duration_s": 0.4,
            "segments": [segment(0.0, q0, q1, "free"), segment(0.2, q1, q0, "cartesian")],
            "gripper_events": [{"time_s": 0.15, "command": "close"}]}


VALID_TRAJECTORY = _trajectory()
TRAJECTORY_LEAVES = _leaves(VALID_TRAJECTORY)
TRAJECTORY_DICTS = _dicts(VALID_TRAJECTORY)
BAD_TRAJECTORY_NUMBERS = [math.nan, math.inf, -math.inf, None, "1", [], {}, True, 10**400]


@st.composite
def trajectory_mutations(draw: st.DrawFn) -> tuple[str, bytes]:
    """(what was done, the file's bytes): one rule of the trajectory format broken."""
    text = json.dumps(VALID_TRAJECTORY)
    how = draw(st.sampled_from(["leaf", "missing", "order", "shape", "duplicate", "deep",
                                "garbage", "truncated"]))
    if how == "leaf":
        path, value = draw(st.sampled_from(TRAJECTORY_LEAVES))
        if isinstance(value, str):
            bad = draw(st.sampled_from(["", "fly", 3, None, [], "x" * 1000]
                                       if path[-1] != "label" else [3, None, []]))
        else:
            bad = draw(st.sampled_from(BAD_TRAJECTORY_NUMBERS if path[-1] != "version"
                                       else [2, 0, "1", None]))
        body = json.dumps(_set(VALID_TRAJECTORY, path, bad)) if bad != 10**400 else (
            json.dumps(_set(VALID_TRAJECTORY, path, "__BIG__")).replace('"__BIG__"',
                                                                        "1" + "0" * 400))
        return f"{path} = {str(bad)[:20]}", body.encode()
    if how == "missing":
        parent = draw(st.sampled_from([p for p in TRAJECTORY_DICTS if _get(VALID_TRAJECTORY, p)]))
        key = draw(st.sampled_from(sorted(_get(VALID_TRAJECTORY, parent))))
        data = json.loads(text)
        del _get(data, parent)[key]
        return f"without {parent}.{key}", json.dumps(data).encode()
    if how == "order":
        data = json.loads(text)
        which = draw(st.sampled_from(["times", "overlap", "join", "events", "duration"]))
        if which == "times":
            data["segments"][0]["t_s"] = [0.1, 0.1]
        elif which == "overlap":
            data["segments"][1]["t_s"] = [0.05, 0.15]
        elif which == "join":
            data["segments"][1]["q_rad"][0][0] += 0.5
        elif which == "events":
            data["gripper_events"] = [{"time_s": 0.2, "command": "open"},
                                      {"time_s": 0.1, "command": "close"}]
        else:
            data["duration_s"] = 0.25  # before the last segment ends
        return which, json.dumps(data).encode()
    if how == "shape":
        data = json.loads(text)
        name = draw(st.sampled_from(["q_rad", "qd_rad_s", "qdd_rad_s2", "t_s"]))
        k = draw(st.integers(0, 1))
        shapes = {"q_rad": [[0.0] * 5, [0.0] * 5], "qd_rad_s": [[0.0] * 6],
                  "qdd_rad_s2": [[0.0] * 6, [0.0] * 7], "t_s": [[0.0], [0.1]]}
        data["segments"][k][name] = shapes[name]
        return f"segments[{k}].{name} misshapen", json.dumps(data).encode()
    if how == "duplicate":
        key = draw(st.sampled_from(sorted(VALID_TRAJECTORY)))
        return f"{key} twice", (text[:-1] + ", " + json.dumps(key) + ": "
                                + json.dumps(VALID_TRAJECTORY[key]) + "}").encode()
    if how == "deep":
        depth = draw(st.integers(33, 5000))
        return f"nested {depth}", (text[:-1] + ', "label": ' + "[" * depth + "]" * depth
                                   + "}").encode()
    if how == "garbage":
        return "garbage", draw(st.binary(max_size=3000))
    cut = draw(st.integers(0, len(text) - 1))
    return f"truncated at {cut}", text[:cut].encode()


def test_the_trajectory_fixture_is_valid(tmp_path):
    path = tmp_path / "t.json"
    path.write_text(json.dumps(VALID_TRAJECTORY))
    assert load_trajectory(path).duration_s == pytest.approx(0.4)


@given(case=trajectory_mutations())
def test_every_broken_trajectory_file_is_rejected_in_one_line(case):
    what, content = case
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "t.json"
        path.write_bytes(content)
        start = time.perf_counter()
        with pytest.raises(InputError) as info:
            load_trajectory(path)
        assert time.perf_counter() - start <= MAX_CASE_S, what
        message = str(info.value)
        assert "\n" not in message and len(message) < 600, (what, message)
        assert info.value.field, what


# --- CLI arguments ---------------------------------------------------------------------

NOT_INTEGERS = ["", "abc", "1.5", "1e3", "0x10", "--", "nan", "one"]
NOT_FLOATS = ["", "abc", "nan", "inf", "-inf", "1,5", "0x1p"]
BAD_SEEDS = [*NOT_INTEGERS, "-1", "-100", str(2**31), "9" * 30]
BAD_POSITIVE_INTS = [*NOT_INTEGERS, "0", "-1", "-7"]
# (valid prefix, option, bad values): only the option's value is wrong.
ARGUMENTS: list[tuple[list[str], str, list[str]]] = [
    (["plan", "C211"], "--seed", BAD_SEEDS),
    (["plan", "C211"], "--time-limit", [*NOT_FLOATS, "0", "-1"]),
    (["plan", "C211"], "--speed", [*NOT_FLOATS, "0", "-0.5", "1.5"]),
    (["plan", "C211"], "--planner", ["", "ff", "FD", "lama"]),
    (["run", "C211"], "--seed", BAD_SEEDS),
    (["run", "C211"], "--attempts", BAD_POSITIVE_INTS),
    (["run", "C211"], "--feedback", ["", "closed", "STATE"]),
    (["run", "C211"], "--video", ["clip.avi", "clip", "clip.mp4.txt"]),
    (["perceive", "--from-sim", "C211", "--save", "snap"], "--seed", BAD_SEEDS),
    (["perceive", "--from-sim", "C211", "--save", "snap"], "--camera-height",
     [*NOT_FLOATS, "0", "0.1", "5"]),
    (["perceive", "snap"], "--detector", ["", "yolo", "sam"]),
    (["bench", "planning"], "--runs", BAD_POSITIVE_INTS),
    (["bench", "planning"], "--sizes", BAD_POSITIVE_INTS),
    (["bench", "planning"], "--seeds", BAD_POSITIVE_INTS),
    (["bench", "planning"], "--time-limit", [*NOT_FLOATS, "0"]),
    (["bench", "refinement", "C211"], "--seed", BAD_SEEDS),
    (["bench", "rollout", "C211"], "--seed", BAD_SEEDS),
    (["bench", "rollout", "C211"], "--attempts", BAD_POSITIVE_INTS),
    (["bench", "scenes", "C211"], "--seeds", BAD_POSITIVE_INTS),
    (["bench", "scenes", "C211"], "--seed", BAD_SEEDS),
    (["bench", "scenes", "C211"], "--workers", BAD_POSITIVE_INTS),
    (["bench", "scenes", "C211"], "--attempts", BAD_POSITIVE_INTS),
    (["bench", "scenes", "C211"], "--perturb-xy-m", [*NOT_FLOATS, "-0.01", "1"]),
    (["bench", "scenes", "C211"], "--perturb-yaw-deg", [*NOT_FLOATS, "-1", "90"]),
    (["bench", "scenes", "C211"], "--compare", ["nosuchdir", "."]),
    (["bench", "faults", "C211"], "--ray", ["not an address", "http://x", "host:port"]),
    (["bench", "faults", "C211"], "--conditions", ["", "rain", "ALL"]),
    (["bench", "faults", "C211"], "--attempts", BAD_POSITIVE_INTS),
    (["bench", "primitives"], "--trials", BAD_POSITIVE_INTS),
    (["bench", "primitives"], "--studies", ["", "grasp", "all"]),
    (["bench", "primitives"], "--heights-mm", [*NOT_FLOATS, "0", "-5", "1000"]),
    (["bench", "primitives"], "--gsms", [*NOT_FLOATS, "10", "900"]),
    (["bench", "primitives"], "--angles-deg", [*NOT_FLOATS, "-3", "90"]),
    (["bench", "perception"], "--seeds", BAD_SEEDS),
]
POSITIONAL = [(["run"], ["nosuchdesk", "C999", "c211", "scene.json", ""]),
              (["plan"], ["nosuchdesk", "missing.json", ""]),
              (["bench", "rollout"], ["C999", "demo2"]),
              (["bench", "scenes"], ["C999", "C21", "c211"]),
              (["bench", "refinement"], ["C999"]),
              (["bench", "perception"], ["C999"]),
              ([], ["tidy", "plan2", "--version-x", "bench"]),
              (["bench"], ["speed", "scene"]),
              (["plan", "C211"], ["--no-such-option", "--out"]),
              (["run", "C211"], ["--gui=yes", "--json=1"])]


@st.composite
def bad_arguments(draw: st.DrawFn) -> list[str]:
    """An argument list with exactly one bad value, option or name in it."""
    if draw(st.booleans()):
        prefix, option, values = draw(st.sampled_from(ARGUMENTS))
        value = draw(st.sampled_from(values))
        form = draw(st.sampled_from(["split", "equals"]))
        return [*prefix, f"{option}={value}"] if form == "equals" else [*prefix, option, value]
    prefix, values = draw(st.sampled_from(POSITIONAL))
    return [*prefix, draw(st.sampled_from(values))]


@given(argv=bad_arguments())
def test_every_bad_argument_is_rejected_in_one_line(argv):
    with tempfile.TemporaryDirectory() as folder:
        cwd = os.getcwd()
        os.chdir(folder)
        try:
            result = call_cli(argv)
            assert_rejected(result, what=" ".join(argv))
            assert listing(Path(folder)) == [], argv
        finally:
            os.chdir(cwd)


# --- one by one: huge files, not-files ------------------------------------------------

def test_a_fifo_a_directory_and_a_device_given_as_a_scene_are_rejected(tmp_path):
    fifo = tmp_path / "scene.json"
    os.mkfifo(fifo)  # opening it would block until a writer came
    folder = tmp_path / "folder.json"
    folder.mkdir()
    for path, kind in ((fifo, "a FIFO"), (folder, "a directory"), (Path("/dev/zero"),
                                                                   "a device")):
        result = call_cli(["plan", str(path)])
        assert_rejected(result, what=str(path))
        assert kind in result.err and "regular file" in result.err


def _write_50_mb(path: Path, head: str) -> None:
    """A 50 MB JSON file: ``head`` then millions of numbers (parsed: ~0.3 GB of objects)."""
    with open(path, "w", encoding="utf-8") as handle:
        handle.write(head + "[")
        chunk = ", ".join(["0.123456789"] * 10_000)
        for _ in range(50_000_000 // len(chunk) + 1):
            handle.write(chunk + ", ")
        handle.write("0]}")
    assert path.stat().st_size > 50_000_000


def test_a_50_mb_scene_file_is_rejected_without_being_read(tmp_path):
    path = tmp_path / "big.json"
    _write_50_mb(path, '{"format": "desk-tamp-scene", "objects": ')
    result, peak_mb = run_child(["plan", str(path)], cwd=tmp_path)
    assert_rejected(result, what="50 MB scene", max_s=COLD_START_S)
    assert "larger than" in result.err
    assert peak_mb < 400  # the interpreter and numpy, nothing of the file
    assert listing(tmp_path) == ["big.json"]


@pytest.mark.slow
def test_a_50_mb_trajectory_file_is_rejected_in_bounded_memory(tmp_path):
    """Trajectory files may be long (a minute of motion is ~11 MB), so a 50 MB one is read:
    rejecting it must still take far less than gigabytes, and seconds."""
    path = tmp_path / "big.json"
    _write_50_mb(path, '{"format": "desk-tamp-trajectory", "version": 1, "segments": ')
    code = ("import sys\nfrom desk_tamp.motion.trajectory import load\n"
            "try:\n    load(sys.argv[1])\nexcept Exception as e:\n"
            "    print(type(e).__name__, e, file=sys.stderr)\n    sys.exit(2)\n")
    result, peak_mb = run_child([str(path)], cwd=tmp_path, code=code)
    assert result.code == 2 and result.err.startswith("TrajectoryFileError"), result
    assert result.err.count("\n") == 1 and "Traceback" not in result.err
    assert peak_mb < MAX_PEAK_RSS_MB, peak_mb
    assert result.wall_s < COLD_START_S, result.wall_s  # interpreter start included
