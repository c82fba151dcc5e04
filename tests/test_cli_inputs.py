"""Bad input at the command line is exit 2 with a one-line message (issue 15, CLI level).

``--scheduler`` of the wrong form, ``--factors`` that are not numbers, NLP settings out of
range (``--clearance``, ``--min-flight``, ``--degree``, ``--nodes``), an empty ``--out``, a
``--out`` ending in a slash, a ``--warm`` gait of another gait type or robot; ``--gaits
walking,walking`` solves each gait once; check-robot points a 3D URDF to ``reduce``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from support.gaits import optimal_gait

from planar_biped.cli import arguments, main
from planar_biped.gait import save_gait
from planar_biped.model.humanoids import example_robot_data_dir


@pytest.fixture(scope="module")
def gaits(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A walking gait file, a running one and a walking copy that claims another URDF."""
    folder = tmp_path_factory.mktemp("warm")
    walking = optimal_gait("walking", 2.0)
    other = dict(walking.robot, urdf_sha256="0" * 64, name="other")
    other.pop("urdf_text", None)
    return {
        "walking": save_gait(walking, folder / "walking.json"),
        "running": save_gait(optimal_gait("running", 2.0), folder / "run.json"),
        "other": save_gait(dataclasses.replace(walking, robot=other), folder / "other.json"),
    }


def _fails_with(argv: list[str], capfd: pytest.CaptureFixture[str], *words: str) -> None:
    """Exit 2, one stderr line, no traceback, the line has every word."""
    status = main(argv)
    err = capfd.readouterr().err.strip()
    assert status == 2, err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    for word in words:
        assert word in err, err


@pytest.mark.parametrize("address", ["foo", "http://host", "tcp://host", "host:port"])
def test_scheduler_of_the_wrong_form_is_bad_input(address, tmp_path, capfd) -> None:
    """--scheduler must look like [tcp://]host:port; no folder is made before saying so."""
    out = tmp_path / "s"
    _fails_with(["sweep", "--scheduler", address, "--out", str(out)], capfd, "--scheduler")
    assert not out.exists()


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "host.example:8786", "tls://h:1"])
def test_scheduler_addresses_of_the_right_form_pass(address: str) -> None:
    """Dask addresses with or without a protocol pass the check."""
    arguments.check_scheduler(address)


@pytest.mark.parametrize("factors", ["a,b", "", "1,-1", "1,nan", "0"])
def test_factors_that_are_not_positive_numbers_are_bad_input(factors, tmp_path, capfd) -> None:
    """transition-vs-cp --factors a,b: exit 2 naming --factors."""
    argv = ["transition-vs-cp", "--factors", factors, "--out", str(tmp_path / "c")]
    _fails_with(argv, capfd, "--factors")


@pytest.mark.parametrize(
    "argv, word",
    [
        (["optimize", "walking", "--speed", "2", "--out", ""], "empty"),
        (["optimize", "walking", "--speed", "2", "--out", "{tmp}/newdir/"], "slash"),
        (["sweep", "--speeds", "2", "--out", ""], "empty"),
        (["fidelity", "--out", ""], "empty"),
        (["transition-vs-cp", "--out", ""], "empty"),
        (["replay", "{walking}", "--html", ""], "empty"),
        (["replay", "{walking}", "--html", "{tmp}/pages/"], "slash"),
    ],
)
def test_empty_or_folder_like_out_is_bad_input(argv, word, gaits, tmp_path, capfd) -> None:
    """--out '' (would write nothing or into the cwd) and --out newdir/ (a folder): exit 2."""
    argv = [a.format(tmp=tmp_path, walking=gaits["walking"]) for a in argv]
    _fails_with(argv, capfd, word)
    assert not (tmp_path / "newdir").exists() and not (tmp_path / "pages").exists()


@pytest.mark.parametrize("command", [["optimize", "running", "--speed", "2"], ["sweep"]])
@pytest.mark.parametrize(
    "option, value",
    [("--clearance", "-0.01"), ("--clearance", "nan"), ("--min-flight", "0"),
     ("--min-flight", "inf"), ("--degree", "3"), ("--nodes", "1")],
)  # fmt: skip
def test_nlp_settings_out_of_range_are_bad_input(command, option, value, tmp_path, capfd) -> None:
    """--clearance -0.01 or --min-flight 0 (optimize and sweep): exit 2 naming the option,
    before any folder is made."""
    out = tmp_path / "s"
    _fails_with([*command, option, value, "--out", str(out)], capfd, option)
    assert not out.exists()


def test_optimize_passes_the_nlp_settings_to_the_optimizer(monkeypatch, tmp_path) -> None:
    """--clearance 0.05 --min-flight 0.03 --degree 5 --nodes 20 reach optimize_gait."""
    from planar_biped.errors import OptimizationFailed
    from planar_biped.gaits import optimize

    seen: dict = {}

    def fake(*_args, **kwargs):
        seen.update(kwargs)
        raise OptimizationFailed("stop here")

    monkeypatch.setattr(optimize, "optimize_gait", fake)
    argv = ["optimize", "running", "--speed", "2", "--clearance", "0.05", "--min-flight", "0.03",
            "--degree", "5", "--nodes", "20"]  # fmt: skip
    assert main(argv) == 1
    assert (seen["clearance"], seen["min_flight"], seen["degree"], seen["nodes"]) == (
        0.05, 0.03, 5, 20,
    )  # fmt: skip


@pytest.mark.parametrize(
    "which, words", [("running", ("running", "walking")), ("other", ("sha256",))]
)
def test_warm_start_of_another_gait_or_robot_is_bad_input(which, words, gaits, tmp_path, capfd):
    """--warm with a running gait for walking, or another robot's gait: exit 2, no file."""
    out = tmp_path / "w.json"
    argv = ["optimize", "walking", "--speed", "2", "--warm", str(gaits[which]), "--out", str(out)]
    _fails_with(argv, capfd, "--warm", *words)
    assert not out.exists()


def test_repeated_gaits_are_solved_once(monkeypatch, tmp_path, capsys) -> None:
    """--gaits walking,walking,running runs the sweep for walking and running, once each."""
    import planar_biped.study.sweep as sweep_module

    seen = {}

    def fake_run_sweep(directory, **kwargs):
        seen.update(kwargs)
        raise SystemExit(0)

    monkeypatch.setattr(sweep_module, "run_sweep", fake_run_sweep)
    with pytest.raises(SystemExit):
        main(["sweep", "--gaits", "walking,walking,running", "--out", str(tmp_path / "s")])
    assert seen["gaits"] == ["walking", "running"]


def test_check_robot_points_a_3d_urdf_to_reduce(capfd) -> None:
    """A 3D humanoid (example-robot-data's Talos) is refused with a pointer to `reduce`."""
    talos = example_robot_data_dir() / "talos_data" / "robots" / "talos_reduced.urdf"
    if not talos.is_file():
        pytest.skip("example-robot-data's Talos is not installed")
    _fails_with(["check-robot", str(talos)], capfd, "planar-biped reduce", "--hips")


def test_check_robot_points_an_erd_name_to_reduce(capfd) -> None:
    """check-robot erd:human (a reduce source, not a planar URDF) says to reduce it."""
    _fails_with(["check-robot", "erd:human"], capfd, "planar-biped reduce erd:human")


def test_the_command_exits_with_main_s_status_its_output_and_exit_handlers_complete(
    tmp_path: Path,
) -> None:
    """The ``planar-biped`` script (``cli.run``) ends the process without the interpreter's
    teardown: the exit status is main's (2 for bad input, 0 for --version), the output
    through a pipe is complete, and the atexit handlers (a sweep's worker pool shuts down
    there) have run."""
    import subprocess
    import sys

    script = (
        "import atexit, sys\n"
        "atexit.register(lambda: print('exit handlers ran'))\n"
        "from planar_biped.cli import run\n"
        "run()\n"
    )
    ok = subprocess.run([sys.executable, "-c", script, "--version"], capture_output=True,
                        text=True, timeout=120)  # fmt: skip
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.splitlines()[0].startswith("planar-biped ")
    assert ok.stdout.splitlines()[-1] == "exit handlers ran"
    bad = subprocess.run(
        [sys.executable, "-c", script, "optimize", "walking", "--speed", "-1", "--out",
         str(tmp_path / "w.json")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        "planar-biped: error: speed must be positive, got -1.0"
    ]
    assert bad.stdout.strip() == "exit handlers ran"


@pytest.mark.parametrize(("robot", "noted"), [("human_five_link", False), ("rabbit", True)])
def test_the_human_c_P_on_another_robot_is_said(robot: str, noted: bool, capsys) -> None:
    """Without --cp another robot gets the human's calibrated c_P, and one line says so."""
    import argparse

    from planar_biped.defaults import DEFAULT_C_P
    from planar_biped.model.robot import RobotSpec

    args = argparse.Namespace(cp=None)
    assert arguments.c_P_of(args, RobotSpec.of(robot)) == DEFAULT_C_P
    err = capsys.readouterr().err
    assert ("calibrate --robot" in err) == noted
    assert arguments.c_P_of(argparse.Namespace(cp=1e-3), RobotSpec.of(robot)) == 1e-3
    assert capsys.readouterr().err == ""
