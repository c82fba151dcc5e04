"""The braking cost and the torque rate bound of the gait NLPs (issue 33), checked on the
gait files' own samples, not on the optimizer's numbers.

- ``braking_cost`` k = 1 makes the integrand max(P, 0) + max(-P, 0) = |P|, P = c_P u^2 +
  u qdot per joint: the optimizer's cost (its quadrature, ``cot_quadrature``) is then the
  integral of |P| over the samples, which differs from eq. 6's max(P, 0) by far more than the
  quadrature's error.
- ``max_torque_rate`` R bounds |du/dt| within each phase: the samples' finite differences
  stay within R, where the unbounded optimum's exceed it.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from support.gaits import optimal_gait

from planar_biped.errors import BadInput
from planar_biped.gait import Gait
from planar_biped.gaits.optimize import optimize_gait

GRAVITY = 9.81  # [m/s^2] the models' gravity
RATE = 5e3  # [N m/s] a bound the paper's optima break (walking at 2 m/s: 2.8e4 N m/s)


@cache
def variant(kind: str, **settings) -> Gait:
    return optimize_gait(kind, 2.0, **settings)


def _phases(gait: Gait):
    """(t [s], u [N m], qdot [rad/s]) of each phase of the gait file's samples."""
    tr = gait.trajectory
    phase = np.asarray(tr.phase)
    for name in dict.fromkeys(tr.phase):
        rows = phase == name
        yield np.asarray(tr.t)[rows], np.asarray(tr.u)[rows], np.asarray(tr.v)[rows][:, 3:]


def _integrals(gait: Gait) -> tuple[float, float]:
    """(int max(P, 0) dt, int |P| dt) / (m g l_step) over the file's samples, per phase by the
    trapezoid rule, P = c_P u^2 + u qdot summed over the joints after the max."""
    robot_weight = gait.robot["mass"] * GRAVITY
    positive = absolute = 0.0
    for t, u, qdot in _phases(gait):
        P = gait.c_P * u**2 + u * qdot
        positive += float(np.trapezoid(np.maximum(P, 0).sum(1), t))
        absolute += float(np.trapezoid(np.abs(P).sum(1), t))
    scale = robot_weight * gait.metrics["step_length"]
    return positive / scale, absolute / scale


def _largest_rate(gait: Gait) -> float:
    """max |du/dt| [N m/s] of the file's samples within each phase."""
    return max(
        float(np.abs(np.diff(u, axis=0) / np.diff(t)[:, None]).max()) for t, u, _ in _phases(gait)
    )


@pytest.mark.parametrize("kind", ["walking", pytest.param("running", marks=pytest.mark.slow)])
def test_braking_cost_1_charges_the_absolute_power(kind: str) -> None:
    """k = 1: the optimizer's cost is int |P| dt / (m g l) of the samples (within the
    quadrature's error, measured on the paper's optimum), and not eq. 6's int max(P, 0)."""
    paper, charged = optimal_gait(kind, 2.0), variant(kind, braking_cost=1.0)
    assert charged.converged and charged.parameters["braking_cost"] == 1.0
    positive, _ = _integrals(paper)
    tolerance = 2 * abs(paper.solver["cot_quadrature"] - positive) / positive + 2e-3
    positive, absolute = _integrals(charged)
    cost = charged.solver["cot_quadrature"]
    assert cost == pytest.approx(absolute, rel=tolerance)
    assert absolute - positive > 5 * tolerance * absolute  # braking is there to be charged
    assert charged.metrics["cot"] == pytest.approx(positive, rel=tolerance)
    assert charged.metrics["cot"] >= paper.metrics["cot"] * (1 - 1e-6)  # eq. 6's optimum


@pytest.mark.parametrize("kind", ["walking", pytest.param("running", marks=pytest.mark.slow)])
def test_the_torque_rate_bound_holds_on_the_samples(kind: str) -> None:
    """R = 5e3 N m/s: the paper's optimum breaks it, the bounded one keeps it on its samples
    (and pays for it in cot)."""
    paper, bounded = optimal_gait(kind, 2.0), variant(kind, max_torque_rate=RATE)
    assert _largest_rate(paper) > 2 * RATE
    assert bounded.converged and bounded.parameters["max_torque_rate"] == RATE
    assert _largest_rate(bounded) <= RATE * (1 + 1e-3)
    assert bounded.solver["torque_rate_max"] <= RATE * (1 + 1e-3)
    assert bounded.metrics["cot"] > paper.metrics["cot"]


def test_the_paper_problem_records_neither_setting() -> None:
    """A default gait file is the paper's problem: neither setting is recorded."""
    gait = optimal_gait("walking", 2.0)
    assert "max_torque_rate" not in gait.parameters and "braking_cost" not in gait.parameters


@pytest.mark.parametrize(
    ("settings", "named"),
    [({"max_torque_rate": -1.0}, "max_torque_rate"), ({"braking_cost": -0.5}, "braking_cost")],
)
def test_bad_settings_are_refused(settings: dict, named: str) -> None:
    with pytest.raises(BadInput, match=named):
        optimize_gait("walking", 2.0, **settings)


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["--max-torque-rate", "0"], "--max-torque-rate"),
        (["--braking-cost", "-1"], "--braking-cost"),
    ],
)
def test_the_command_line_refuses_bad_values(argv: list[str], named: str, capsys) -> None:
    from planar_biped.cli import main

    assert main(["optimize", "walking", "--speed", "2.0", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert named in err and "\n" not in err and "Traceback" not in err
