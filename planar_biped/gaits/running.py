"""Optimal running: stance, lift-off, flight and touchdown as one reduced NLP per speed.

Stance (leg 0 on the ground) is the zero dynamics of :mod:`planar_biped.stance_phase`,
ending at theta- where the normal force reaches zero (lift-off, every state continuous).
Flight: the joints follow degree-3 Bézier curves in s_f = t / T_f whose first two points
continue the stance curves in position and velocity (alpha_f0 = alpha_M, alpha_f1 =
alpha_f0 + T_f / 3 qb_dot-); the centre of mass is ballistic and the angular momentum about it
constant, which gives the pitch (:class:`~planar_biped.zero_dynamics.FlightZeroDynamics`).
Touchdown of foot 1 is a rigid impact from flight, then the legs are relabelled and the HZD
invariance conditions apply as in walking: alpha_0 = R alpha_f3, theta+ = pitch_td + c_b .
alpha_0 and alpha_1 from the post-impact velocity. Unlike walking the orbit is not closed
form (the flight is not homogeneous in velocity), so theta_dot at lift-off is a variable and
periodicity, (L-)^2 = (L+)^2 + 2 int kappa2 / kappa1 dtheta, an equality constraint.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planar_biped.defaults import (
    DEFAULT_DEGREE,
    DEFAULT_NODES,
    FLIGHT_DEGREE,
    FLIGHT_NODES,
    LONGEST_FLIGHT,
    MAX_LIFT_OFF_RATE,
    MIN_FLIGHT,
    MIN_FLIGHT_DEGREE,
    MIN_LIFT_OFF_RATE,
    MIN_STEP,
    MIN_THETA_DOT_PLUS,
    STANCE_SWEEP,
    SWING_CLEARANCE,
)
from planar_biped.gait import Gait
from planar_biped.gaits.flight import flight_checks, flight_kernel, flight_terms
from planar_biped.gaits.limits import Limits, constrain_knees, constrain_relabelled, knee_bounds
from planar_biped.gaits.problem import FIT_SAMPLES, FLIGHT_FIT_SAMPLES, GaitProblem, refit
from planar_biped.gaits.stance import (
    stance_checks,
    stance_end,
    stance_in_time,
    stance_nodes,
    stance_samples,
    stance_terms,
)
from planar_biped.gaits.step_sampling import (
    dense_flight,
    file_trajectory,
    lift_off,
    lift_off_check,
    step_metrics,
)
from planar_biped.gaits.touchdown import (
    constrain_impulse,
    constrain_positive_momentum,
    impact_of,
    second_points,
    touchdown,
    touchdown_kernel,
)
from planar_biped.hzd.bezier import fit_bezier
from planar_biped.hzd.orbits import RunningOrbit
from planar_biped.hzd.quadrature import gauss_legendre
from planar_biped.hzd.zero_dynamics import FlightZeroDynamics
from planar_biped.model.functions import RobotFunctions, named
from planar_biped.model.impact import running_touchdown
from planar_biped.model.robot import Robot
from planar_biped.model.scales import characteristic_momentum
from planar_biped.nlp.assemble import DENSE_SAMPLES, assemble
from planar_biped.nlp.program import NLP, Solution


class RunningProblem(GaitProblem):
    """The running NLP for one robot and discretization; solve per speed."""

    orbit_type = RunningOrbit
    kind = "running"

    def __init__(
        self,
        robot: Robot,
        *,
        degree: int = DEFAULT_DEGREE,
        nodes: int = DEFAULT_NODES,
        flight_degree: int = FLIGHT_DEGREE,
        flight_nodes: int = FLIGHT_NODES,
        clearance: float = SWING_CLEARANCE,
        min_flight: float = MIN_FLIGHT,
        functions: RobotFunctions | None = None,
        max_torque_rate: float | None = None,
        braking_cost: float = 0.0,
    ) -> None:
        if flight_degree < MIN_FLIGHT_DEGREE:
            raise ValueError(
                f"flight Bézier degree must be at least {MIN_FLIGHT_DEGREE}, got {flight_degree}"
            )
        bounds = {"max_torque_rate": max_torque_rate, "braking_cost": braking_cost}
        super().__init__(robot, degree=degree, nodes=nodes, functions=functions, **bounds)
        self.flight_degree = flight_degree
        self.swing_clearance = clearance  # [m]
        self.min_flight = min_flight  # [s]
        self.fz = FlightZeroDynamics(self.functions, flight_degree)
        self.flight_quadrature = gauss_legendre(flight_nodes)
        self.flight_kernel = flight_kernel(self.fz, self.braking_cost)
        self.touchdown_kernel = touchdown_kernel(self.functions, self.zd)
        self._build()

    def _rows(self, nlp: NLP, limits: Limits, speed, c_P, mu) -> dict[str, ca.SX]:
        """The step's variables, rows and objective; returns the outputs (the orbit's fields,
        the cot, the slacks' integrands)."""
        robot, zd, Q, Qf = self.robot, self.zd, self.quadrature, self.flight_quadrature
        M, Mf, units = self.degree, self.flight_degree, self.units
        th_0 = self.theta_standing
        A = nlp.variable("alpha", 4, M - 1, *knee_bounds(robot, M - 1))
        th_p = nlp.variable("theta_plus", 1, 1, th_0 - STANCE_SWEEP, th_0 - 0.0)
        th_m = nlp.variable("theta_minus", 1, 1, th_0 + 0.0, th_0 + STANCE_SWEEP)
        rates = (MIN_LIFT_OFF_RATE * units.rate, MAX_LIFT_OFF_RATE * units.rate)
        thd_m = nlp.variable("theta_dot_minus", 1, 1, *rates, scale=units.rate)
        Af = nlp.variable("alpha_flight", 4, Mf - 1, *knee_bounds(robot, Mf - 1))
        longest = max(LONGEST_FLIGHT * units.time, 2 * self.min_flight)  # [s]
        T_f = nlp.variable("flight_duration", 1, 1, self.min_flight, longest, scale=units.time)
        sigma = nlp.variable("slack", 4, Q.size, 0.0, np.inf, scale=units.energy)
        sigma_f = nlp.variable("slack_flight", 4, Qf.size, 0.0, np.inf, scale=units.energy)
        alpha_0 = ca.DM(zd.swap_joints()) @ Af[:, -1]
        # alpha_1 lifted: the kernels' inputs linear in the variables (alpha_0 and alpha_1 do
        # not enter the lift-off state at s = 1)
        alpha_1 = nlp.variable("alpha_1", 4, 1)
        alpha = ca.horzcat(alpha_0, alpha_1, A)
        ends = [(s, stance_end(nlp, self.end_kernel, alpha, th_p, th_m, s)) for s in (0.0, 1.0)]
        lift_off = ends[1][1]
        flight = self._flight_rows(nlp, limits, lift_off, thd_m, A[:, -1], Af, T_f, sigma_f, c_P)
        post, L_plus = self._touchdown_rows(nlp, limits, flight, alpha_0, th_p, mu)
        nlp.tie("alpha_1", alpha_1, second_points(alpha_0, th_m - th_p, M, post))
        constrain_relabelled(nlp, robot, alpha_0, limits)
        constrain_knees(nlp, robot, alpha_1, limits)
        L_minus = thd_m / lift_off["kappa1"]
        constrain_positive_momentum(nlp, robot, L_plus)
        where = {"alpha": alpha, "th_p": th_p, "th_m": th_m}
        nodes = stance_nodes(
            nlp, zd, self.kernel, Q, sigma, **where, c_P=c_P, mu=mu, height=self.swing_clearance
        )
        stance = stance_terms(
            nlp, zd, Q, nodes, L_plus**2, sigma, ends=ends, mu=mu, lift_off=True, limits=limits,
            max_torque_rate=self.max_torque_rate,
        )  # fmt: skip
        scale = robot.mass * robot.segment_lengths()[0][0] ** 2  # [kg m^2]
        nlp.constrain(
            "periodic orbit (L-)^2 = (L+)^2 + 2 int kappa2/kappa1",
            (L_minus**2 - L_plus**2 - 2 * nodes.integral) / scale**2,
            0.0,
            0.0,
            scale=units.rate**2,
        )
        # the step length a variable bounded below by the shortest step: the cot's pole at
        # zero length is outside the bounds, which every iterate keeps. (As an expression,
        # 3 of 23 random starts of the default sweep drove it through zero, the cot to -8,
        # and failed; with the bound 1 of 55 fails and the sweep's running iterations fell
        # by 13 %, the default guess at 2 m/s from 139 to 79.)
        foot1_td = flight["terms"].foot1_touchdown
        step_length = nlp.lift("step_length", foot1_td[0], units.length, MIN_STEP * units.length)
        step_time = stance.duration + T_f
        distance = step_length - speed * step_time
        nlp.constrain("average speed", distance, 0.0, 0.0, scale=units.length)
        weight = robot.mass * robot.gravity_acceleration
        nlp.objective = (stance.work + flight["terms"].work) / (weight * step_length)
        return {
            "alpha": alpha,
            "theta_plus": th_p,
            "theta_minus": th_m,
            "theta_dot_minus": thd_m,
            "alpha_flight": flight["alpha_flight"],
            "flight_duration": T_f,
            "L_plus": L_plus,
            "L_minus": L_minus,
            "L_com": flight["L_com"],
            "delta": L_plus / L_minus,
            "stance_energy_rate": stance.energy_rate,
            "flight_energy_rate": flight["terms"].energy_rate,
            "cot": nlp.objective,
            "step_length": step_length,
            "step_time": step_time,
        }

    def _flight_rows(
        self, nlp: NLP, limits: Limits, lift_off: dict, thd_m, alpha_M, Af, T_f, sigma_f, c_P
    ) -> dict:
        """The flight from the lift-off state (``lift_off``: the stance's end kernel's terms
        at theta-, theta_dot- ``thd_m`` [rad/s]): its first Bézier points continue the stance
        in position and velocity, alpha_f0 = alpha_M, alpha_f1 = alpha_M + T_f / M_f qb_dot-
        (lifted, as L_com: the flight kernels' inputs linear in the variables)."""
        robot, fn, Mf = self.robot, self.functions, self.flight_degree
        q_lo, v_lo = lift_off["q"], lift_off["v_dir"] * thd_m
        com_lo = named(fn.kinematics, q_lo)["com"]
        vcom_lo, L_com = fn.centroidal(q_lo, v_lo)
        alpha_f1 = alpha_M + T_f / Mf * v_lo[3:]
        L_com = nlp.lift("L_com", L_com, scale=characteristic_momentum(robot))
        alpha_f1 = nlp.lift("alpha_flight_1", alpha_f1)
        alpha_f = ca.horzcat(alpha_M, alpha_f1, Af)
        constrain_knees(nlp, robot, alpha_f[:, 1], limits)
        where = {"alpha_f": alpha_f, "T_f": T_f, "q_lo": q_lo, "com_lo": com_lo,
                 "vcom_lo": vcom_lo, "L_com": L_com, "c_P": c_P, "limits": limits}  # fmt: skip
        terms = flight_terms(nlp, self.fz, self.flight_kernel, self.flight_quadrature, sigma_f,
                             **where, max_torque_rate=self.max_torque_rate)  # fmt: skip
        return {"terms": terms, "alpha_flight": alpha_f, "L_com": L_com}

    def _touchdown_rows(self, nlp: NLP, limits: Limits, flight: dict, alpha_0, th_p, mu):
        """The touchdown of foot 1 after the flight (its kernel's inputs lifted: pitch and
        v-), the impulse's rows, theta_dot+ > 0 and theta+ = pitch_td + c_b . alpha_0 (the
        pitch continuous through the impact). Returns the impact and L+ [kg m^2/s]."""
        robot, units = self.robot, self.units
        terms = flight["terms"]
        q_td = terms.q_touchdown
        # q_td[3:]: the flight's last Bézier points, variables
        impact, _ = touchdown(nlp, self.touchdown_kernel, q_td, terms.v_touchdown, q_td[3:],
                              units)  # fmt: skip
        post, L_plus = impact_of(impact), impact["momentum"]
        constrain_impulse(nlp, post.impulse, mu, robot, units.speed)
        nlp.constrain(
            "theta_dot+ > 0", post.theta_dot, MIN_THETA_DOT_PLUS * units.rate, scale=units.rate
        )
        pitch_continues = th_p - (q_td[2] + ca.dot(ca.DM(self.zd.c_b), alpha_0))
        nlp.constrain("theta+ continues the pitch", pitch_continues, 0.0, 0.0)
        return post, L_plus

    # ---- initial points -------------------------------------------------------------
    def _with_slack(self, values: dict, speed: float) -> np.ndarray:
        """``values`` with slacks just above the integrands' mechanical parts (c_P = 0), as
        walking's (``WalkingProblem._with_slack``; with the electric power, running at
        2 m/s from the default guess takes 145 instead of 117 iterations, to an optimum
        1.5e-4 dearer)."""
        values = dict(values)
        values["slack"] = np.zeros((4, self.quadrature.size))
        values["slack_flight"] = np.zeros((4, self.flight_quadrature.size))
        out = self.output_values(self.nlp.pack(values), speed, c_P=0.0)
        for key, name in (("slack", "stance_energy_rate"), ("slack_flight", "flight_energy_rate")):
            rate = np.nan_to_num(out[name], nan=0.0)
            values[key] = np.maximum(rate, 0.0) + self.units.energy
        return self.nlp.pack(values)

    def guess(
        self,
        speed: float,
        *,
        pitch: float = 0.15,
        knee_stance: float = 0.55,
        knee_back: float = 0.7,
        flight: float | None = None,
        rate: float = 1.0,
    ) -> np.ndarray:
        """A symmetric running-like motion: bent stance knee, scissoring legs in flight.

        Trunk ``pitch`` [rad], stance and rear knee flexion [rad], ``flight`` duration [s]
        (default 0.05 s Froude-scaled), and theta_dot at lift-off ``rate`` times speed / leg
        length.
        """
        thigh, shank = self.robot.segment_lengths()[0]
        leg = thigh + shank
        flight = 0.05 * self.units.time if flight is None else flight
        phi = 0.2 + 0.03 * (speed / self.units.speed - 2.0)  # [rad] half the stance sweep
        s = np.linspace(0, 1, FIT_SAMPLES)

        def joints(angle0, knee0, angle1, knee1):
            out = np.zeros((4, np.size(angle0)))
            for k, angle, knee in ((0, angle0, knee0), (1, angle1, knee1)):
                lg = self.robot.legs[k]
                out[lg.hip_index - 3] = lg.hip_sign * (angle - pitch - knee / 2)
                out[lg.knee_index - 3] = lg.knee_sign * knee
            return out + self.robot.standing[3:, None]  # the zero pose need not be standing

        ones = np.ones_like(s)
        stance = joints(
            -phi + 2 * phi * s,
            knee_stance * ones,
            (phi + 0.05) - (2 * phi) * s,
            knee_back + 0.6 * np.sin(np.pi * s) ** 2 - (knee_back - 0.5) * s,
        )
        alpha = fit_bezier(stance, s, self.degree)
        lift_off = alpha[:, -1]
        touchdown = joints(
            np.array([phi + 0.05]), np.array([knee_back]), np.array([-phi]), np.array([knee_stance])
        )[:, 0]
        # the flight's free points on the line from lift-off to touchdown (alpha_f1 follows
        # from the lift-off velocity)
        Mf = self.flight_degree
        line = [lift_off + j / Mf * (touchdown - lift_off) for j in range(2, Mf)]
        values = {
            "alpha": alpha[:, 2:],
            "theta_plus": self.theta_standing - phi,
            "theta_minus": self.theta_standing + phi,
            "theta_dot_minus": rate * speed / leg,
            "alpha_flight": np.column_stack([*line, touchdown]),
            "flight_duration": flight,
        }
        return self._with_slack(values, speed)

    def random_guess(self, speed: float, rng: np.random.Generator) -> np.ndarray:
        """A start of the multi-start search: the guess's shape drawn from plausible ranges."""
        return self.guess(
            speed,
            pitch=rng.uniform(0.05, 0.3),
            knee_stance=rng.uniform(0.35, 0.75),
            knee_back=rng.uniform(0.45, 1.0),
            flight=rng.uniform(0.02, 0.1) * self.units.time,
            rate=rng.uniform(0.8, 1.2),
        )

    def guess_from(self, parameters: dict, speed: float) -> np.ndarray:
        """The variables of a previous running solution (continuation)."""
        alpha = refit(parameters["alpha"], self.degree)
        alpha_f = refit(parameters["alpha_flight"], self.flight_degree, FLIGHT_FIT_SAMPLES)
        values = {
            "alpha": alpha[:, 2:],
            "theta_plus": float(parameters["theta_plus"]),
            "theta_minus": float(parameters["theta_minus"]),
            "theta_dot_minus": float(parameters["theta_dot_minus"]),
            "alpha_flight": alpha_f[:, 2:],
            "flight_duration": float(parameters["flight_duration"]),
        }
        return self._with_slack(values, speed)

    def discretization(self) -> dict[str, int]:
        return {
            **super().discretization(),
            "flight_degree": self.flight_degree,
            "flight_nodes": self.flight_quadrature.size,
            "min_flight": self.min_flight,
        }

    def sample(
        self,
        orbit: RunningOrbit,
        solution: Solution,
        *,
        speed: float,
        c_P: float,
        mu: float,
        urdf_given: str | None = None,
    ) -> Gait:
        """The sampled running gait (stance then flight) with metrics and an honest flag."""
        robot = self.robot
        args = (self.zd, orbit.alpha, orbit.theta_plus, orbit.theta_minus)
        reasons: list[str] = []
        T_s, clock = stance_in_time(*args, orbit.L_plus)
        if T_s is None:
            reasons.append("the stance zero dynamics do not reach theta- (theta_dot vanishes)")
            T_s = clock.end
        T_f = orbit.flight_duration
        t_stance = np.linspace(0.0, T_s, DENSE_SAMPLES)
        stance = stance_samples(*args, clock, t_stance)
        s_flight, flight = dense_flight(self.fz, orbit, stance)
        q_td, v_td = flight["q"][-1], flight["v"][-1]
        step_length = float(robot.foot_position(q_td, 1)[0])  # the old stance foot is at x = 0
        hits = running_touchdown(robot, q_td, v_td)
        if not hits.admissible:
            reasons.append("touchdown impulse not admissible (Lambda_z <= 0)")
        parts = [(t_stance, stance), (s_flight * T_f, flight)]
        metrics = step_metrics(robot, parts, c_P, (q_td, v_td, hits), step_length, (T_s, T_f))
        reasons += stance_checks(stance, robot, mu, lift_off=True)
        reasons += lift_off_check(stance, robot)
        reasons += flight_checks(flight, robot)
        flight_arc = (self.fz, orbit, lift_off(stance))
        trajectory = file_trajectory(robot, args, clock, T_s, flight_arc)
        cot_quadrature = self.output_values(solution.x, speed, c_P, mu)["cot"]
        notes = []
        if T_f <= 1.01 * self.min_flight:  # honest: a run that would rather not fly
            notes.append(
                f"the flight phase is at its lower bound ({self.min_flight} s): the optimal "
                "run at this speed would rather not leave the ground"
            )
        gait = assemble(
            "running",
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
            notes=notes,
        )
        return self.rate_record(gait, parts)
