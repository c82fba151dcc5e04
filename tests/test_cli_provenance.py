"""Provenance and options of the command line (issue 16): --version, --debug anywhere, the
defaults in --help, provenance in gait and sweep files, units in sweep.csv, modes kept.

Cheap: the one optimization is warm-started from the session's cached optimal gait.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import os
import stat
from pathlib import Path

import pytest
from support.gaits import optimal_gait

from planar_biped import files
from planar_biped.cli import main
from planar_biped.defaults import DEFAULT_SETTINGS
from planar_biped.gait import load_gait, save_gait
from planar_biped.model.robot import RobotSpec
from planar_biped.study.results import Point, write_summary

PROVENANCE_KEYS = {"package_version", "git_commit", "command", "created"}


@pytest.fixture(scope="module")
def walking_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The optimal 2 m/s walking gait, saved from Python (no CLI)."""
    return save_gait(optimal_gait("walking", 2.0), tmp_path_factory.mktemp("g") / "w.json")


def _created(value: str) -> datetime.datetime:
    """The ``created`` time of a provenance record: ISO 8601 with the UTC offset."""
    when = datetime.datetime.fromisoformat(value)
    assert when.utcoffset() == datetime.timedelta(0), value
    return when


def test_version_prints_the_package_version(capsys: pytest.CaptureFixture[str]) -> None:
    """`planar-biped --version` prints the installed version and exits 0."""
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"planar-biped {files.package_version()}")


def test_package_version_is_the_installed_distributions() -> None:
    """The version files record is planar_biped.__version__, which must equal the installed
    metadata's (pyproject.toml's): a release that bumps one and not the other fails here."""
    from importlib import metadata

    import planar_biped

    assert files.package_version() == planar_biped.__version__
    assert metadata.version("planar-biped") == planar_biped.__version__


def test_git_commit_is_a_hash_or_none() -> None:
    """The package's git commit: 40 hex digits (maybe "-dirty"), or None; never an error."""
    commit = files.git_commit()
    if commit is not None:
        head = commit.removesuffix("-dirty")
        assert len(head) == 40 and int(head, 16) >= 0


@pytest.mark.parametrize(
    "argv",
    [
        ["--debug", "check-robot", "human_five_link"],
        ["check-robot", "--debug", "human_five_link"],
        ["check-robot", "human_five_link", "--debug"],
    ],
)
def test_debug_is_accepted_anywhere(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    """--debug before or after the subcommand (or its argument) is an option, not an error."""
    assert main(argv) == 0, capsys.readouterr().err


def test_debug_after_the_subcommand_shows_the_traceback(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """--debug after the subcommand still shows the traceback (for bug reports)."""
    assert main(["transition-vs-cp", "--factors", "a,b", "--debug"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and "--factors" in err


@pytest.mark.parametrize(
    "words",
    [
        ("--speeds", "default 1.5:2.5:0.1"),
        ("--gaits", "default walking,running"),
        ("--jobs", "default 1"),
        ("--starts", "from both sides"),
        ("--starts", "(default 1)"),
        ("--out", "default sweep_out"),
    ],
)
def test_sweep_help_shows_the_defaults(words, capsys: pytest.CaptureFixture[str]) -> None:
    """`sweep --help` names the default of --speeds, --gaits, --jobs, --starts, --out."""
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    option, default = words
    assert option in text and default in text, text


def test_reduce_help_says_what_name_defaults_to(capsys: pytest.CaptureFixture[str]) -> None:
    """`reduce --help`: the name defaults to the --out file's stem (the behaviour)."""
    with pytest.raises(SystemExit):
        main(["reduce", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "the --out file's stem, else <source>_planar" in text


def test_gait_file_from_python_carries_provenance_and_urdf(walking_file: Path) -> None:
    """save_gait writes provenance (command "python API", UTC time) and the URDF itself."""
    doc = json.loads(walking_file.read_text())
    prov = doc["provenance"]
    assert set(prov) == PROVENANCE_KEYS
    assert prov["package_version"] == files.package_version()
    assert prov["command"] == files.PYTHON_API
    _created(prov["created"])
    text = doc["robot"]["urdf_text"]
    assert hashlib.sha256(text.encode("utf-8")).hexdigest() == doc["robot"]["urdf_sha256"]
    assert load_gait(walking_file).provenance == prov  # read back as it was


def test_gait_file_from_the_cli_records_the_command(walking_file: Path, tmp_path: Path) -> None:
    """`optimize ... --out F` records its command line, and a re-save keeps the record."""
    out = tmp_path / "cli.json"
    argv = ["optimize", "walking", "--speed", "2", "--warm", str(walking_file), "--out", str(out)]
    assert main(argv) == 0
    prov = load_gait(out).provenance
    assert prov["command"] == "planar-biped " + " ".join(argv)
    again = save_gait(load_gait(out), tmp_path / "again.json")
    assert load_gait(again).provenance == prov


def test_sweep_files_carry_provenance_and_units(tmp_path: Path) -> None:
    """sweep.json has a provenance record; sweep.csv's header gives every column's unit."""
    spec = RobotSpec.of("human_five_link")
    points = {"walking": [Point("walking", 2.0)]}
    write_summary(tmp_path, points, spec, spec.load(), 2e-3, 0.8, [2.0], DEFAULT_SETTINGS)
    doc = json.loads((tmp_path / "sweep.json").read_text())
    assert set(doc["provenance"]) == PROVENANCE_KEYS
    header = (tmp_path / "sweep.csv").read_text().splitlines()[0].split(",")
    for column in ("speed [m/s]", "cot [-]", "u_max [N m]", "step_length [m]"):
        assert column in header
    assert "step_frequency [Hz]" in header and "flight_duration [s]" in header


def test_overwriting_a_file_keeps_its_mode(tmp_path: Path) -> None:
    """An atomic overwrite keeps the permission bits the file had (0600 here)."""
    path = files.atomic_write_text(tmp_path / "f.json", "one\n")
    os.chmod(path, 0o600)
    files.atomic_write_text(path, "two\n")
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert path.read_text() == "two\n"


def test_a_new_file_gets_the_umask_mode(tmp_path: Path) -> None:
    """A new file's mode is what the umask gives (not a fixed 0644)."""
    umask = os.umask(0o077)
    try:
        path = files.atomic_write_text(tmp_path / "new.txt", "x\n")
    finally:
        os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
