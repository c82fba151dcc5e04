"""Optimal walking: the reduced (HZD) nonlinear program of paper section 3 for one speed.

Decision variables: the Bézier control points alpha_2 .. alpha_M of the four joints, theta-
and the slacks of max(., 0) in eq. (6). The HZD invariance conditions fix the rest
(Westervelt et al. 2007, Thm. 6.2 and section 6.3.1):

- configuration: alpha_0 = R alpha_M (the relabelled pre-impact joints), and
  theta+ = theta- - c_b . alpha_M + c_b . alpha_0 (the pitch is continuous);
- velocity: alpha_1 = alpha_0 + (theta- - theta+) / M * qb_dot+ / theta_dot+ with
  (theta_dot+, qb_dot+) the relabelled post-impact velocity of a unit pre-impact theta_dot.

The periodic orbit is closed-form (DESIGN.md physics notes): with L+ = delta L- and
d(L^2 / 2) / dtheta = kappa2 / kappa1,

    (L-)^2 (1 - delta^2) = 2 int_{theta+}^{theta-} kappa2 / kappa1 dtheta,

evaluated by Gauss-Legendre quadrature, L(theta)^2 at the nodes by the cumulative matrix, the
step time as int dtheta / theta_dot. The cost of transport (eq. 6) is the quadrature of
max(c_P u^2 + u qb_dot, 0) dt over the step, divided by m g l_step; the max(., 0) is exact
through slack variables sigma >= 0, sigma >= integrand (an epigraph), not a smoothing.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planar_biped.defaults import (
    DEFAULT_DEGREE,
    DEFAULT_NODES,
    MIN_DELTA_GAP,
    MIN_LIFTOFF_SPEED,
    MIN_STEP,
    MIN_WALK_SWEEP,
    STANCE_SWEEP,
    SWING_CLEARANCE,
)
from planar_biped.gait import Gait
from planar_biped.gaits.limits import Limits, constrain_knees, constrain_relabelled, knee_bounds
from planar_biped.gaits.problem import FIT_SAMPLES, GaitProblem, refit
from planar_biped.gaits.stance import (
    END_TERMS,
    stance_checks,
    stance_end,
    stance_in_time,
    stance_nodes,
    stance_samples,
    stance_terms,
)
from planar_biped.gaits.step_sampling import file_trajectory, step_metrics
from planar_biped.gaits.touchdown import (
    IMPACT_TERMS,
    constrain_impulse,
    impact_kernel,
    impact_of,
    second_points,
)
from planar_biped.hzd.bezier import fit_bezier
from planar_biped.hzd.orbits import WalkingOrbit
from planar_biped.model.functions import RobotFunctions
from planar_biped.model.impact import walking_impact
from planar_biped.model.robot import Robot
from planar_biped.nlp.assemble import DENSE_SAMPLES, assemble
from planar_biped.nlp.program import NLP, Solution


class WalkingProblem(GaitProblem):
    """The walking NLP for one robot, Bézier degree and quadrature size; solve per speed."""

    orbit_type = WalkingOrbit
    kind = "walking"

    def __init__(
        self,
        robot: Robot,
        *,
        degree: int = DEFAULT_DEGREE,
        nodes: int = DEFAULT_NODES,
        clearance: float = SWING_CLEARANCE,
        functions: RobotFunctions | None = None,
        max_torque_rate: float | None = None,
        braking_cost: float = 0.0,
        max_eigenvalue: float | None = None,
    ) -> None:
        bounds = {"max_torque_rate": max_torque_rate, "braking_cost": braking_cost}
        super().__init__(robot, degree=degree, nodes=nodes, functions=functions, **bounds)
        self.swing_clearance = clearance  # [m]
        # delta^2 <= this: the restricted Poincaré map's eigenvalue (ProblemSettings)
        self.max_eigenvalue = None if max_eigenvalue is None else float(max_eigenvalue)
        self.impact_kernel = impact_kernel(self.functions, self.zd)
        self._build()

    def _rows(self, nlp: NLP, limits: Limits, speed, c_P, mu) -> dict[str, ca.SX]:
        """The step's variables, rows and objective; returns the outputs (the orbit's fields,
        the cot, the slacks' integrands)."""
        robot, zd, Q, M = self.robot, self.zd, self.quadrature, self.degree
        weight = robot.mass * robot.gravity_acceleration
        units = self.units  # rows and variables in the robot's units (model.scales)
        A = nlp.variable("alpha", 4, M - 1, *knee_bounds(robot, M - 1))
        th_0 = self.theta_standing
        th_m = nlp.variable("theta_minus", 1, 1, th_0 + MIN_WALK_SWEEP, th_0 + STANCE_SWEEP)
        sigma = nlp.variable("slack", 4, Q.size, 0.0, np.inf, scale=units.energy)
        step = self._touchdown_rows(nlp, limits, A, th_m)
        where = {"alpha": step["alpha"], "th_p": step["theta_plus"], "th_m": th_m}
        nodes = stance_nodes(
            nlp, zd, self.kernel, Q, sigma, **where, c_P=c_P, mu=mu, height=self.swing_clearance
        )
        delta, post, pre = step["delta"], step["post"], step["pre"]
        L2_minus = 2 * nodes.integral / (1 - delta**2)  # the closed-form periodic orbit
        stance = stance_terms(
            nlp, zd, Q, nodes, delta**2 * L2_minus, sigma, ends=step["ends"], mu=mu,
            lift_off=False, limits=limits, max_torque_rate=self.max_torque_rate,
        )  # fmt: skip
        # an expression, not running's bounded variable: walking's starts never take it
        # through zero, and as a variable the default sweep's walking took 6 % more iterations
        step_length = pre["swing_foot"][0]
        nlp.constrain("orbit integral > 0", nodes.integral / weight, scale=units.unit(3, 1))
        nlp.constrain("delta^2 < 1", 1 - delta**2, MIN_DELTA_GAP)
        if self.max_eigenvalue is not None:  # the restricted Poincaré map's eigenvalue
            nlp.constrain("delta^2 <= max_eigenvalue", self.max_eigenvalue - delta**2)
        nlp.constrain("delta > 0", delta)
        nlp.constrain("theta_dot+ > 0", post.theta_dot)
        constrain_impulse(nlp, post.impulse, mu, robot, units.length)  # per unit theta_dot-
        theta_dot_minus = pre["kappa1"] * ca.sqrt(ca.fmax(L2_minus, 0))  # [rad/s]
        lift_off_speed = post.released_foot_velocity[1] * theta_dot_minus  # [m/s]
        nlp.constrain(
            "released foot lifts off [m/s]",
            lift_off_speed,
            MIN_LIFTOFF_SPEED * units.speed,
            scale=units.speed,
        )
        constrain_knees(nlp, robot, step["alpha"][:, 1], limits)  # alpha_1: not bounded
        touchdown_height = pre["swing_foot"][1]
        nlp.constrain(
            "swing foot touches down at theta-", touchdown_height, 0.0, 0.0, scale=units.length
        )
        nlp.constrain("step length > 0", step_length, MIN_STEP * units.length, scale=units.length)
        distance = step_length - speed * stance.duration
        nlp.constrain("average speed", distance, 0.0, 0.0, scale=units.length)
        nlp.objective = stance.work / (weight * step_length)
        return {
            "alpha": step["alpha"],
            "theta_plus": step["theta_plus"],
            "theta_minus": th_m,
            "L_minus": ca.sqrt(ca.fmax(L2_minus, 0)),
            "delta": delta,
            "step_time": stance.duration,
            "step_length": step_length,
            "energy_rate": stance.energy_rate,
            "cot": nlp.objective,
            "positive_work": nodes.span
            * ca.sum1(ca.fmax(stance.mech_rate, 0))
            @ ca.DM(Q.weights)
            / (weight * step_length),
        }

    def _touchdown_rows(self, nlp: NLP, limits: Limits, A: ca.SX, th_m: ca.SX) -> dict:
        """The HZD invariance conditions through the impact at theta- (per unit theta_dot-):
        alpha_0 = R alpha_M, theta+ from the continuous pitch, alpha_1 (lifted) from the
        relabelled post-impact velocity, and delta = L+ / L- = L+ kappa1(theta-). Returns the
        full Bézier points, theta+, the stance's end kernels' terms (``ends``, ``pre``: at
        theta- with the impact), the impact (``post``) and delta."""
        zd, M = self.zd, self.degree
        c_b = ca.DM(zd.c_b)
        alpha_M = A[:, -1]
        alpha_0 = ca.DM(zd.swap_joints()) @ alpha_M
        th_p = th_m - ca.dot(c_b, alpha_M) + ca.dot(c_b, alpha_0)
        # alpha_1 lifted: the kernels' inputs linear in the variables (it does not enter at
        # s = 1, where the impact's kernel is called)
        alpha_1 = nlp.variable("alpha_1", 4, 1)
        alpha = ca.horzcat(alpha_0, alpha_1, A)
        layout = {**END_TERMS, **IMPACT_TERMS}
        pre = stance_end(nlp, self.impact_kernel, alpha, th_p, th_m, 1.0, layout)
        ends = [(0.0, stance_end(nlp, self.end_kernel, alpha, th_p, th_m, 0.0)), (1.0, pre)]
        post = impact_of(pre)  # per unit theta_dot-
        nlp.tie("alpha_1", alpha_1, second_points(alpha_0, th_m - th_p, M, post))
        constrain_relabelled(nlp, self.robot, alpha_0, limits)
        delta = pre["momentum"] * pre["kappa1"]  # L+ / L-, L- = 1 / kappa1(theta-)
        return {"alpha": alpha, "theta_plus": th_p, "ends": ends, "pre": pre, "post": post,
                "delta": delta}  # fmt: skip

    def discretization(self) -> dict:
        """The base's record, and the bound on delta^2 only when set (a file without it has
        the paper's problem)."""
        recorded = super().discretization()
        if self.max_eigenvalue is not None:
            recorded["max_eigenvalue"] = self.max_eigenvalue
        return recorded

    def _with_slack(self, alpha_free: np.ndarray, theta_minus: float, speed: float):
        """A full variable vector with slacks just above the integrand's mechanical part
        (c_P = 0) at that point: the electric rows start violated and IPOPT's first
        iterations, at a large barrier, fix them. (Measured: slacks above the electric power
        itself send walking at 2 m/s from the default guess to a local optimum 43 % dearer,
        cot 0.2016 in 134 iterations instead of 0.1413 in 64.)"""
        values = {
            "alpha": alpha_free,
            "theta_minus": theta_minus,
            "slack": np.zeros((4, self.quadrature.size)),
        }
        rate = self.output_values(self.nlp.pack(values), speed, c_P=0.0)["energy_rate"]
        values["slack"] = np.maximum(np.nan_to_num(rate, nan=0.0), 0.0) + self.units.energy
        return self.nlp.pack(values)

    def guess(
        self,
        speed: float,
        *,
        step: float | None = None,
        pitch: float = 0.2,
        knee: float = 0.5,
        swing_knee: float = 0.5,
        retraction: float = 0.0,
    ) -> np.ndarray:
        """A simple symmetric gait as the initial point: trunk leaning forward, knees bent.

        ``step`` [m] (default from the speed and leg length), trunk ``pitch`` [rad], stance
        ``knee`` flexion [rad], the extra ``swing_knee`` flexion at mid-swing [rad] and the
        swing leg's ``retraction`` [rad] (how far it reaches beyond its touchdown angle late in
        the swing and comes back).

        The defaults are near the optima (the human's lean its trunk 0.17-0.37 rad and bend
        the stance knee 0.39-0.65 rad at 1.5-2.5 m/s, the swing knee to 0.7-1.1 rad). From
        them IPOPT reaches the same optima as from the previous, nearly straight-legged guess
        (pitch 0.12, knee 0.15, swing knee 0.9) at all 11 speeds of 1.5-2.5 m/s (Froude-scaled)
        for each shipped robot, in 461 instead of 623 iterations for the human, 427 instead
        of 461 for RABBIT and 466 instead of 470 for Talos.
        """
        thigh, shank = self.robot.segment_lengths()[0]
        leg = thigh + shank
        if step is None:
            step = self._step(speed)
        phi = np.arcsin(min(0.45 * step / leg, 0.9))
        s = np.linspace(0, 1, FIT_SAMPLES)
        stance_angle = -phi + 2 * phi * s
        swing_angle = phi - 2 * phi * s - retraction * s * np.sin(np.pi * s)
        swing_knee = knee + swing_knee * np.sin(np.pi * s) ** 2
        curves = np.zeros((4, s.size))
        for leg_k, angle, knee_k in (
            (0, stance_angle, np.full_like(s, knee)),
            (1, swing_angle, swing_knee),
        ):
            lg = self.robot.legs[leg_k]
            curves[lg.hip_index - 3] = lg.hip_sign * (angle - pitch - knee_k / 2)
            curves[lg.knee_index - 3] = lg.knee_sign * knee_k
        curves += self.robot.standing[3:, None]  # the URDF's zero pose need not be standing
        alpha = fit_bezier(curves, s, self.degree)
        return self._with_slack(alpha[:, 2:], self.theta_standing + phi, speed)

    def _step(self, speed: float) -> float:
        """A plausible step length [m] at a speed [m/s]: the human's, Froude-scaled."""
        human_speed = speed / self.units.speed
        return float(np.clip(0.22 + 0.16 * human_speed, 0.3, 0.8)) * self.units.length

    def random_guess(self, speed: float, rng: np.random.Generator) -> np.ndarray:
        """A start of the multi-start search: the guess's shape drawn from plausible ranges."""
        return self.guess(
            speed,
            step=self._step(speed) * rng.uniform(0.8, 1.2),
            pitch=rng.uniform(0.0, 0.3),
            knee=rng.uniform(0.05, 0.4),
            swing_knee=rng.uniform(0.5, 1.3),
            retraction=rng.uniform(0.0, 0.15),
        )

    def guess_from(self, parameters: dict, speed: float) -> np.ndarray:
        """The variables of a previous walking solution (continuation in speed or c_P)."""
        alpha = refit(parameters["alpha"], self.degree)  # another degree: refit the curves
        return self._with_slack(alpha[:, 2:], float(parameters["theta_minus"]), speed)

    def sample(
        self,
        orbit: WalkingOrbit,
        solution: Solution,
        *,
        speed: float,
        c_P: float,
        mu: float,
        urdf_given: str | None = None,
    ) -> Gait:
        """The sampled walking gait with its Table 1 metrics and an honest ``converged`` flag."""
        robot, zd = self.robot, self.zd
        args = (zd, orbit.alpha, orbit.theta_plus, orbit.theta_minus)
        reasons: list[str] = []
        duration, clock = stance_in_time(*args, orbit.delta * orbit.L_minus)
        if duration is None:
            reasons.append("the zero dynamics do not reach theta- (theta_dot vanishes)")
            duration = clock.end
        t_dense = np.linspace(0.0, duration, DENSE_SAMPLES)
        dense = stance_samples(*args, clock, t_dense)
        q_end, v_end = dense["q"][-1], dense["v"][-1]
        step_length = float(robot.foot_position(q_end, 1)[0] - robot.foot_position(q_end, 0)[0])
        hits = walking_impact(robot, q_end, v_end)
        if not hits.admissible:
            reasons.append("impact not admissible (Lambda_z <= 0 or the released foot stays down)")
        parts = [(t_dense, dense)]
        metrics = step_metrics(
            robot, parts, c_P, (q_end, v_end, hits), step_length, (duration, 0.0)
        )
        reasons += stance_checks(dense, robot, mu, lift_off=False)
        trajectory = file_trajectory(robot, args, clock, duration)
        cot_quadrature = self.output_values(solution.x, speed, c_P, mu)["cot"]
        gait = assemble(
            "walking",
            self,
            orbit,
            solution,
            speed=speed,
            c_P=c_P,
            mu=mu,
            urdf_given=urdf_given,
            reasons=reasons,
            metrics=metrics,
            trajectory=trajectory,
            cot_quadrature=cot_quadrature,
        )
        return self.rate_record(gait, parts)
