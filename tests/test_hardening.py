"""Hardening (issue 9): bad input gets a clear answer, and no work is lost.

The contract (DESIGN.md, the command line): bad input or usage exits 2 with a short message on
stderr naming the file or option and what is expected, never a traceback unless asked for
(``--debug`` or ``PLANAR_BIPED_DEBUG=1``), and writes no output file. The gait-file reader
either returns a valid :class:`Gait` or raises a one-line :class:`GaitFileError`, whatever the
file holds (property-based, derandomized). A sweep stopped by SIGTERM keeps every finished gait
and resumes without recomputing it. Every output file goes through ``planar_biped.files``.

``main(argv)`` runs in-process; stderr is captured at the file-descriptor level (``capfd``),
which also sees what C++ libraries (urdfdom, IPOPT) print: what a user's terminal shows.
"""

from __future__ import annotations

import ast
import copy
import json
import math
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.gaits import optimal_gait
from support.states import HUMAN_URDF
from support.urdfs import PENDULUM

from planar_biped.cli import main
from planar_biped.errors import GaitFileError
from planar_biped.gait import GAITS, METRICS, Gait, load_gait, save_gait
from planar_biped.study.results import FORMAT, VERSION, SweepInterrupted, SweepResult
from planar_biped.study.sweep import run_sweep

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "planar_biped"
ERROR_PREFIX = "planar-biped: error: "


@pytest.fixture(autouse=True)
def _no_debug(monkeypatch: pytest.MonkeyPatch) -> None:
    """Tracebacks are only shown on request; make sure the environment does not request it."""
    monkeypatch.delenv("PLANAR_BIPED_DEBUG", raising=False)


@pytest.fixture(scope="module")
def gait_doc() -> dict[str, Any]:
    """The gait-file contents (a dict) of the optimal walking gait at 2 m/s."""
    return optimal_gait("walking", 2.0).to_dict()


def _write_json(path: Path, doc: Any) -> Path:
    path.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory, gait_doc: dict[str, Any]) -> dict[str, str]:
    """The bad (and one good) input files of the CLI cases, by placeholder name."""
    folder = tmp_path_factory.mktemp("inputs")
    good = save_gait(optimal_gait("walking", 2.0), folder / "gait.json")
    text = good.read_text(encoding="utf-8")
    (folder / "truncated.json").write_text(text[: len(text) // 2], encoding="utf-8")
    (folder / "garbage.json").write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe not json")
    _write_json(folder / "foreign.json", {"format": "someone.else", "version": 1, "data": []})
    _write_json(folder / "future.json", {**gait_doc, "version": 2})
    gone = folder / "gone.urdf"
    _write_json(
        folder / "urdf_gone.json", {**gait_doc, "robot": {**gait_doc["robot"], "urdf": str(gone)}}
    )
    copy_urdf = folder / "edited.urdf"
    changed = {**gait_doc, "robot": {**gait_doc["robot"], "urdf": str(copy_urdf)}}
    _write_json(folder / "urdf_changed.json", changed)
    human = HUMAN_URDF.read_text(encoding="utf-8")
    assert 'value="54.24"' in human, "the edit below needs the trunk mass in the URDF"
    copy_urdf.write_text(human.replace('value="54.24"', 'value="54.25"', 1), encoding="utf-8")
    (folder / "malformed.urdf").write_text(human[:2000], encoding="utf-8")
    (folder / "pendulum.urdf").write_text(PENDULUM, encoding="utf-8")
    (folder / "a_file").write_text("not a folder\n", encoding="utf-8")
    names = {
        "gait": good,
        "missing_gait": folder / "nowhere.json",
        "truncated": folder / "truncated.json",
        "garbage": folder / "garbage.json",
        "foreign": folder / "foreign.json",
        "future": folder / "future.json",
        "urdf_gone": folder / "urdf_gone.json",
        "urdf_changed": folder / "urdf_changed.json",
        "missing_urdf": folder / "missing.urdf",
        "malformed_urdf": folder / "malformed.urdf",
        "pendulum_urdf": folder / "pendulum.urdf",
        "under_a_file": folder / "a_file" / "out.json",
        "inputs": folder,
    }
    return {k: str(v) for k, v in names.items()}


# ---- the CLI cases ----------------------------------------------------------------------------
# case: (argv with {placeholders}, words the error line must contain). {out}, {out_dir}, {html}
# and {tmp} are in the test's own (empty) tmp_path; the others are the `inputs` files. Cases
# already in test_cli_optimize.py (negative, zero and non-numeric --speed, negative --cp,
# missing --robot URDF, unknown option of optimize) and test_cli_check_robot.py (missing,
# malformed and non-biped URDFs, missing argument) are not repeated.

GAIT_FILES = {  # placeholder: a word of the message
    "missing_gait": "not found",
    "truncated": "not valid JSON",
    "garbage": "cannot read gait file",
    "foreign": "not a planar_biped gait file",
    "future": "version 2",
}
GAIT_URDF = {"urdf_gone": "gone.urdf", "urdf_changed": "has changed"}

OPT = "optimize walking --out {out} --speed 2"  # + options (a later --speed wins)
SWEEP = "sweep --out {out_dir} --speeds 2"  # + options (a later --speeds wins)


def case(command: str, *words: str) -> tuple[list[str], list[str]]:
    """A CLI case: the command line (shell words, with {placeholders}), words of the error."""
    return shlex.split(command), list(words)


CASES: dict[str, tuple[list[str], list[str]]] = {
    # top level
    "no command": case("", "required", "command"),
    "unknown command": case("hop", "hop", "invalid choice"),
    # optimize
    "optimize: no arguments": case("optimize", "required", "gait", "--speed"),
    "optimize: missing --speed": case("optimize walking --out {out}", "--speed", "required"),
    "optimize: --speed without a value": case("optimize walking --speed", "--speed", "expected"),
    "optimize: unknown gait": case("optimize hopping --speed 2", "hopping", "walking"),
    "optimize: NaN speed": case(OPT + " --speed nan", "speed", "finite"),
    "optimize: infinite speed": case(OPT + " --speed inf", "speed", "finite"),
    "optimize: NaN --cp": case(OPT + " --cp nan", "c_P", "finite"),
    "optimize: non-numeric --cp": case(OPT + " --cp x", "--cp", "invalid float"),
    "optimize: zero --mu": case(OPT + " --mu 0", "mu", "positive"),
    "optimize: --degree 0": case(OPT + " --degree 0", "--degree", "at least 4"),
    "optimize: --nodes 1": case(OPT + " --nodes 1", "--nodes", "at least 2"),
    "optimize: malformed URDF": case(OPT + " --robot {malformed_urdf}", "malformed.urdf", "XML"),
    "optimize: not a planar biped": case(OPT + " --robot {pendulum_urdf}", "pendulum", "4 joints"),
    "optimize: unknown robot name": case(OPT + " --robot bogus", "bogus", "human_five_link"),
    "optimize: --out is a folder": case(OPT + " --out {tmp}", "--out", "folder"),
    "optimize: --out under a file": case(OPT + " --out {under_a_file}", "a_file", "cannot write"),
    **{
        f"optimize: --warm {name} gait file": case(OPT + " --warm {" + name + "}", word)
        for name, word in GAIT_FILES.items()
    },
    # sweep
    "sweep: --speeds 2:1:0.1 (stop < start)": case(
        SWEEP + " --speeds 2:1:0.1", "2:1:0.1", "stop >="
    ),
    "sweep: --speeds 1:2 (no step)": case(SWEEP + " --speeds 1:2", "--speeds", "start:stop:step"),
    "sweep: --speeds a:b:c": case(SWEEP + " --speeds a:b:c", "--speeds", "a:b:c", "start:stop"),
    "sweep: --speeds 1:2:0 (zero step)": case(SWEEP + " --speeds 1:2:0", "--speeds", "step > 0"),
    "sweep: --speeds 1:2:-0.1": case(SWEEP + " --speeds 1:2:-0.1", "--speeds", "step > 0"),
    "sweep: --speeds 1:inf:0.1": case(SWEEP + " --speeds 1:inf:0.1", "--speeds", "start:stop"),
    "sweep: --speeds 1:2:1e-12 (10^12 speeds)": case(SWEEP + " --speeds 1:2:1e-12", "at most"),
    "sweep: --speeds abc": case(SWEEP + " --speeds abc", "--speeds", "abc"),
    "sweep: --speeds=-1,2 (negative)": case(SWEEP + " --speeds=-1,2", "--speeds", "positive"),
    "sweep: --speeds -1,2 (looks like an option)": case(SWEEP + " --speeds -1,2", "--speeds"),
    "sweep: --speeds 0": case(SWEEP + " --speeds 0", "--speeds", "positive"),
    "sweep: --speeds nan": case(SWEEP + " --speeds nan", "--speeds", "positive"),
    "sweep: empty --speeds": case(SWEEP + " --speeds ''", "--speeds", "positive"),
    "sweep: --speeds without a value": case("sweep --speeds", "--speeds", "expected"),
    "sweep: unknown gait": case(SWEEP + " --gaits walking,hop", "--gaits", "walking, running"),
    "sweep: negative --cp": case(SWEEP + " --cp -1", "c_P", "non-negative"),
    "sweep: non-numeric --cp": case(SWEEP + " --cp x", "--cp", "invalid float"),
    "sweep: negative --mu": case(SWEEP + " --mu -1", "mu", "positive"),
    "sweep: --jobs 0": case(SWEEP + " --jobs 0", "--jobs", "at least 1"),
    "sweep: --jobs -3": case(SWEEP + " --jobs -3", "--jobs", "at least 1"),
    "sweep: --jobs x": case(SWEEP + " --jobs x", "--jobs", "invalid int"),
    "sweep: missing URDF": case(SWEEP + " --robot {missing_urdf}", "missing.urdf", "not found"),
    "sweep: malformed URDF": case(SWEEP + " --robot {malformed_urdf}", "malformed.urdf", "XML"),
    "sweep: not a planar biped": case(SWEEP + " --robot {pendulum_urdf}", "pendulum", "4 joints"),
    "sweep: --out is a file": case(SWEEP + " --out {gait}", "output folder", "gait.json"),
    "sweep: unknown option": case(SWEEP + " --bogus", "--bogus"),
    # calibrate
    "calibrate: negative speed": case("calibrate --speed -1", "speed", "positive"),
    "calibrate: zero speed": case("calibrate --speed 0", "speed", "positive"),
    "calibrate: non-numeric speed": case("calibrate --speed fast", "--speed", "invalid float"),
    "calibrate: NaN speed": case("calibrate --speed nan", "speed", "finite"),
    "calibrate: negative target": case("calibrate --target -1", "--target", "positive"),
    "calibrate: NaN target": case("calibrate --target nan", "--target", "positive"),
    "calibrate: unknown quantity": case("calibrate --quantity u_max", "--quantity", "w_stat"),
    "calibrate: missing URDF": case("calibrate --robot {missing_urdf}", "missing.urdf", "found"),
    "calibrate: malformed URDF": case("calibrate --robot {malformed_urdf}", "malformed", "XML"),
    "calibrate: not a planar biped": case("calibrate --robot {pendulum_urdf}", "pendulum", "4 j"),
    "calibrate: --cp is not its option": case("calibrate --cp 0.01", "--cp"),
    "calibrate: --speed without a value": case("calibrate --speed", "--speed", "expected"),
    # simulate
    **{
        f"simulate: {name} gait file": case("simulate {" + name + "}", word)
        for name, word in {**GAIT_FILES, **GAIT_URDF}.items()
    },
    "simulate: a folder as gait file": case("simulate {inputs}", "gait file", "is a folder"),
    "simulate: --steps 0": case("simulate {gait} --steps 0", "--steps", "1"),
    "simulate: --steps -2": case("simulate {gait} --steps -2", "--steps", "1"),
    "simulate: --steps x": case("simulate {gait} --steps x", "--steps", "invalid int"),
    "simulate: --perturb nan": case("simulate {gait} --perturb nan", "--perturb", "non-negative"),
    "simulate: --perturb -1": case("simulate {gait} --perturb -1", "--perturb", "non-negative"),
    "simulate: missing gait argument": case("simulate", "required", "gait"),
    "simulate: unknown option": case("simulate {gait} --bogus", "--bogus"),
    # replay
    **{
        f"replay: {name} gait file": case("replay {" + name + "} --html {html}", word)
        for name, word in {**GAIT_FILES, **GAIT_URDF}.items()
    },
    "replay: --steps 0": case("replay {gait} --steps 0 --html {html}", "--steps", "at least 1"),
    "replay: --html is a folder": case("replay {gait} --html {tmp}", "--html", "folder"),
    "replay: --html under a file": case("replay {gait} --html {under_a_file}", "cannot write"),
    "replay: missing gait argument": case("replay", "required", "gait"),
    "replay: unknown option": case("replay {gait} --bogus", "--bogus"),
    # check-robot
    "check-robot: a gait file as URDF": case("check-robot {gait}", "gait.json", "XML"),
    "check-robot: unknown robot name": case("check-robot bogus", "bogus", "human_five_link"),
    "check-robot: unknown option": case("check-robot human_five_link --bogus", "--bogus"),
}


def _argv(template: list[str], inputs: dict[str, str], tmp: Path) -> list[str]:
    places = {
        **inputs,
        "out": str(tmp / "out.json"),
        "out_dir": str(tmp / "sweep"),
        "html": str(tmp / "replay.html"),
        "tmp": str(tmp),
    }
    return [arg.format(**places) for arg in template]


def _snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    """Every file under a folder with its size and modification time."""
    return {
        str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in folder.rglob("*")
    }


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_exits_2_with_a_short_message_and_writes_nothing(
    case: str, inputs: dict[str, str], tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """Bad input: exit 2, one or two stderr lines naming the problem, no traceback, no file."""
    template, words = CASES[case]
    before = _snapshot(Path(inputs["inputs"]))
    status = main(_argv(template, inputs, tmp_path))
    _, err = capfd.readouterr()
    assert status == 2, err
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert 1 <= len(lines) <= 2, err
    assert lines[-1].startswith(ERROR_PREFIX), err
    assert len(lines[-1]) < 300, "a short message"
    for word in words:
        assert word in lines[-1], f"{word!r} not in {lines[-1]!r}"
    assert list(tmp_path.iterdir()) == [], "bad input wrote an output file"
    assert _snapshot(Path(inputs["inputs"])) == before, "bad input changed an input file"


DEBUG_CASES = [
    "simulate: truncated gait file",
    "sweep: --speeds 2:1:0.1 (stop < start)",
    "optimize: malformed URDF",
]


@pytest.mark.parametrize("case", DEBUG_CASES)
def test_debug_option_shows_the_traceback(
    case: str, inputs: dict[str, str], tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """``--debug`` keeps exit status 2 and the error line, and adds the traceback."""
    template, words = CASES[case]
    status = main(["--debug", *_argv(template, inputs, tmp_path)])
    _, err = capfd.readouterr()
    assert status == 2
    assert "Traceback (most recent call last)" in err
    assert err.strip().splitlines()[-1].startswith(ERROR_PREFIX)
    assert all(word in err for word in words)


@pytest.mark.parametrize("value, shown", [("1", True), ("0", False), ("", False)])
def test_debug_environment_variable_shows_the_traceback(
    value: str,
    shown: bool,
    inputs: dict[str, str],
    monkeypatch: pytest.MonkeyPatch,
    capfd: pytest.CaptureFixture[str],
) -> None:
    """PLANAR_BIPED_DEBUG=1 shows the traceback of bad input; 0 or empty does not."""
    monkeypatch.setenv("PLANAR_BIPED_DEBUG", value)
    assert main(["simulate", inputs["future"]]) == 2
    _, err = capfd.readouterr()
    assert ("Traceback" in err) == shown
    assert "version 2" in err.strip().splitlines()[-1]


def test_sweep_exit_status_names_the_signal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]
) -> None:
    """An interrupted sweep exits 128 + signal: 130 for Ctrl-C, 143 for SIGTERM."""
    import planar_biped.study.sweep

    for signum in (signal.SIGINT, signal.SIGTERM):
        stopped = SweepResult(tmp_path, {"walking": []}, None, "", 0, 0, interrupted=True)

        def interrupted(*_args, _signum=signum, _stopped=stopped, **_kwargs):
            raise SweepInterrupted(_stopped, _signum)

        monkeypatch.setattr(planar_biped.study.sweep, "run_sweep", interrupted)
        assert main(["sweep", "--speeds", "2", "--out", str(tmp_path)]) == 128 + signum
        _, err = capfd.readouterr()
        assert "sweep interrupted" in err and "Traceback" not in err


# ---- the gait-file reader under mutation (property-based) -------------------------------------

SETTINGS = settings(
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=150,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
ROBOT_KEYS = ("name", "urdf", "urdf_sha256", "mass")
OPTIONAL = {("top", "solver"), ("trajectory", "stance_leg")}  # keys a file may leave out

json_scalars = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.integers(-(10**400), 10**400)  # beyond the float range
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
)
json_values = st.recursive(
    json_scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)


def _json_type(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int | float):
        return "number"
    return type(value).__name__  # str, list, dict


@pytest.fixture(scope="module")
def scratch() -> Iterator[Path]:
    """A folder for the mutated files (hypothesis reuses it across examples)."""
    with tempfile.TemporaryDirectory(prefix="hardening_") as folder:
        yield Path(folder)


@pytest.fixture(scope="module")
def gait_text(gait_doc: dict[str, Any]) -> str:
    return json.dumps(gait_doc, indent=1) + "\n"


def assert_valid_gait(gait: Gait) -> None:
    """A Gait whose fields have the contract's types and shapes, and that saves and reloads."""
    assert isinstance(gait, Gait)
    assert gait.gait in GAITS
    for value in (gait.speed, gait.c_P, gait.mu):
        assert isinstance(value, int | float) and not isinstance(value, bool)
        assert math.isfinite(value)
    assert isinstance(gait.converged, bool)
    assert isinstance(gait.robot, dict) and set(ROBOT_KEYS) <= set(gait.robot)
    assert set(METRICS) <= set(gait.metrics)
    assert all(type(v) is float for v in gait.metrics.values())
    assert isinstance(gait.parameters, dict) and isinstance(gait.solver, dict)
    traj = gait.trajectory
    n = len(traj.t)
    assert n >= 2 and np.all(np.diff(traj.t) > 0)
    for name, width in (("q", 7), ("v", 7), ("a", 7), ("u", 4), ("grf", 2)):
        arr = getattr(traj, name)
        assert arr.shape == (n, width) and np.all(np.isfinite(arr))
    assert len(traj.phase) == n and set(traj.phase) <= {"stance", "flight"}
    assert len(traj.coordinates) == 7 and all(isinstance(c, str) for c in traj.coordinates)
    assert len(traj.legs) == 2 and all(len(leg) == 2 for leg in traj.legs)
    assert all(isinstance(name, str) for leg in traj.legs for name in leg)
    assert len(traj.feet) == 2 and all(isinstance(f, str) for f in traj.feet)
    assert traj.stance_leg in (0, 1)
    text = json.dumps(gait.to_dict())
    assert json.dumps(Gait.from_dict(json.loads(text)).to_dict()) == text


def load_or_clean_error(path: Path) -> Gait | None:
    """load_gait's answer: a valid Gait, or None after a one-line GaitFileError."""
    try:
        gait = load_gait(path)
    except GaitFileError as exc:
        assert_one_line(exc)
        return None
    assert_valid_gait(gait)
    return gait


def assert_one_line(exc: BaseException) -> None:
    message = str(exc)
    assert message and "\n" not in message and "\r" not in message, repr(message)
    assert len(message) < 600, message[:600]


def _sections(doc: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {
        "top": doc,
        "robot": doc["robot"],
        "metrics": doc["metrics"],
        "parameters": doc["parameters"],
        "trajectory": doc["trajectory"],
    }


def _keys(doc: dict[str, Any]) -> list[tuple[str, str]]:
    return [(s, k) for s, d in _sections(doc).items() for k in sorted(d)]


@st.composite
def deleted_keys(draw, doc: dict[str, Any]) -> tuple[dict[str, Any], str, str]:
    section, key = draw(st.sampled_from(_keys(doc)))
    mutated = copy.deepcopy(doc)
    del _sections(mutated)[section][key]
    return mutated, section, key


@st.composite
def replaced_values(draw, doc: dict[str, Any]) -> tuple[dict[str, Any], str]:
    """One value (a key of a section, or one sample of a trajectory array) of another type;
    and the section it was in ("samples" for an element of a trajectory array)."""
    mutated = copy.deepcopy(doc)
    section = "samples"
    if draw(st.booleans()):
        section, key = draw(st.sampled_from(_keys(doc)))
        holder, index = _sections(mutated)[section], key
    else:
        name = draw(st.sampled_from(["t", "phase", "q", "v", "a", "u", "grf"]))
        rows = mutated["trajectory"][name]
        holder, index = rows, draw(st.integers(0, len(rows) - 1))
        if isinstance(holder[index], list):
            holder, index = holder[index], draw(st.integers(0, len(holder[index]) - 1))
    old = _json_type(holder[index])
    holder[index] = draw(json_values.filter(lambda v: _json_type(v) != old))
    return mutated, section


@given(data=st.data())
@SETTINGS
def test_a_deleted_key_gives_a_gait_file_error(
    data: st.DataObject, gait_doc: dict[str, Any], scratch: Path
) -> None:
    """Without a required key the reader raises a one-line GaitFileError, never another error."""
    mutated, section, key = data.draw(deleted_keys(gait_doc))
    gait = load_or_clean_error(_write_json(scratch / "deleted.json", mutated))
    if section != "parameters" and (section, key) not in OPTIONAL:  # parameters: simulate's check
        assert gait is None, f"{section}.{key} deleted, yet the file loaded"


@given(data=st.data())
@SETTINGS
def test_a_value_of_another_type_gives_a_gait_or_a_gait_file_error(
    data: st.DataObject, gait_doc: dict[str, Any], scratch: Path
) -> None:
    """A value replaced by JSON of another type (NaN, inf, huge integers): a valid Gait or a
    GaitFileError; and always the error for a top-level or trajectory field (their types are
    fixed: "converged": "false" is not a converged gait)."""
    mutated, section = data.draw(replaced_values(gait_doc))
    path = scratch / "replaced.json"
    path.write_text(json.dumps(mutated, allow_nan=True), encoding="utf-8")
    gait = load_or_clean_error(path)
    if section in ("top", "trajectory"):
        assert gait is None, "a field of the wrong type was accepted"


@given(data=st.data())
@SETTINGS
def test_a_truncated_file_gives_a_gait_file_error(
    data: st.DataObject, gait_text: str, scratch: Path
) -> None:
    """A file cut anywhere before its closing brace is rejected with a one-line GaitFileError."""
    cut = data.draw(st.integers(0, len(gait_text) - 1))
    path = scratch / "truncated.json"
    path.write_text(gait_text[:cut], encoding="utf-8")
    gait = load_or_clean_error(path)
    if cut < len(gait_text.rstrip()):
        assert gait is None, f"cut at {cut} of {len(gait_text)}, yet the file loaded"


@given(data=st.data())
@SETTINGS
def test_flipped_bytes_give_a_gait_or_a_gait_file_error(
    data: st.DataObject, gait_text: str, scratch: Path
) -> None:
    """Random bytes flipped (half of them in the header, where the keys are): Gait or error."""
    raw = bytearray(gait_text.encode("utf-8"))
    header = gait_text.index('"t":')  # everything before the sample arrays
    where = st.integers(0, header) | st.integers(0, len(raw) - 1)
    for position, mask in data.draw(
        st.lists(st.tuples(where, st.integers(1, 255)), min_size=1, max_size=8)
    ):
        raw[position] ^= mask
    path = scratch / "flipped.json"
    path.write_bytes(bytes(raw))
    load_or_clean_error(path)


def test_pathological_json_gives_a_gait_file_error(scratch: Path) -> None:
    """Deep nesting and integers beyond the digit limit are GaitFileErrors, not Python errors."""
    for name, text in {
        "deep": "[" * 100_000 + "]" * 100_000,
        "huge_int": '{"format": "planar_biped.gait", "version": ' + "9" * 5000 + "}",
        "empty": "",
    }.items():
        path = scratch / f"{name}.json"
        path.write_text(text, encoding="utf-8")
        with pytest.raises(GaitFileError) as info:
            load_gait(path)
        assert_one_line(info.value)


@pytest.mark.parametrize(
    "section, key, value",
    [
        ("top", "speed", 10**400),
        ("metrics", "cot", 10**400),
        ("trajectory", "stance_leg", math.inf),
        ("trajectory", "t", [10**400] * 2),
    ],
)
def test_numbers_beyond_the_float_range_give_a_gait_file_error(
    section: str, key: str, value: Any, gait_doc: dict[str, Any], scratch: Path
) -> None:
    """An integer of 401 digits (valid JSON) or Infinity where a float goes: GaitFileError."""
    mutated = copy.deepcopy(gait_doc)
    _sections(mutated)[section][key] = value
    path = scratch / "huge.json"
    path.write_text(json.dumps(mutated, allow_nan=True), encoding="utf-8")
    with pytest.raises(GaitFileError) as info:
        load_gait(path)
    assert_one_line(info.value)


SECTION_KEYS = {
    "top": ["format", "version", "gait", "speed", "c_P", "mu", "converged", "robot",
            "metrics", "parameters", "solver", "trajectory"],
    "robot": list(ROBOT_KEYS),
    "metrics": list(METRICS),
    "trajectory": ["coordinates", "legs", "stance_leg", "feet", "t", "phase", "q", "v", "a",
                   "u", "grf"],
}  # fmt: skip


@st.composite
def random_sections(draw, doc: dict[str, Any]) -> dict[str, Any]:
    """The real file with one section replaced by a random dict of (mostly) its own keys."""
    section = draw(st.sampled_from(sorted(SECTION_KEYS)))
    keys = st.sampled_from(SECTION_KEYS[section]) | st.text(max_size=6)
    random = draw(st.dictionaries(keys, json_values, max_size=len(SECTION_KEYS[section]) + 2))
    if section == "top":
        return random if draw(st.booleans()) else {**random, "format": FORMAT, "version": VERSION}
    mutated = copy.deepcopy(doc)
    mutated[section] = random
    return mutated


@given(data=st.data())
@SETTINGS
def test_gait_from_dict_on_random_json_gives_a_gait_or_a_gait_file_error(
    data: st.DataObject, gait_doc: dict[str, Any]
) -> None:
    """Gait.from_dict on random JSON-like values and dicts: a valid Gait or a GaitFileError."""
    value = data.draw(json_values | random_sections(gait_doc))
    try:
        gait = Gait.from_dict(value)
    except GaitFileError as exc:
        assert_one_line(exc)
    else:
        assert_valid_gait(gait)


def test_the_unmutated_file_is_a_valid_gait(gait_doc: dict[str, Any], scratch: Path) -> None:
    """The baseline of the properties: the real file loads and passes every validity check."""
    assert load_or_clean_error(_write_json(scratch / "real.json", gait_doc)) is not None


# ---- interruption by SIGTERM ------------------------------------------------------------------


@pytest.mark.slow
def test_sigterm_stops_a_sweep_cleanly_and_it_resumes(tmp_path: Path) -> None:
    """SIGTERM mid-sweep: exit 143, finished gaits intact, no temporary, rerun reuses them."""
    out = tmp_path / "sweep"
    # eleven speeds: the signal lands among the points, not at the process's exit (three
    # walking points took 1.4 s from the first file to the end, and a SIGTERM sent as the
    # process ended found it gone: exit 0)
    speeds = [round(1.5 + 0.1 * k, 1) for k in range(11)]
    cmd = [sys.executable, "-m", "planar_biped.cli", "sweep", "--speeds", "1.5:2.5:0.1",
           "--gaits", "walking", "--out", str(out)]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop("PLANAR_BIPED_DEBUG", None)
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    deadline = time.time() + 300
    while (
        time.time() < deadline
        and proc.poll() is None
        and not list((out / "gaits").glob("walking_*.json"))
    ):
        time.sleep(0.02)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    assert list((out / "gaits").glob("walking_*.json")), "no gait finished in 300 s"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "interrupted" in err and "Traceback" not in err, err
    assert not list(out.rglob("*.tmp")), "a temporary file was left behind"
    files = sorted((out / "gaits").iterdir())
    for path in files:
        load_gait(path)  # every file whole
    finished = [p for p in files if "unconverged" not in p.name]
    doc = json.loads((out / "sweep.json").read_text(encoding="utf-8"))
    assert doc["format"] == "planar_biped.sweep"
    listed = {p["gait_file"] for p in doc["gaits"]["walking"] if p["converged"]}
    assert listed == {f"gaits/{p.name}" for p in finished}
    stamps = {p.name: p.stat().st_mtime_ns for p in finished}
    result = run_sweep(
        out, speeds=speeds, gaits=["walking"], figures=False, progress=lambda _: None
    )
    assert result.reused == len(finished)
    assert result.computed == len(speeds) - len(finished)
    for path in finished:
        assert path.stat().st_mtime_ns == stamps[path.name], f"{path.name} was recomputed"


# ---- every output file is written atomically --------------------------------------------------

WRITERS = {"write_text", "write_bytes", "to_csv", "tofile", "savetxt", "savez", "dump"}


def _non_atomic_writes(source: str) -> list[str]:
    """Calls in a module that write a file directly instead of through planar_biped.files."""
    tree = ast.parse(source)
    buffers = {
        target.id
        for node in ast.walk(tree)
        if isinstance(node, ast.Assign)
        and isinstance(node.value, ast.Call)
        and getattr(node.value.func, "attr", "") in ("BytesIO", "StringIO")
        for target in node.targets
        if isinstance(target, ast.Name)
    }
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        name = func.id if isinstance(func, ast.Name) else getattr(func, "attr", "")
        args = [*node.args, *(k.value for k in node.keywords if k.arg == "mode")]
        modes = [a.value for a in args if isinstance(a, ast.Constant) and isinstance(a.value, str)]
        if name == "open" and any(set(m) & set("wax+") for m in modes):
            found.append(f"line {node.lineno}: open(..., {modes})")
        elif name in WRITERS or (name == "save" and getattr(func.value, "id", "") == "np"):
            found.append(f"line {node.lineno}: {name}(...)")
        elif name == "savefig" and not (
            node.args and isinstance(node.args[0], ast.Name) and node.args[0].id in buffers
        ):
            found.append(f"line {node.lineno}: savefig to a path")
    return found


def test_an_interrupt_as_the_temporary_file_is_made_leaves_nothing_behind(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, ctrl_c_raises: None
) -> None:
    """Ctrl-C the instant the temporary file exists (the sweep's interruption test once found
    one left there): the file is removed and the target untouched. The interrupt is raised
    while the writer waits for it (5 s at most), never later, whatever the machine's load."""
    from planar_biped.files import atomic_write_text

    target = tmp_path / "sweep.csv"
    target.write_text("old")
    real_open = os.open

    def interrupted(path: Any, flags: int, *args: Any) -> int:
        fd = real_open(path, flags, *args)
        if str(path).endswith(".tmp"):
            os.kill(os.getpid(), signal.SIGINT)  # Python raises it at its next instruction
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:
                time.sleep(0.001)
        return fd

    monkeypatch.setattr(os, "open", interrupted)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(target, "new")
    monkeypatch.undo()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.csv"]
    assert target.read_text() == "old"


def test_every_output_file_is_written_atomically() -> None:
    """No module but planar_biped/files.py writes a file itself (temporary file + rename)."""
    offenders = {
        path.name: found
        for path in sorted(PACKAGE.glob("*.py"))
        if path.name != "files.py"
        and (found := _non_atomic_writes(path.read_text(encoding="utf-8")))
    }
    assert offenders == {}
    assert _non_atomic_writes("open(p, 'w').write(x)\nPath(p).write_text(x)\nfig.savefig('a.png')")
