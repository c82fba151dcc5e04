"""One optimum per setting (issue 33): ``optimize`` and a sweep at the same settings take the
same starts and one rule among optima of equal cost (within 1e-5: the lower peak torque, then
the earlier start), so they return the same gait; a sweep's maneuvers name their endpoint
gait files."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from planar_biped.gait import load_gait
from planar_biped.gaits.optimize import EQUAL_COST, choose, optimize_gait
from planar_biped.study.sweep import run_sweep


def _candidate(cot: float, u_max: float, converged: bool = True):
    return SimpleNamespace(converged=converged, metrics={"cot": cot, "u_max": u_max})


def test_equal_cost_optima_go_to_the_lower_peak_torque() -> None:
    a, b = _candidate(0.1353, 394.0), _candidate(0.1353 * (1 + 0.5 * EQUAL_COST), 388.0)
    assert choose([a, b]) is b and choose([b, a]) is b


def test_a_cheaper_optimum_beyond_the_tolerance_wins_whatever_its_torque() -> None:
    a, b = _candidate(0.1353, 394.0), _candidate(0.1353 * (1 + 3 * EQUAL_COST), 300.0)
    assert choose([b, a]) is a


def test_a_full_tie_goes_to_the_earlier_start_and_unconverged_points_lose() -> None:
    a, b = _candidate(0.1353, 394.0), _candidate(0.1353, 394.0)
    assert choose([a, b]) is a and choose([b, a]) is b
    c = _candidate(0.10, 100.0, converged=False)
    assert choose([c, a]) is a and choose([c, None]) is c and choose([None]) is None


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["walking", "running"])
def test_optimize_and_sweep_return_the_same_gait_at_2_m_s(kind: str, tmp_path: Path) -> None:
    """Two starts each (the default guess and seeded random start 1): the same cot, peak
    torque and Bézier points, to the last digit."""
    alone = optimize_gait(kind, 2.0, starts=2)
    result = run_sweep(tmp_path, speeds=[2.0], gaits=[kind], starts=2, figures=False,
                       maneuvers=False)  # fmt: skip
    (point,) = result.points[kind]
    swept = load_gait(tmp_path / point.gait_file)
    assert swept.metrics["cot"] == alone.metrics["cot"]
    assert swept.metrics["u_max"] == alone.metrics["u_max"]
    np.testing.assert_array_equal(swept.parameters["alpha"], alone.parameters["alpha"])


@pytest.mark.slow
def test_the_maneuvers_name_their_endpoint_gait_files(tmp_path: Path) -> None:
    from planar_biped.study.maneuvers import write_maneuvers

    gaits = {(k, 2.0): optimize_gait(k, 2.0) for k in ("walking", "running")}
    files = {key: f"gaits/{key[0]}_2.000.json" for key in gaits}
    rows = write_maneuvers(tmp_path, gaits, {"speed": 2.0}, lambda _line: None, files=files)
    by = {r["direction"]: r for r in rows}
    assert by["walk_to_run"]["source"] == "gaits/walking_2.000.json"
    assert by["walk_to_run"]["target"] == "gaits/running_2.000.json"
    assert by["run_to_walk"]["source"] == "gaits/running_2.000.json"


def test_an_endpoint_says_whether_its_equal_cost_starts_are_one_optimum() -> None:
    """Starts at one optimum (cots 1e-10 apart) are not distinct; two optima within the
    equal-cost tolerance are, and a start beyond it does not count."""
    from planar_biped.study.maneuvers import endpoint_optima

    def gait(cots: list[float]):
        record = {"starts": len(cots), "start_cots": cots}
        return SimpleNamespace(metrics={"cot": min(cots)}, solver={"multi_start": record})

    one = endpoint_optima(gait([0.1353, 0.1353 * (1 + 1e-10), 0.1400]))
    assert (one["starts"], one["equal_cost"], one["distinct"]) == (3, 2, False)
    two = endpoint_optima(gait([0.1353, 0.1353 * (1 + 0.5 * EQUAL_COST)]))
    assert two["distinct"] and two["cot_spread"] == pytest.approx(0.5 * EQUAL_COST, rel=1e-6)
    alone = endpoint_optima(SimpleNamespace(metrics={"cot": 0.14}, solver={}))
    assert (alone["starts"], alone["equal_cost"], alone["distinct"]) == (1, 1, False)
