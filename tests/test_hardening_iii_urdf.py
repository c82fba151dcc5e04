"""Hardening III (issue 36), URDFs: a depth checked before Pinocchio reads the tree, and the
inertia judged in the plane of motion (FROST's RABBIT accepted, what is wrong in the plane
refused).

Each test reproduces one finding of the issue's probe and failed before its fix: a chain of
10000 fixed links crashed the process inside ``pin.buildModelFromXML`` (exit 139, no message),
XML nested 3000 deep gave "internal error: maximum recursion depth exceeded", and a URDF whose
links carry only the in-plane moment (ixx = izz = 0) was refused.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support.states import REPO

from planar_biped.errors import RobotModelError
from planar_biped.model import urdf_checks
from planar_biped.model.robot import Robot
from planar_biped.model.urdf_checks import MAX_CHAIN_LINKS, MAX_XML_DEPTH, check_depth

RABBIT_URDF = REPO / "models" / "urdf" / "rabbit.urdf"
RABBIT = RABBIT_URDF.read_text(encoding="utf-8")
NOTE = "planar-biped: note: "


def _chain(links: int) -> str:
    """The RABBIT URDF with a chain of ``links`` massless links hung from its trunk by fixed
    joints (a sensor mast, as deep as asked)."""
    parts = []
    parent = "trunk"
    for k in range(links):
        parts.append(
            f'<link name="mast_{k}"/><joint name="mast_joint_{k}" type="fixed">'
            f'<parent link="{parent}"/><child link="mast_{k}"/><origin xyz="0 0 0.001"/></joint>'
        )
        parent = f"mast_{k}"
    return RABBIT.replace("</robot>", "\n".join(parts) + "\n</robot>")


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.urdf"
    path.write_text(text, encoding="utf-8")
    return path


def _check_robot(path: Path) -> subprocess.CompletedProcess:
    """``planar-biped check-robot PATH`` in its own process (a crash there is an exit code)."""
    code = "import sys; from planar_biped.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run(
        [sys.executable, "-c", code, "check-robot", str(path)],
        capture_output=True,
        text=True,
        timeout=300,
    )


# ---- depth ---------------------------------------------------------------------------------


def test_a_chain_of_10000_links_is_refused_in_one_line_not_a_crash(tmp_path: Path) -> None:
    """Pinocchio's reader recursed along the chain and overflowed the C stack (SIGSEGV)."""
    run = _check_robot(_write(tmp_path, "mast", _chain(10000)))
    assert run.returncode == 2, (run.returncode, run.stderr[-500:])
    line = run.stderr.strip()
    assert "\n" not in line and "chain of" in line and str(MAX_CHAIN_LINKS) in line, line


def test_xml_nested_3000_deep_is_refused_in_one_line(tmp_path: Path) -> None:
    """ElementTree parses it; the checks that walked it recursively raised RecursionError."""
    deep = "<gazebo>" + "<a>" * 3000 + "</a>" * 3000 + "</gazebo>"
    path = _write(tmp_path, "deep", RABBIT.replace("</robot>", deep + "\n</robot>"))
    with pytest.raises(RobotModelError, match=f"nested more than {MAX_XML_DEPTH} deep") as caught:
        Robot(path)
    assert "\n" not in str(caught.value) and "deep.urdf" in str(caught.value)


def test_the_depth_limits_are_sizes_allowed() -> None:
    """A chain of exactly MAX_CHAIN_LINKS links and XML exactly MAX_XML_DEPTH deep pass; one
    more of either is refused."""
    import xml.etree.ElementTree as ET

    fits = ET.fromstring(_chain(MAX_CHAIN_LINKS - 1))  # the trunk and the mast below it
    check_depth(fits, "fits")
    with pytest.raises(RobotModelError, match="chain of"):
        check_depth(ET.fromstring(_chain(MAX_CHAIN_LINKS)), "too long")
    nest = MAX_XML_DEPTH - 1  # below <robot>
    check_depth(ET.fromstring("<robot>" + "<a>" * nest + "</a>" * nest + "</robot>"), "fits")
    with pytest.raises(RobotModelError, match="nested"):
        text = "<robot>" + "<a>" * (nest + 1) + "</a>" * (nest + 1) + "</robot>"
        check_depth(ET.fromstring(text), "too deep")


def test_joints_that_form_a_loop_are_refused_in_one_line(tmp_path: Path) -> None:
    loop = (
        '<joint name="back" type="fixed"><parent link="left_shank"/><child link="trunk"/></joint>'
    )
    path = _write(tmp_path, "loop", RABBIT.replace("</robot>", loop + "\n</robot>"))
    run = _check_robot(path)
    assert run.returncode == 2, (run.returncode, run.stderr[-500:])
    line = run.stderr.strip()
    assert "\n" not in line and "loop" in line, line


# ---- inertia in the plane ------------------------------------------------------------------


def _only_iyy(text: str) -> str:
    """The URDF with every link's ixx and izz set to 0 (FROST's five_link_walker.urdf gives
    its links only the in-plane moment iyy)."""
    return re.sub(r'\b(ixx|izz)="[^"]*"', r'\1="0"', text)


def test_a_rabbit_with_only_the_in_plane_moment_loads_with_one_note(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Its planar dynamics are those of the RABBIT with physical 3D tensors: ixx and izz do
    not enter motion about y (M(q) and h(q, v) agree to rounding at random states)."""
    monkeypatch.setattr(urdf_checks, "_noted", set())
    text = _only_iyy(RABBIT)
    assert text.count('ixx="0"') >= 5
    planar = Robot(_write(tmp_path, "five_link_walker", text))
    err = capfd.readouterr().err.strip()
    assert err.startswith(NOTE) and "\n" not in err and "iyy" in err, err
    for link in ("trunk", "left_thigh", "right_shank"):
        assert repr(link) in err
    rabbit = Robot(RABBIT_URDF)
    rng = np.random.default_rng(36)
    for _ in range(5):
        q = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-0.8, 0.8, 5)])
        v = rng.uniform(-2.0, 2.0, 7)
        np.testing.assert_allclose(planar.mass_matrix(q), rabbit.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(
            planar.nonlinear_effects(q, v), rabbit.nonlinear_effects(q, v), atol=1e-10
        )


def test_check_robot_accepts_the_rabbit_with_only_iyy(tmp_path: Path) -> None:
    run = _check_robot(_write(tmp_path, "five_link_walker", _only_iyy(RABBIT)))
    assert run.returncode == 0, run.stderr
    notes = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(notes) == 1 and notes[0].startswith(NOTE), run.stderr
    assert "ok: a usable planar five-link biped" in run.stdout


def _shank(**values: str) -> str:
    """The RABBIT with attributes of the left shank's <inertial> replaced."""
    start = RABBIT.index('<link name="left_shank">')
    end = RABBIT.index("</inertial>", start)
    block = RABBIT[start:end]
    for key, value in values.items():
        if key == "mass":
            block = re.sub(r'(<mass value=")[^"]*"', rf'\g<1>{value}"', block)
        elif key == "rpy":
            block = re.sub(r'(<origin [^>]*rpy=")[^"]*"', rf'\g<1>{value}"', block)
        else:
            block = re.sub(rf'(<inertia [^>]*\b{key}=")[^"]*"', rf'\g<1>{value}"', block)
    return RABBIT[:start] + block + RABBIT[end:]


@pytest.mark.parametrize(
    ("values", "words"),
    [
        ({"iyy": "0"}, "iyy is 0"),
        ({"iyy": "-0.2"}, "iyy is -0.2"),
        ({"mass": "-3.2"}, "mass -3.2"),
        ({"mass": "nan"}, "mass nan"),
        ({"iyy": "nan"}, "not finite"),
        ({"ixx": "-1", "rpy": "0 0 1.5707963267948966"}, "iyy is -1"),  # x turned onto y
    ],
    ids=["iyy 0", "iyy negative", "mass negative", "mass NaN", "iyy NaN", "turned onto y"],
)
def test_what_is_wrong_in_the_plane_is_refused_in_one_line(
    tmp_path: Path, values: dict[str, str], words: str
) -> None:
    with pytest.raises(RobotModelError) as caught:
        Robot(_write(tmp_path, "bad", _shank(**values)))
    message = str(caught.value)
    assert "\n" not in message and "left_shank" in message and words in message, message


def test_a_tensor_wrong_only_out_of_the_plane_is_accepted(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """ixx < 0 (no rigid body has it) moves nothing in the plane: a note, not a refusal."""
    monkeypatch.setattr(urdf_checks, "_noted", set())
    Robot(_write(tmp_path, "odd", _shank(ixx="-1")))
    err = capfd.readouterr().err.strip()
    assert err.startswith(NOTE) and "'left_shank'" in err and "\n" not in err, err


@pytest.mark.parametrize(
    "values",
    [{}, {"ixx": "0", "iyy": "0", "izz": "0"}, {"iyy": "-5e-20", "ixx": "0.04"}],
    ids=["as shipped", "a point mass", "iyy rounded below 0"],
)
def test_a_physical_tensor_gets_no_note(
    tmp_path: Path,
    capfd: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    values: dict[str, str],
) -> None:
    """A point mass (sensor frames of Talos, iCub, Tiago) and an iyy that rounding put a
    hair below zero (iCub's r_hip_2: -5e-20 kg m^2) are rigid bodies: no note, no refusal."""
    monkeypatch.setattr(urdf_checks, "_noted", set())
    Robot(_write(tmp_path, "physical", _shank(**values)))
    assert capfd.readouterr().err == ""
