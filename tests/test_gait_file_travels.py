"""A gait file travels: moved away from its URDF, it is checked with plain Pinocchio from the
file alone (the URDF text it carries), and simulated and replayed by the package.

The plain-Pinocchio check is ``support.independent.check_gait_file`` run on the URDF written
from the file's own ``robot.urdf_text`` (its sha256 checked first), nothing of planar_biped.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
from pathlib import Path

import pytest
from support.gaits import optimal_gait
from support.independent import check_gait_file
from support.states import HUMAN_URDF

from planar_biped.cli import main
from planar_biped.errors import GaitFileError
from planar_biped.gait import load_gait, robot_of, save_gait


def check_gait_file_alone(path: Path, scratch: Path) -> list[str]:
    """Every problem of the gait file at ``path``, checked from the file alone.

    The URDF is the file's ``robot.urdf_text`` (which must match ``robot.urdf_sha256``),
    written to ``scratch``; the rest is the independent plain-Pinocchio check.
    """
    doc = json.loads(path.read_text())
    text = doc["robot"].get("urdf_text")
    if not text:
        return ["the file carries no urdf_text"]
    if hashlib.sha256(text.encode("utf-8")).hexdigest() != doc["robot"]["urdf_sha256"]:
        return ["urdf_text does not match urdf_sha256"]
    scratch.mkdir(parents=True, exist_ok=True)
    urdf = scratch / "robot.urdf"
    urdf.write_bytes(text.encode("utf-8"))
    doc["robot"]["urdf"] = str(urdf)
    copy = scratch / path.name
    copy.write_text(json.dumps(doc))
    return check_gait_file(copy)


@pytest.fixture
def moved(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The optimal walking gait computed for robots/r.urdf, saved, its folder of robots gone,
    the file moved to another folder (and the URDF cache in tmp_path)."""
    monkeypatch.setenv("PLANAR_BIPED_CACHE_DIR", str(tmp_path / "cache"))
    robots = tmp_path / "robots"
    robots.mkdir()
    urdf = shutil.copy(HUMAN_URDF, robots / "r.urdf")
    gait = optimal_gait("walking", 2.0)
    gait = dataclasses.replace(gait, robot={**gait.robot, "name": "r", "urdf": str(urdf)})
    saved = save_gait(gait, tmp_path / "made" / "walking.json")
    shutil.rmtree(robots)
    target = tmp_path / "elsewhere" / "walking.json"
    target.parent.mkdir()
    shutil.move(saved, target)
    return target


def test_moved_gait_file_checks_with_plain_pinocchio_from_the_file_alone(moved, tmp_path):
    """No URDF anywhere but inside the file: the independent check finds no problem."""
    assert not (tmp_path / "robots").exists()
    assert check_gait_file_alone(moved, tmp_path / "check") == []


def test_moved_gait_file_uses_its_urdf_copy_with_a_note(moved, tmp_path, capfd):
    """robot_of rebuilds the robot from the embedded URDF (cached by digest), saying so."""
    robot = robot_of(load_gait(moved), relative_to=moved.parent)
    err = capfd.readouterr().err
    assert "not found; using the copy in the gait file" in err and len(err.splitlines()) == 1
    assert robot.urdf_path.is_relative_to(tmp_path / "cache")
    assert robot.urdf_path.read_bytes() == HUMAN_URDF.read_bytes()
    assert robot.name == "r"


def test_moved_gait_file_simulates(moved, capfd):
    """`simulate` of the moved file runs the closed loop on the embedded URDF (exit 0)."""
    assert main(["simulate", str(moved), "--steps", "2", "--no-eigenvalues"]) == 0
    out, err = capfd.readouterr()
    assert "using the copy in the gait file" in err
    assert out.strip().splitlines()[-1].startswith("no file written")


def test_robot_option_overrides_the_urdf_of_the_file(moved, tmp_path, capfd):
    """`simulate --robot URDF` uses the given URDF (same sha256): no note about the copy."""
    assert main(["simulate", str(moved), "--steps", "1", "--no-eigenvalues", "--robot",
                 str(HUMAN_URDF)]) == 0  # fmt: skip
    assert "using the copy" not in capfd.readouterr().err


@pytest.mark.parametrize("command", ["simulate", "replay"])
def test_robot_option_with_another_urdf_is_bad_input(command, moved, tmp_path, capfd):
    """--robot naming a URDF other than the gait's (sha256 differs): exit 2, one line."""
    argv = [command, str(moved), "--robot", "rabbit"]
    if command == "replay":
        argv += ["--html", str(tmp_path / "r.html")]
    assert main(argv) == 2
    err = capfd.readouterr().err.strip()
    assert "--robot rabbit" in err and "sha256" in err and len(err.splitlines()) == 1


def test_an_edited_urdf_text_is_refused(moved, tmp_path):
    """The embedded text must match the recorded sha256 (a hand-edited file is refused)."""
    doc = json.loads(moved.read_text())
    doc["robot"]["urdf_text"] = doc["robot"]["urdf_text"].replace("54.24", "54.25", 1)
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(doc))
    with pytest.raises(GaitFileError, match="urdf_text does not match"):
        robot_of(load_gait(edited))


def test_a_file_without_urdf_text_is_still_read(moved, tmp_path):
    """Readers accept files without the newer optional fields (urdf_text, provenance)."""
    doc = json.loads(moved.read_text())
    del doc["robot"]["urdf_text"], doc["provenance"]
    doc["robot"]["urdf"] = "human_five_link"
    old = tmp_path / "old.json"
    old.write_text(json.dumps(doc))
    gait = load_gait(old)
    assert gait.provenance == {} and robot_of(gait).urdf_path.name == "human_five_link.urdf"
