"""The running collocation optimum at 2 m/s: stance ending at F_z = 0, a ballistic flight with
free torques, the touchdown impact; against physics and against the Bézier optimum.

Slow: the default solve takes minutes (four meshes and the 2 N check; 26 min on a 2-core
machine shared by six sessions).
"""

from __future__ import annotations

import numpy as np
import pytest
from support.gaits import optimal_gait
from support.independent import check_gait_file

from planar_biped.collocation.optimize import optimize_collocation
from planar_biped.gait import load_gait, save_gait
from planar_biped.model.robot import load_robot

pytestmark = [pytest.mark.slow, pytest.mark.timeout(3600)]  # 27 min on a loaded 2-core machine
SPEED = 2.0  # [m/s]
MESH_TOLERANCE = 2e-3  # running's cot at N and 2 N agree within 0.2 % (0.14 % measured)


@pytest.fixture(scope="module")
def optimum(tmp_path_factory):
    """The default collocation running gait at 2 m/s, written and read back."""
    path = tmp_path_factory.mktemp("collocation") / "running.json"
    save_gait(optimize_collocation(gait="running", speed=SPEED), path)
    return path, load_gait(path)


def test_running_costs_no_more_than_the_bezier_optimum(optimum):
    """The Bézier running gaits (stance degree 6, flight degree 3) are collocation gaits too."""
    _, gait = optimum
    bezier = optimal_gait("running")
    assert gait.converged and bezier.converged
    assert gait.metrics["cot"] <= bezier.metrics["cot"] * (1 + MESH_TOLERANCE)
    p = gait.parameters
    assert abs(p["cot_2N"] - p["cot_N"]) <= MESH_TOLERANCE * p["cot_N"]


def test_the_running_samples_pass_the_independent_pinocchio_check(optimum):
    """Equations of motion in stance and flight, contact, friction, the touchdown impulse,
    periodicity, metrics and speed by plain Pinocchio from the file alone."""
    path, _ = optimum
    assert check_gait_file(path) == []


def test_stance_ends_at_zero_normal_force_and_the_flight_is_ballistic(optimum):
    """F_z = 0 at lift-off (the last stance sample), a flight of at least the shortest one,
    both feet in the air during it, and the centre of mass on a parabola of g there."""
    _, gait = optimum
    tr = gait.trajectory
    robot = load_robot(gait.robot["urdf"])
    weight = robot.mass * robot.gravity_acceleration
    stance = np.array([p == "stance" for p in tr.phase])
    assert abs(tr.grf[stance][-1, 1]) < 1e-6 * weight
    flight = ~stance
    assert gait.metrics["flight_duration"] >= 0.005
    feet = np.array([[robot.foot_position(q, leg)[1] for leg in (0, 1)] for q in tr.q[flight]])
    assert feet[:-1].min() > 0.0
    com = np.array([robot.com(q) for q in tr.q[flight]])
    t = tr.t[flight]
    fit = np.polyfit(t, com[:, 1], 2)
    assert fit[0] == pytest.approx(-robot.gravity_acceleration / 2, rel=1e-3)


def test_the_file_carries_the_flight_constraints_from_lift_off_to_touchdown(optimum):
    """theta_dot at lift-off, and a Bézier in flight time that starts at the lift-off joints
    and rates and ends at the touchdown joints (the controller's flight constraints), within
    its stated fit error of the flight samples."""
    from planar_biped.hzd.bezier import bezier
    from planar_biped.hzd.phase import phase_weights

    _, gait = optimum
    p, tr = gait.parameters, gait.trajectory
    robot = load_robot(gait.robot["urdf"])
    lift = max(k for k, phase in enumerate(tr.phase) if phase == "stance")
    v = tr.v[lift]
    assert p["theta_dot_minus"] == pytest.approx(v[2] + v[3:] @ phase_weights(robot), rel=1e-9)
    alpha, T = np.asarray(p["alpha_flight"]), p["flight_duration"]
    assert T == pytest.approx(gait.metrics["flight_duration"], rel=1e-9)
    s = (tr.t[lift:] - tr.t[lift]) / T
    h, dh, _ = bezier(alpha, s)
    assert np.allclose(h[:, 0], tr.q[lift, 3:]) and np.allclose(h[:, -1], tr.q[-1, 3:])
    assert np.allclose(dh[:, 0] / T, v[3:])
    assert np.abs(h - tr.q[lift:, 3:].T).max() <= 2 * p["flight_fit_error"] + 1e-6
    assert p["flight_fit_error"] < 1e-2  # [rad]
    assert p["L_plus"] == pytest.approx(p["delta"] * p["L_minus"])
