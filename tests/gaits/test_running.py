"""Running: the flight reduction against the 7-DOF model, lift-off, continuity, the orbit."""

from __future__ import annotations

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from support.gaits import optimal_gait
from support.independent import check_gait_file

from planar_biped.gait import save_gait
from planar_biped.gaits.optimize import problem_for
from planar_biped.hzd.bezier import bezier
from planar_biped.model.dynamics import flight_dynamics
from planar_biped.model.robot import load_robot
from planar_biped.sim.closed_loop import simulate

pytestmark = pytest.mark.slow  # the cold running optimization takes ~30-60 s here


@pytest.fixture(scope="module")
def gait():
    return optimal_gait("running", 2.0)


@pytest.fixture(scope="module")
def robot():
    return load_robot("human_five_link")


def _flight(gait):
    tr = gait.trajectory
    flight = ~tr.stance
    return tr.t[flight], tr.q[flight], tr.v[flight], tr.a[flight], tr.u[flight]


def test_running_gait_has_a_real_flight_phase(gait) -> None:
    """The optimum at 2 m/s converged with a flight phase (both feet up, no ground force)."""
    assert gait.converged
    assert gait.metrics["flight_duration"] > 0.005
    t, *_ = _flight(gait)
    assert len(t) >= 5
    assert np.all(gait.trajectory.grf[~gait.trajectory.stance] == 0.0)


def test_running_gait_file_passes_the_independent_check(gait, tmp_path: Path) -> None:
    """The running gait file satisfies physics checked with plain Pinocchio (no package)."""
    path = tmp_path / "running_2.0.json"
    save_gait(gait, path)
    assert check_gait_file(path) == []


def test_flight_conserves_angular_momentum_about_com_and_is_ballistic(gait, robot) -> None:
    """In flight L about the COM is constant and the COM falls with g (momentum balance)."""
    t, q, v, _, _ = _flight(gait)
    L = [robot.angular_momentum(qk, vk, robot.com(qk)) for qk, vk in zip(q, v, strict=True)]
    assert np.ptp(L) < 1e-8 * max(1.0, np.abs(L).max())
    vcom = np.array([robot.com_velocity(qk, vk) for qk, vk in zip(q, v, strict=True)])
    g = robot.gravity_acceleration
    np.testing.assert_allclose(vcom[:, 0], vcom[0, 0], atol=1e-9)
    np.testing.assert_allclose(vcom[:, 1], vcom[0, 1] - g * (t - t[0]), atol=1e-9)


def test_flight_reduction_matches_a_free_7dof_simulation(gait, robot) -> None:
    """The 7-DOF free model driven by the reduction's torques follows the reduced flight."""
    problem = problem_for("human_five_link", "running")
    p = gait.parameters
    alpha_f, T_f, L_c = np.asarray(p["alpha_flight"]), p["flight_duration"], p["L_com"]
    # the exact lift-off state: the stance zero dynamics at s = 1 with theta_dot-
    lift_off = problem.zd.node(1.0, np.asarray(p["alpha"]), p["theta_plus"], p["theta_minus"],
                               p["theta_dot_minus"])  # fmt: skip
    q0, v0 = (np.asarray(o).ravel() for o in lift_off[:2])
    T_s = gait.metrics["stance_duration"]
    com0, vcom0 = robot.com(q0), robot.com_velocity(q0, v0)
    pitch = solve_ivp(lambda s, _y: [T_f * float(problem.fz.pitch_rate(s, alpha_f, T_f, L_c))],
                      (0, 1), [q0[2]], dense_output=True, rtol=1e-12, atol=1e-12).sol  # fmt: skip

    def torque(t: float) -> np.ndarray:
        s = min(max(t / T_f, 0.0), 1.0)
        out = problem.fz.node(s, alpha_f, T_f, pitch(s)[0], com0, vcom0, L_c)
        return np.asarray(out[3]).ravel()

    def rhs(t, x):
        return np.concatenate([x[7:], flight_dynamics(robot, x[:7], x[7:], torque(t))])

    sol = solve_ivp(rhs, (0, T_f), np.concatenate([q0, v0]), rtol=1e-10, atol=1e-10,
                    dense_output=True)  # fmt: skip
    t, q, v, _, u = _flight(gait)
    x = sol.sol(t - T_s)
    np.testing.assert_allclose(x[:7].T, q, atol=1e-6)
    np.testing.assert_allclose(x[7:].T, v, atol=1e-5)
    # energy: the change of T + V equals the joint work (trapezoid on the samples)
    e = [robot.kinetic_energy(qk, vk) + robot.potential_energy(qk)
         for qk, vk in zip(q, v, strict=True)]  # fmt: skip
    work = np.trapezoid((u * v[:, 3:]).sum(axis=1), t)
    assert e[-1] - e[0] == pytest.approx(work, rel=1e-2, abs=1e-2)


def test_lift_off_force_is_zero_and_flight_curves_continue_the_stance(gait) -> None:
    """F = 0 at lift-off; the flight Bézier continues the stance curves in q_b and qb_dot."""
    tr = gait.trajectory
    k0 = int(np.flatnonzero(tr.stance)[-1])
    weight = gait.robot["mass"] * 9.81
    p = gait.parameters
    alpha, alpha_f = np.asarray(p["alpha"]), np.asarray(p["alpha_flight"])
    span = p["theta_minus"] - p["theta_plus"]
    h1, dh1, _ = bezier(alpha, 1.0)
    hf0, dhf0, _ = bezier(alpha_f, 0.0)
    np.testing.assert_allclose(hf0, h1, atol=1e-12)
    theta_dot = p["theta_dot_minus"]
    # the second flight points are variables tied to the lift-off rates (the kernel form): the
    # tie holds to IPOPT's constraint tolerance, 1e-8
    np.testing.assert_allclose(dhf0 / p["flight_duration"], dh1 / span * theta_dot, rtol=1e-8)
    # the lift-off state itself: the last stance sample sits at theta- only to sampling, so
    # check the parameters' lift-off force through the stance node at s = 1
    zd = problem_for("human_five_link", "running").zd
    F = np.asarray(zd.node(1.0, alpha, p["theta_plus"], p["theta_minus"], theta_dot)[4]).ravel()
    assert np.abs(F).max() < 1e-6 * weight
    assert tr.grf[k0, 1] >= -1e-6 * weight


def test_full_order_simulation_reproduces_the_running_orbit(gait) -> None:
    """10 full-order steps (stance, lift-off event, flight, touchdown) match the HZD orbit."""
    result = simulate(gait, steps=10, eigenvalues=False)
    assert not result.failure
    assert len(result.steps) == 10
    T, V = gait.metrics["step_duration"], gait.speed
    for step in result.steps:
        assert step.duration == pytest.approx(T, rel=5e-3)
        assert step.speed == pytest.approx(V, rel=5e-3)


def test_running_nlp_gradients_match_finite_differences(gait) -> None:
    """Exact derivatives of the running NLP's objective and constraints equal central FD."""
    problem = problem_for("human_five_link", "running")
    nlp = problem.nlp
    x_sym = nlp.x
    p_sym = nlp.p
    f = ca.Function("f", [x_sym, p_sym], [nlp.objective, ca.gradient(nlp.objective, x_sym)])
    g = ca.Function("g", [x_sym, p_sym], [nlp.g, ca.jacobian(nlp.g, x_sym)])
    x0 = problem.guess_from(gait.parameters, gait.speed)
    p0 = np.array([gait.speed, gait.c_P, gait.mu])
    rng = np.random.default_rng(3)
    _, grad = f(x0, p0)
    grad = np.asarray(grad).ravel()
    _, jac = g(x0, p0)
    jac = np.asarray(ca.densify(jac))
    for i in rng.choice(len(x0), size=12, replace=False):
        h = 1e-6 * max(1.0, abs(x0[i]))
        e = np.zeros_like(x0)
        e[i] = h
        fd_f = (float(f(x0 + e, p0)[0]) - float(f(x0 - e, p0)[0])) / (2 * h)
        fd_g = (np.asarray(g(x0 + e, p0)[0]) - np.asarray(g(x0 - e, p0)[0])).ravel() / (2 * h)
        assert fd_f == pytest.approx(float(grad[i]), rel=1e-4, abs=1e-7)
        np.testing.assert_allclose(fd_g, jac[:, i], rtol=1e-4, atol=1e-6 * max(1, np.abs(
            jac[:, i]).max()))  # fmt: skip


def test_running_file_is_json_with_phases(gait, tmp_path: Path) -> None:
    """The gait file marks stance then flight samples and records both durations."""
    path = tmp_path / "r.json"
    save_gait(gait, path)
    doc = json.loads(path.read_text())
    phase = doc["trajectory"]["phase"]
    assert phase[0] == "stance" and phase[-1] == "flight"
    first_flight = phase.index("flight")
    assert all(p == "flight" for p in phase[first_flight:])
    m = doc["metrics"]
    assert m["stance_duration"] + m["flight_duration"] == pytest.approx(m["step_duration"])


def test_rabbit_runs_at_1_5_m_s_and_its_file_passes_the_check(tmp_path: Path) -> None:
    """RABBIT (32 kg) has a converged running gait with a flight phase at 1.5 m/s."""
    rabbit = optimal_gait("running", 1.5, "rabbit")
    assert rabbit.converged and rabbit.metrics["flight_duration"] > 0.01
    path = tmp_path / "rabbit_running.json"
    save_gait(rabbit, path)
    assert check_gait_file(path) == []
