"""A sweep started again over its folder reuses a gait file only if its parameters rebuild its
samples (issue 36: a file whose ``parameters`` were corrupted, theta_plus 1e300, alpha nested
or shifted by 0.05, was reused: "0 optimized, 1 reused")."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from support.gaits import optimal_gait
from support.states import HUMAN_URDF

from planar_biped.cli import main
from planar_biped.gait import Gait, load_gait, save_gait
from planar_biped.model.robot import Robot
from planar_biped.study.orbit_check import OrbitCheck
from planar_biped.study.sweep import run_sweep


def _shifted(name: str, by: float) -> Callable[[dict], None]:
    def edit(p: dict) -> None:
        p[name] = (np.asarray(p[name]) + by).tolist()

    return edit


def _scaled(name: str, factor: float) -> Callable[[dict], None]:
    def edit(p: dict) -> None:
        p[name] *= factor

    return edit


def _set(name: str, value) -> Callable[[dict], None]:
    def edit(p: dict) -> None:
        p[name] = value if not callable(value) else value(p[name])

    return edit


def _nan_in_alpha(p: dict) -> None:
    p["alpha"][1][3] = float("nan")


# (gait, what is done to its parameters): each leaves the metrics and samples as they were
CORRUPTIONS = {
    "theta_plus 1e300": ("walking", _set("theta_plus", 1e300)),
    "alpha nested": ("walking", _set("alpha", lambda a: [a])),
    "alpha shifted by 0.05": ("walking", _shifted("alpha", 0.05)),
    "alpha shifted by 1e-3": ("walking", _shifted("alpha", 1e-3)),
    "NaN in alpha": ("walking", _nan_in_alpha),
    "theta_minus a string": ("walking", _set("theta_minus", "x")),
    "theta_minus missing": ("walking", lambda p: p.pop("theta_minus")),
    "L_minus and delta traded": (
        "walking",
        lambda p: p.update(L_minus=p["L_minus"] * 1.01, delta=p["delta"] / 1.01),
    ),
    "running: negative flight_duration": ("running", _set("flight_duration", -0.04)),
    "running: alpha_flight shifted by 0.05": ("running", _shifted("alpha_flight", 0.05)),
    "running: L_com 0.01 % off": ("running", _scaled("L_com", 1.0001)),
    "running: theta_dot_minus 0.1 % off": ("running", _scaled("theta_dot_minus", 1.001)),
    "running: L_minus 0.01 % off": ("running", _scaled("L_minus", 1.0001)),
}


def _corrupted(gait: Gait, edit: Callable[[dict], None]) -> dict:
    doc = json.loads(json.dumps(gait.to_dict()))
    edit(doc["parameters"])
    return doc


@pytest.fixture(scope="module")
def orbits() -> OrbitCheck:
    return OrbitCheck(Robot(HUMAN_URDF))


@pytest.mark.parametrize("kind", ["walking", "running"])
def test_an_optimized_gait_rebuilds_its_own_samples(kind: str, orbits: OrbitCheck) -> None:
    """The optimizer's file, and the same file written and read back, pass the check."""
    gait = optimal_gait(kind, 2.0)
    assert orbits.mismatch(gait) == ""
    assert orbits.mismatch(Gait.from_dict(json.loads(json.dumps(gait.to_dict())))) == ""


@pytest.mark.parametrize("corruption", CORRUPTIONS)
def test_corrupted_parameters_do_not_rebuild_the_samples(
    corruption: str, orbits: OrbitCheck
) -> None:
    """Every corruption gives a one-line reason, never an exception (when the file can be
    read at all: a reader that refuses it is as good)."""
    kind, edit = CORRUPTIONS[corruption]
    doc = _corrupted(optimal_gait(kind, 2.0), edit)
    try:
        gait = Gait.from_dict(doc)
    except Exception:  # the gait file reader refused it
        return
    why = orbits.mismatch(gait)
    assert why and "\n" not in why, why


def _sweep_again(folder: Path, kind: str, lines: list[str]):
    return run_sweep(folder, speeds=[2.0], gaits=[kind], starts=1, figures=False,
                     maneuvers=False, progress=lines.append)  # fmt: skip


@pytest.mark.parametrize(
    "corruption",
    ["theta_plus 1e300", "alpha nested", "alpha shifted by 0.05", "running: L_com 0.01 % off"],
)
def test_a_sweep_recomputes_a_gait_whose_parameters_were_corrupted(
    corruption: str, tmp_path: Path, orbits: OrbitCheck
) -> None:
    """On main: "reusing 1/1" and the corrupted file kept. Now it is recomputed, with one line
    saying why, and the file written in its place rebuilds its own samples."""
    kind, edit = CORRUPTIONS[corruption]
    gait = optimal_gait(kind, 2.0)
    path = tmp_path / "gaits" / f"{kind}_2.000.json"
    save_gait(gait, path)
    path.write_text(json.dumps(_corrupted(gait, edit)), encoding="utf-8")
    lines: list[str] = []
    result = _sweep_again(tmp_path, kind, lines)
    assert result.reused == 0 and result.computed == 1
    notes = [line for line in lines if line.startswith(f"recomputing gaits/{path.name}: ")]
    assert len(notes) == 1, lines
    assert result.points[kind][0].converged
    assert result.points[kind][0].metrics["cot"] == pytest.approx(gait.metrics["cot"], rel=1e-6)
    assert orbits.mismatch(load_gait(path)) == ""


def test_the_command_line_says_optimized_not_reused(tmp_path: Path, capfd) -> None:
    """`planar-biped sweep` over a folder with a corrupted gait: exit 0, the note, and
    "1 optimized, 0 reused" (it said "0 optimized, 1 reused")."""
    gait = optimal_gait("walking", 2.0)
    path = tmp_path / "gaits" / "walking_2.000.json"
    save_gait(gait, path)
    path.write_text(json.dumps(_corrupted(gait, _set("theta_plus", 1e300))), encoding="utf-8")
    argv = ["sweep", "--speeds", "2.0", "--gaits", "walking", "--out", str(tmp_path)]
    assert main(argv) == 0
    out, err = capfd.readouterr()
    assert "recomputing gaits/walking_2.000.json: " in err
    assert "1 optimized, 0 reused" in out and "internal error" not in out + err
