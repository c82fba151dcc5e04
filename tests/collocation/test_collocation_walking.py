"""The walking collocation optimum at 2 m/s against physics and against the Bézier optima.

The collocation (free torques in time, theta_dot > 0) contains every Bézier virtual constraint
of a monotone theta, so its cost is a lower bound for every degree; its samples are checked
with an independent Pinocchio model built from the gait file alone (tests/support), and its
mesh rule (cot at N and 2 N) must hold. Slow: the default solve takes about a minute.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from support.gaits import optimal_gait
from support.independent import check_gait_file

from planar_biped.collocation.optimize import MESH_TOLERANCE, optimize_collocation
from planar_biped.defaults import DEFAULT_SETTINGS, SWING_CLEARANCE
from planar_biped.errors import OptimizationFailed
from planar_biped.gait import load_gait, save_gait
from planar_biped.gaits.optimize import optimize_gait
from planar_biped.hzd.phase import phase_weights
from planar_biped.model.robot import load_robot

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]  # 6 min on a loaded 2-core machine
SPEED = 2.0  # [m/s]


@pytest.fixture(scope="module")
def optimum(tmp_path_factory):
    """The default collocation walking gait at 2 m/s, written and read back as a gait file."""
    path = tmp_path_factory.mktemp("collocation") / "walking.json"
    save_gait(optimize_collocation(gait="walking", speed=SPEED), path)
    return path, load_gait(path)


def test_the_gait_file_is_a_collocation_gait_with_its_mesh_rule(optimum):
    """The file says how it was made, and its cot at N and at 2 N agree within 0.1 %."""
    _, gait = optimum
    p = gait.parameters
    assert gait.converged and p["method"] == "collocation"
    assert p["cot_2N"] == gait.metrics["cot"]
    assert abs(p["cot_2N"] - p["cot_N"]) <= MESH_TOLERANCE * p["cot_N"]
    assert p["mesh_converged"] is True
    assert p["max_defect"] < 1e-6
    assert len(p["mesh"]) == 2 * p["N"]


@pytest.mark.parametrize("degree", [6, 9])
def test_collocation_costs_no_more_than_the_bezier_optimum(optimum, degree):
    """Every Bézier degree is a subset of the collocation's gaits: cot_colloc <= cot_Bezier
    (at the same speed and settings, within the mesh tolerance)."""
    _, gait = optimum
    bezier = optimal_gait() if degree == 6 else optimize_gait("walking", SPEED, degree=degree)
    assert bezier.converged
    assert gait.metrics["cot"] <= bezier.metrics["cot"] * (1 + MESH_TOLERANCE)


def test_the_samples_pass_the_independent_pinocchio_check(optimum):
    """Equations of motion, contact, friction cone, impact (Lambda_z > 0, lift-off, delta and
    w_imp), periodicity with the legs relabelled, metrics, speed: plain Pinocchio, the file
    alone (tests/support/independent.py)."""
    path, _ = optimum
    assert check_gait_file(path) == []


def test_the_swing_foot_clears_the_profile(optimum):
    """The swing foot stays above h 16 s^2 (1 - s)^2 (h = 2 cm, s the phase in theta) at every
    sample between lift-off and touchdown."""
    _, gait = optimum
    robot = load_robot(gait.robot["urdf"])
    q = gait.trajectory.q
    theta = q[:, 2] + q[:, 3:] @ phase_weights(robot)
    s = (theta - theta[0]) / (theta[-1] - theta[0])
    height = np.array([robot.foot_position(qk, 1)[1] for qk in q])
    assert np.all(np.diff(theta) > 0)  # theta_dot > 0 by default: a phase variable
    assert np.all(height - SWING_CLEARANCE * 16 * s**2 * (1 - s) ** 2 >= -1e-4)


def test_collocation_on_the_degree_6_virtual_constraints_reproduces_the_bezier_optimum():
    """Held on a degree-6 Bézier in theta (virtual_degree = 6) the collocation is the paper's
    problem transcribed in time: its cost is the Bézier optimum's within 0.2 %. (IPOPT does
    not meet its tolerance there: with the joints fixed the torques have no freedom left;
    the point it ends at is checked, marked unconverged.)"""
    bezier = optimal_gait()
    try:
        gait = optimize_collocation(gait="walking", speed=SPEED, intervals=20, refinements=0,
                                    check_mesh=False, virtual_degree=6, max_iterations=400,
                                    warm_start=bezier)  # fmt: skip
    except OptimizationFailed as failed:
        gait = failed.best
    assert gait.parameters["virtual_degree"] == 6
    assert gait.metrics["cot"] == pytest.approx(bezier.metrics["cot"], rel=2e-3)
    assert gait.metrics["step_length"] == pytest.approx(bezier.metrics["step_length"], rel=5e-3)


def test_a_torque_rate_bound_holds_on_the_samples():
    """With ProblemSettings.max_torque_rate = 3e4 N m/s no joint's |du/dt| exceeds it."""
    bound = 3e4
    settings = dataclasses.replace(DEFAULT_SETTINGS, max_torque_rate=bound)
    gait = optimize_collocation(gait="walking", speed=SPEED, settings=settings, intervals=20,
                                refinements=0, check_mesh=False)  # fmt: skip
    assert gait.converged and gait.parameters["max_torque_rate"] == bound
    assert gait.parameters["peak_torque_rate"] <= bound * (1 + 1e-6)
    u, t = gait.trajectory.u, gait.trajectory.t
    assert np.abs(np.diff(u, axis=0) / np.diff(t)[:, None]).max() <= bound * (1 + 1e-3)


def test_the_closed_loop_on_the_fitted_constraints_reproduces_the_file(optimum):
    """simulate's verdict on a collocation file: the samples lie within the stated fit error
    of the fitted virtual constraints, and the paper's controller on those constraints
    reproduces the file's step duration and length within 1 % (the full-order closed loop)."""
    from planar_biped.cli import main

    path, gait = optimum
    assert gait.parameters["fit_error"] < 0.1  # [rad]
    assert main(["simulate", str(path), "--steps", "4", "--no-eigenvalues"]) == 0


def test_a_collocation_sweep_reuses_the_optimum_and_recomputes_an_edited_file(optimum, tmp_path):
    """A sweep over a folder holding the converged 2 m/s walk reuses it (no solve), writes
    the sweep's files with its method; the same file with an edited cot is not reused."""
    from planar_biped.model.robot import RobotSpec
    from planar_biped.study.collocation_sweep import (
        CollocationTask,
        _reusable,
        run_collocation_sweep,
    )

    path, gait = optimum
    out = tmp_path / "sweep"
    (out / "gaits").mkdir(parents=True)
    (out / "gaits" / "walking_2.000.json").write_bytes(path.read_bytes())
    result = run_collocation_sweep(out, speeds=[SPEED], gaits=["walking"], figures=False)
    assert (result.computed, result.reused) == (0, 1)
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["settings"]["method"] == "collocation" and doc["settings"]["intervals"] == 40
    assert doc["gaits"]["walking"][0]["metrics"]["cot"] == gait.metrics["cot"]
    assert "walking | planar_biped | 0.11" in (out / "table1.md").read_text()
    edited = json.loads(path.read_text())
    edited["metrics"]["cot"] *= 0.9
    (out / "gaits" / "walking_2.000.json").write_text(json.dumps(edited))
    spec = RobotSpec.of("human_five_link")
    task = CollocationTask("walking", SPEED, spec, gait.c_P, gait.mu)
    again, why = _reusable(out / "gaits" / "walking_2.000.json", task, spec.load())
    assert again is None and "cot" in why
