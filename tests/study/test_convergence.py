"""The convergence study (issue 33): its settings, the braking it measures, its command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support.gaits import optimal_gait

from planar_biped.cli import main
from planar_biped.study.braking import GRAVITY, braking_of, phases
from planar_biped.study.convergence import STANCE_DEGREES, study_settings


def test_every_setting_once_the_papers_first() -> None:
    """16 sweeps: stance 4-12, flight 4-6, and the two variants at degrees 6 and 12; the
    paper's 6/3 first, each subfolder name once."""
    rows = study_settings()
    names = [r.name for r in rows]
    assert names[0] == "stance6_flight3" and len(set(names)) == len(names) == 16
    assert {r.degree for r in rows if r.family == "stance degree"} == set(STANCE_DEGREES)
    assert {r.flight_degree for r in rows if r.family == "flight degree"} == {4, 5, 6}
    variants = {(r.family, r.degree) for r in rows if r.max_torque_rate or r.braking_cost}
    assert variants == {(f, d) for f in ("torque rate", "braking cost") for d in (6, 12)}


@pytest.mark.parametrize("kind", ["walking", "running"])
def test_the_braking_closes_the_energy_balance(kind: str) -> None:
    """Over a periodic step the joints' net mechanical work is the energy the touchdown
    destroys (w_imp, from Pinocchio's impulse dynamics), so eq. 6's cot minus the braking
    it leaves unpaid, minus the copper losses, is w_imp."""
    gait = optimal_gait(kind, 2.0)
    braking = braking_of(gait)
    copper = sum(float(np.trapezoid(gait.c_P * (u**2).sum(1), t)) for t, u, _ in phases(gait))
    copper /= gait.robot["mass"] * GRAVITY * gait.metrics["step_length"]
    net = gait.metrics["cot"] - braking["w_brake"] - copper
    assert braking["w_brake"] > 0 and 0 <= braking["hard_braking_share"] <= 1
    assert net == pytest.approx(gait.metrics["w_imp"], abs=2e-3 * gait.metrics["cot"])


@pytest.mark.slow
def test_the_command_resumes_and_reports_the_papers_setting(tmp_path: Path, capsys) -> None:
    """Degree 6 only at 1.9 and 2.0 m/s: the cot at 2 m/s is the optimizer's, and the second
    run reuses every gait."""
    argv = ["convergence", "--out", str(tmp_path), "--speeds", "1.9,2.0", "--stance-degrees",
            "6", "--flight-degrees", "3", "--no-variants", "--no-collocation"]  # fmt: skip
    assert main(argv) == 0
    doc = json.loads((tmp_path / "convergence.json").read_text())
    (row,) = doc["settings"]
    assert row["at_2"]["walking"]["cot"] == pytest.approx(optimal_gait("walking").metrics["cot"])
    assert (tmp_path / "convergence_transition.png").stat().st_size > 0
    capsys.readouterr()
    assert main(argv) == 0
    assert "reusing 4/4" in capsys.readouterr().err


def test_bad_degrees_are_refused(tmp_path: Path, capsys) -> None:
    assert main(["convergence", "--out", str(tmp_path), "--stance-degrees", "3:8"]) == 2
    assert "--stance-degrees" in capsys.readouterr().err
