"""`planar-biped reduce`: the README's erd:human command with a 4-digit mount angle, and the
joint names listed when a wrong one is named."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planar_biped.cli import main
from planar_biped.model.reduction import AXIS_TOLERANCE, mount


def test_four_digit_quarter_turn_is_exactly_a_quarter_turn() -> None:
    """1.5708 rad (pi/2 to 4 digits, 3.7e-6 off) mounts as exactly pi/2; 0.3 stays 0.3."""
    assert abs(1.5708 - math.pi / 2) < AXIS_TOLERANCE
    exact = mount(math.pi / 2)
    assert np.array_equal(mount(1.5708), exact)
    assert np.array_equal(exact, np.round(exact))
    assert mount(0.3)[1, 1] == pytest.approx(math.cos(0.3), abs=1e-15)


def test_reduce_erd_human_with_the_readme_angle(tmp_path: Path, capsys) -> None:
    """`reduce erd:human --mount-x-rotation 1.5708 --out h.urdf` writes a usable biped."""
    out = tmp_path / "h.urdf"
    assert main(["reduce", "erd:human", "--mount-x-rotation", "1.5708", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == f"wrote {out}"
    assert main(["check-robot", str(out)]) == 0


def test_a_wrong_joint_name_lists_the_model_joints(tmp_path: Path, capfd) -> None:
    """--hips naming a joint the model lacks: exit 2, the message lists its joints."""
    argv = ["reduce", "erd:human", "--hips", "hip_l,hip_r", "--knees", "left_knee_Z,right_knee_Z"]
    assert main([*argv, "--out", str(tmp_path / "x.urdf")]) == 2
    err = capfd.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "'hip_l'" in err and "its joints:" in err and "left_hip_Z" in err
    assert not (tmp_path / "x.urdf").exists()
