"""The gait NLPs' kernels (nlp.kernel_form) against physics computed apart, and their chain-rule
assembly against CasADi's differentiation of the same NLP whole.

Each phase's rows are written once, as calls of per-node kernels. Every kernel is checked here
against an independent build of the same quantities from Pinocchio (``Robot``: mass matrix,
bias forces, foot Jacobians and drifts, centre of mass, angular momentum,
``model.impact``'s impulse dynamics), at random inputs:

- the stance node: theta_dot is the rate at which the angular momentum about the pinned foot
  is sqrt(L^2); the torques and ground force solve M a + h = S u + J' F, J a + Jdot v = 0
  with the joints' accelerations those of the virtual constraints; kappa2 / kappa1 is
  m g x_com L / theta_dot (dL/dt = m g (x_com - x_foot), DESIGN.md);
- the flight node: the pitch rate that gives the angular momentum L_c about the centre of
  mass, the torques of the free model's equations at the joints' accelerations;
- the touchdown and walking impact: v+ and the impulse of Pinocchio's impulse dynamics, the
  relabelled rates and L+ about the landing foot.

IPOPT's gradient, Jacobian and Lagrangian Hessian, assembled by the chain rule from the
kernels, are compared with CasADi's automatic differentiation of the NLP with every kernel
inlined into one graph, and the gradient with central differences of the objective.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from planar_biped.defaults import DEFAULT_C_P
from planar_biped.gaits.flight import FLIGHT_ENERGY, FLIGHT_FOOT, FLIGHT_RATE, FLIGHT_TORQUE
from planar_biped.gaits.optimize import problem_for
from planar_biped.gaits.stance import ENERGY, INVERSE_RATE, MECH, RATE, RATIO, TORQUE
from planar_biped.gaits.touchdown import IMPACT_TERMS
from planar_biped.model.impact import running_touchdown, walking_impact
from planar_biped.model.scales import Scales
from planar_biped.nlp.kernel_form import split_terms

GAITS = ("walking", "running")
TOLERANCE = 1e-9  # relative: the kernels and Pinocchio agree to rounding


@pytest.fixture(scope="module")
def running():
    return problem_for("human_five_link", "running")


def _close(ours, theirs, tolerance: float = TOLERANCE) -> None:
    ours, theirs = np.asarray(ours, dtype=float).ravel(), np.asarray(theirs, dtype=float).ravel()
    scale = max(1.0, float(np.abs(theirs).max()))
    assert np.abs(ours - theirs).max() <= tolerance * scale, (ours, theirs)


def _joints(problem, rng: np.random.Generator) -> np.ndarray:
    """Joint angles (4,) [rad] near the default walking guess's mid-stance."""
    return problem.robot.standing[3:] + np.array([0.3, 0.4, -0.5, 0.8]) * rng.uniform(0.5, 1.0, 4)


def _stance_state(problem, theta, span, qb, dqb, theta_dot):
    """q and v of the stance model (foot 0 pinned at the origin) at phase variable theta,
    joints qb and theta_dot, from Pinocchio's foot Jacobian."""
    robot, c_b = problem.robot, problem.zd.c_b
    q = np.concatenate([[0.0, 0.0, theta - c_b @ qb], qb])
    q[:2] -= robot.foot_position(q, 0)
    qb_dot = dqb * theta_dot / span
    rest = np.concatenate([[theta_dot - c_b @ qb_dot], qb_dot])
    J = robot.foot_jacobian(q, 0)
    base = np.linalg.solve(J[:, :2], -J[:, 2:] @ rest)
    return q, np.concatenate([base, rest])


def test_the_stance_kernel_is_pinocchios_constrained_dynamics(running) -> None:
    problem, robot = running, running.robot
    units, c_b = Scales.of(robot), problem.zd.c_b
    weight = robot.mass * robot.gravity_acceleration
    rng = np.random.default_rng(7)
    for _ in range(3):
        qb = _joints(problem, rng)
        theta, span = problem.theta_standing + rng.uniform(-0.2, 0.2), rng.uniform(0.3, 0.6)
        dqb, ddqb = rng.normal(0, 0.5, 4), rng.normal(0, 0.5, 4)
        L = rng.uniform(20.0, 60.0)  # [kg m^2/s] about the stance foot
        sigma = rng.uniform(0, 50, 4)
        c_P, mu, lowest = DEFAULT_C_P, 0.8, 0.01
        u_in = np.concatenate([[theta, span], qb, dqb, ddqb, [L**2], sigma])
        rows, terms = (np.asarray(x).ravel() for x in problem.kernel.value(u_in, [c_P, mu, lowest]))
        theta_dot = terms[RATE]
        q, v = _stance_state(problem, theta, span, qb, dqb, theta_dot)
        assert robot.angular_momentum(q, v, robot.foot_position(q, 0)) == pytest.approx(L, rel=1e-9)
        # unknowns a (7), u (4), F (2), theta_ddot: the equations of motion, the pinned foot,
        # the virtual constraints' accelerations and theta_ddot's definition
        M, h = robot.mass_matrix(q), robot.nonlinear_effects(q, v)
        J, drift = robot.foot_jacobian(q, 0), robot.foot_drift(q, v, 0)
        S = np.vstack([np.zeros((3, 4)), np.eye(4)])
        A, b = np.zeros((14, 14)), np.zeros(14)
        A[:7, :7], A[:7, 7:11], A[:7, 11:13], b[:7] = M, -S, -J.T, -h
        A[7:9, :7], b[7:9] = J, -drift
        A[9:13, 3:7], A[9:13, 13], b[9:13] = np.eye(4), -dqb / span, ddqb * (theta_dot / span) ** 2
        A[13, 2], A[13, 3:7], A[13, 13] = 1.0, c_b, -1.0
        a_u_F = np.linalg.solve(A, b)
        u, F = a_u_F[7:11], a_u_F[11:13]
        _close(terms[TORQUE], u)
        _close([rows[0] * weight, mu * rows[0] * weight - rows[1] * weight], [F[1], F[0]])
        x_com = robot.com(q)[0]  # the stance foot at x = 0
        _close(terms[RATIO], robot.mass * robot.gravity_acceleration * x_com * L / theta_dot)
        _close(terms[INVERSE_RATE], 1 / theta_dot)
        qb_dot = v[3:]
        _close(terms[MECH], u * qb_dot / theta_dot)
        _close(terms[ENERGY], c_P * u**2 / theta_dot + u * qb_dot / theta_dot)
        height = robot.foot_position(q, 1)[1]
        _close(rows[3] * units.length, height - lowest)
        _close(rows[4:8] * units.energy, sigma - terms[ENERGY])


def _flight_velocity(robot, q, qb_dot, L_c) -> np.ndarray:
    """v with the joints' rates qb_dot, the centre of mass at rest and L_c [kg m^2/s] about
    it: the base velocity and pitch rate solve three equations linear in v."""

    def linear(v_free):
        v = np.concatenate([v_free, qb_dot])
        com = robot.com(q)
        return np.concatenate([robot.com_velocity(q, v), [robot.angular_momentum(q, v, com)]])

    offset = linear(np.zeros(3))
    A = np.column_stack([linear(e) - offset for e in np.eye(3)])
    return np.concatenate([np.linalg.solve(A, np.array([0, 0, L_c]) - offset), qb_dot])


def test_the_flight_kernel_is_pinocchios_free_dynamics(running) -> None:
    problem, robot = running, running.robot
    rng = np.random.default_rng(11)
    S = np.vstack([np.zeros((3, 4)), np.eye(4)])
    for _ in range(3):
        qb = _joints(problem, rng)
        dqb, ddqb = rng.normal(0, 0.5, 4), rng.normal(0, 0.5, 4)
        T, L_c, s_f = rng.uniform(0.05, 0.2), rng.uniform(-5.0, 5.0), rng.uniform(0, 1)
        sigma = rng.uniform(0, 50, 4)
        u_in = np.concatenate([qb, dqb, ddqb, [T, L_c], sigma])
        _, terms = (np.asarray(x).ravel() for x in problem.flight_kernel.value(u_in, [s_f, 0.002]))
        q = np.concatenate([[0.0, 0.0, 0.0], qb])
        qb_dot = dqb / T

        v = _flight_velocity(robot, q, qb_dot, L_c)
        _close(terms[FLIGHT_RATE], v[2])
        # unknowns: the base's accelerations (3) and u (4), the joints' given
        M, h = robot.mass_matrix(q), robot.nonlinear_effects(q, v)
        a_b = ddqb / T**2
        A = np.column_stack([M[:, :3], -S])
        base_u = np.linalg.solve(A, -h - M[:, 3:] @ a_b)
        u = base_u[3:]
        _close(terms[FLIGHT_TORQUE], u)
        _close(terms[FLIGHT_ENERGY], (0.002 * u**2 + u * qb_dot) * T)
        for leg, where in enumerate(FLIGHT_FOOT):
            _close(terms[where], robot.foot_position(q, leg) - robot.com(q))


def _landing_state(problem, rng: np.random.Generator):
    """A configuration with foot 1 ahead of foot 0 and a downward velocity."""
    qb = _joints(problem, rng)
    q = np.concatenate([[0.0, 0.9, rng.uniform(-0.1, 0.2)], qb])
    v = rng.normal(0, 0.5, 7)
    v[:2] = [2.0, -0.5]
    return q, v


def test_the_touchdown_kernel_is_pinocchios_impulse_dynamics(running) -> None:
    problem, robot = running, running.robot
    rng = np.random.default_rng(5)
    swap = robot.swap_matrix
    for _ in range(3):
        q, v = _landing_state(problem, rng)
        u_in = np.concatenate([q[2:], v])
        _, terms = problem.touchdown_kernel.value(u_in, [0.0])
        out = {
            k: np.asarray(t).ravel()
            for k, t in split_terms(np.asarray(terms), IMPACT_TERMS).items()
        }
        hits = running_touchdown(robot, q, v)
        _close(out["v_plus"], hits.v_plus)
        _close(out["impulse"], hits.impulse)
        _close(out["released_foot_velocity"], robot.foot_velocity(q, hits.v_plus, 0))
        relabelled = swap @ hits.v_plus
        _close(out["joint_rates"], relabelled[3:])
        _close(out["theta_dot"], relabelled[2] + problem.zd.c_b @ relabelled[3:])
        L_plus = robot.angular_momentum(q, hits.v_plus, robot.foot_position(q, 1))
        _close(out["momentum"], L_plus)


def test_the_walking_impact_kernel_is_pinocchios_impulse_dynamics() -> None:
    """The end of a stance (foot 0 pinned) at a unit theta_dot-, and the impact of foot 1."""
    problem = problem_for("human_five_link", "walking")
    robot, rng = problem.robot, np.random.default_rng(2)
    for _ in range(3):
        qb = _joints(problem, rng)
        theta, span = problem.theta_standing + 0.2, 0.4
        dqb, ddqb = rng.normal(0, 0.5, 4), rng.normal(0, 0.5, 4)
        u_in = np.concatenate([[theta + span, span], qb, dqb, ddqb])
        _, terms = problem.impact_kernel.value(u_in, [0.0])
        names = {"q": 7, "v_dir": 7, "u_g": 4, "u_v": 4, "F_g": 2, "F_v": 2, "kappa1": 1,
                 "kappa2": 1, "swing_foot": 2, **IMPACT_TERMS}  # fmt: skip
        out = {k: np.asarray(t).ravel() for k, t in split_terms(np.asarray(terms), names).items()}
        q, v = _stance_state(problem, theta + span, span, qb, dqb, 1.0)
        _close(out["q"], q)
        _close(out["v_dir"], v)
        _close(out["swing_foot"], robot.foot_position(q, 1))
        hits = walking_impact(robot, q, v)
        _close(out["v_plus"], hits.v_plus)
        _close(out["impulse"], hits.impulse)
        L_plus = robot.angular_momentum(q, hits.v_plus, robot.foot_position(q, 1))
        _close(out["momentum"], L_plus)
        L_minus = robot.angular_momentum(q, v, robot.foot_position(q, 0))
        _close(out["kappa1"], 1.0 / L_minus)  # theta_dot = kappa1 L


def _point(problem, rng: np.random.Generator) -> tuple[np.ndarray, list[float]]:
    """A point near the default guess at 2 m/s (every lifted variable perturbed too)."""
    x = problem.guess(2.0)
    return x * (1 + 0.02 * rng.standard_normal(x.size)), [2.0, DEFAULT_C_P, 0.8]


@pytest.mark.parametrize("gait", GAITS)
def test_chain_rule_derivatives_equal_automatic_differentiation(gait: str) -> None:
    problem = problem_for("human_five_link", gait)
    nlp = problem.nlp
    _, options = nlp._kernel_problem()
    x_sym, p_sym = nlp.x, nlp.p
    f, g = nlp.objective, nlp.g  # kernels inlined: one SX graph
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.shape[0])
    whole = ca.Function(
        "whole",
        [x_sym, p_sym, lam_f, lam_g],
        [ca.gradient(f, x_sym), ca.jacobian(g, x_sym),
         ca.hessian(lam_f * f + ca.dot(lam_g, g), x_sym)[0]],
    )  # fmt: skip
    rng = np.random.default_rng(3)
    for _ in range(2):
        x, p = _point(problem, rng)
        lf, lg = 0.7, rng.standard_normal(g.shape[0])
        grad, jac, hess = (np.asarray(ca.densify(v)) for v in whole(x, p, lf, lg))
        ours_grad = np.asarray(options["grad_f"](x, p)[1]).ravel()
        ours_jac = np.asarray(ca.densify(options["jac_g"](x, p)[1]))
        upper = np.asarray(ca.densify(options["hess_lag"](x, p, lf, lg)))
        ours_hess = np.triu(upper) + np.triu(upper, 1).T
        for ours, theirs in ((ours_grad, grad.ravel()), (ours_jac, jac), (ours_hess, hess)):
            scale = max(1.0, float(np.abs(theirs).max()))
            assert np.abs(ours - theirs).max() <= 1e-9 * scale
        # and the gradient against central differences of the objective
        objective = ca.Function("f", [x_sym, p_sym], [f])
        step = 1e-6
        for k in rng.choice(x.size, 6, replace=False):
            e = np.zeros(x.size)
            e[k] = step
            fd = (float(objective(x + e, p)) - float(objective(x - e, p))) / (2 * step)
            assert fd == pytest.approx(ours_grad[k], rel=1e-5, abs=1e-7)


def test_the_objective_evaluates_only_the_kernels_it_uses() -> None:
    """Walking's cost of transport uses one kernel term (the step length at the impact): its
    value and gradient must not evaluate the 30 stance nodes (a third of an iteration's kernel
    work), while the constraints' Jacobian does."""
    problem, options = problem_for("human_five_link", "walking").nlp._kernel_problem()

    def calls(function: ca.Function) -> str:
        return " ".join(str(function.instruction_MX(i)) for i in range(function.n_instructions()))

    objective = ca.Function("f", [problem["x"], problem["p"]], [problem["f"]])
    assert "stance_node" not in calls(options["grad_f"]) + calls(objective)
    assert "stance_impact" in calls(options["grad_f"])
    assert "stance_node_jac" in calls(options["jac_g"])


def test_inlining_follows_kernel_calls_added_later() -> None:
    """An expression inlined after more kernel calls were added uses their formulas too (the
    expanded formulas are kept per call): x**2 + sin(x) at each of two nodes."""
    from planar_biped.nlp.kernel_form import NodeKernel
    from planar_biped.nlp.program import NLP

    u, p = ca.SX.sym("u"), ca.SX.sym("p", 1)
    kernel = NodeKernel.of("toy", u, p, ca.SX(0, 1), ca.vertcat(u**2, ca.sin(u)), [], [], [])
    nlp = NLP()
    x = nlp.variable("x", 2)
    first = nlp.node(kernel, x[0], ca.DM([0.0]))
    (once,) = nlp.inline([first[0] + first[1]])
    second = nlp.node(kernel, x[1], ca.DM([0.0]))
    (both,) = nlp.inline([first[0] + second[1]])
    value = ca.Function("v", [nlp.x], [once, both])
    assert [float(v) for v in value([0.3, 1.1])] == pytest.approx(
        [0.3**2 + np.sin(0.3), 0.3**2 + np.sin(1.1)], rel=1e-14
    )
