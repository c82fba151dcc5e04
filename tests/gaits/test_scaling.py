"""The gait NLPs in the robot's units: dynamically similar robots pose IPOPT the same numbers.

A robot with every length times lambda and every mass times lambda^3 (limits scaled alike,
tests.support.urdfs.similar_human) walking at v sqrt(lambda) is the human walking at v
(Froude similarity): the same angles, cost of transport and dimensionless timing. Written in
the robot's units (model.scales), its NLP must be the human's row for row.
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from support.urdfs import similar_human

from planar_biped.gaits.optimize import optimize_gait, problem_for
from planar_biped.model.robot import RobotSpec
from planar_biped.model.scales import Scales

FACTORS = (10.0, 0.1)


def _settings(factor: float) -> dict:
    """The human's clearance [m] and shortest flight [s], Froude-scaled."""
    return {"clearance": 0.02 * factor, "min_flight": 0.005 * math.sqrt(factor)}


def test_the_humans_units_are_one_and_a_similar_robots_are_its_size(tmp_path: Path) -> None:
    human = Scales.of(RobotSpec.of("human_five_link").load())
    assert (human.length, human.mass, human.time) == (1.0, 1.0, 1.0)
    big = Scales.of(RobotSpec.of(str(similar_human(tmp_path / "big.urdf", 10.0))).load())
    assert big.length == pytest.approx(10.0, rel=1e-9)
    assert big.mass == pytest.approx(1000.0, rel=1e-9)
    assert big.time == pytest.approx(math.sqrt(10.0), rel=1e-9)
    assert big.energy == pytest.approx(1e4, rel=1e-9)  # m g l


@pytest.mark.parametrize("gait", ["walking", "running"])
@pytest.mark.parametrize("factor", FACTORS)
def test_a_similar_robots_nlp_is_the_humans(gait: str, factor: float, tmp_path: Path) -> None:
    """Same guess, same objective and constraint rows at the same (scaled) point, same bounds."""
    human = problem_for("human_five_link", gait, **_settings(1.0))
    urdf = similar_human(tmp_path / f"similar_{factor}.urdf", factor)
    other = problem_for(str(urdf), gait, **_settings(factor))
    speed = 2.0
    x = human.guess(speed)
    np.testing.assert_allclose(other.guess(speed * math.sqrt(factor)), x, rtol=1e-8, atol=1e-8)
    for problem, v in ((human, speed), (other, speed * math.sqrt(factor))):
        nlp = problem.nlp
        fg = ca.Function("fg", [nlp.x, nlp.p], [nlp.objective, nlp.g])
        f, g = (np.asarray(a).ravel() for a in fg(x, [v, 0.0, 0.8]))
        problem.values = (f, g, *nlp.bounds)
    for ours, theirs in zip(other.values, human.values, strict=True):
        finite = np.isfinite(theirs)
        np.testing.assert_array_equal(np.isfinite(ours), finite)
        np.testing.assert_allclose(ours[finite], theirs[finite], rtol=1e-7, atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("factor", FACTORS)
def test_a_similar_robot_walks_like_the_human(factor: float, tmp_path: Path) -> None:
    """The issue's case (c_P 0): 10x at 6.32 m/s and 0.1x at 0.632 m/s converge; with the
    clearance Froude-scaled they reach the human's cost in about the human's iterations."""
    urdf = str(similar_human(tmp_path / f"similar_{factor}.urdf", factor))
    speed = 2.0 * math.sqrt(factor)
    assert optimize_gait("walking", speed, robot=urdf, c_P=0.0).converged
    human = optimize_gait("walking", 2.0, c_P=0.0)
    similar = optimize_gait("walking", speed, robot=urdf, c_P=0.0, **_settings(factor))
    assert similar.converged
    assert similar.metrics["cot"] == pytest.approx(human.metrics["cot"], rel=1e-6)
    assert similar.metrics["step_length"] / factor == pytest.approx(
        human.metrics["step_length"], rel=1e-5
    )
    assert similar.solver["iterations"] <= 1.5 * human.solver["iterations"] + 5
