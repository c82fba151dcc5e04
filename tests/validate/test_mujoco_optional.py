"""MuJoCo is an optional extra: the package imports without it and says which extra to install."""

from __future__ import annotations

import subprocess
import sys

import pytest
from support.gaits import optimal_gait

from planar_biped.errors import BadInput
from planar_biped.validate import MujocoMissing, engine, validate_gait


def test_without_mujoco_validation_is_a_one_line_bad_input_naming_the_extra(monkeypatch):
    """import mujoco failing -> MujocoMissing (a BadInput: exit 2), one line, the extra named."""
    monkeypatch.setitem(sys.modules, "mujoco", None)  # makes ``import mujoco`` raise
    engine._mujoco.cache_clear()
    try:
        with pytest.raises(MujocoMissing) as err:
            validate_gait(optimal_gait("walking", 2.0), steps=1)
    finally:
        engine._mujoco.cache_clear()
    assert isinstance(err.value, BadInput)
    assert 'pip install ".[mujoco]"' in str(err.value)
    assert "\n" not in str(err.value)


def test_the_validate_package_imports_without_mujoco():
    """No import of mujoco at import time (a fresh interpreter with mujoco hidden)."""
    code = "import sys; sys.modules['mujoco'] = None; import planar_biped.validate; print('ok')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_cli_validate_without_mujoco_is_one_line_and_exit_2(monkeypatch, tmp_path, capsys):
    """``planar-biped validate`` with mujoco hidden: exit 2, one line naming the extra."""
    from planar_biped.cli import main
    from planar_biped.gait import save_gait

    path = save_gait(optimal_gait("walking", 2.0), tmp_path / "w.json")
    monkeypatch.setitem(sys.modules, "mujoco", None)
    engine._mujoco.cache_clear()
    try:
        status = main(["validate", str(path), "--engine", "mujoco"])
    finally:
        engine._mujoco.cache_clear()
    err = capsys.readouterr().err.strip()
    assert status == 2
    assert len(err.splitlines()) == 1 and 'pip install ".[mujoco]"' in err
