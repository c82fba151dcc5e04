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

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planar_biped.bezier import bezier, fit_bezier
from planar_biped.evaluate import running_gait
from planar_biped.nlp import NLP
from planar_biped.problem import GaitProblem
from planar_biped.quadrature import gauss_legendre
from planar_biped.robot import Robot
from planar_biped.stance_phase import knee_bounds, stance_integrals, stance_terms
from planar_biped.zero_dynamics import FlightZeroDynamics, RobotFunctions

SWING_CLEARANCE = 0.02  # [m] swing-foot clearance at mid-stance, shaped 4 s (1 - s)
MIN_IMPULSE = 1e-3  # [N s per kg] normal touchdown impulse per unit of robot mass
MIN_FLIGHT = 0.005  # [s] shortest flight phase the optimizer may choose


@dataclass(frozen=True)
class RunningOrbit:
    """The parameters that rebuild a running orbit."""

    alpha: np.ndarray  # stance Bézier points, 4 x (M + 1)
    theta_plus: float
    theta_minus: float
    theta_dot_minus: float  # [rad/s] at lift-off
    alpha_flight: np.ndarray  # 4 x (M_f + 1)
    flight_duration: float  # [s]
    L_plus: float  # [kg m^2/s] about the new stance foot after touchdown
    L_minus: float  # [kg m^2/s] about the stance foot at lift-off
    L_com: float  # [kg m^2/s] about the centre of mass in flight
    delta: float

    def to_dict(self) -> dict:
        return {
            "alpha": self.alpha.tolist(),
            "theta_plus": self.theta_plus,
            "theta_minus": self.theta_minus,
            "theta_dot_minus": self.theta_dot_minus,
            "alpha_flight": self.alpha_flight.tolist(),
            "flight_duration": self.flight_duration,
            "L_plus": self.L_plus,
            "L_minus": self.L_minus,
            "L_com": self.L_com,
            "delta": self.delta,
            "phase_variable": "theta = pitch + hip_0 + knee_0 / 2",
        }


class RunningProblem(GaitProblem):
    """The running NLP for one robot and discretization; solve per speed."""

    orbit_type = RunningOrbit
    sample = staticmethod(running_gait)

    def __init__(
        self,
        robot: Robot,
        *,
        degree: int = 6,
        nodes: int = 30,
        flight_degree: int = 3,
        flight_nodes: int = 12,
        functions: RobotFunctions | None = None,
    ) -> None:
        if flight_degree < 3:
            raise ValueError("flight Bézier degree must be at least 3")
        super().__init__(robot, degree=degree, nodes=nodes, functions=functions)
        self.flight_degree = flight_degree
        self.swing_clearance = SWING_CLEARANCE
        self.min_flight = MIN_FLIGHT
        self.fz = FlightZeroDynamics(self.functions, flight_degree)
        self.flight_quadrature = gauss_legendre(flight_nodes)
        self._build()

    def _build(self) -> None:
        robot, zd, fz, fn = self.robot, self.zd, self.fz, self.functions
        Q, Qf = self.quadrature, self.flight_quadrature
        M, Mf = self.degree, self.flight_degree
        m, g = robot.mass, robot.gravity_acceleration
        weight = m * g
        c_b = ca.DM(zd.c_b)
        R_b = ca.DM(zd.swap_joints())
        P = ca.DM(robot.swap_matrix)
        nlp = NLP()
        speed, c_P, mu = nlp.parameter("speed"), nlp.parameter("c_P"), nlp.parameter("mu")
        A = nlp.variable("alpha", 4, M - 1, *knee_bounds(robot, M - 1))
        th_p = nlp.variable("theta_plus", 1, 1, -1.2, -0.0)
        th_m = nlp.variable("theta_minus", 1, 1, 0.0, 1.2)
        thd_m = nlp.variable("theta_dot_minus", 1, 1, 0.3, 30.0)
        Af = nlp.variable("alpha_flight", 4, Mf - 1, *knee_bounds(robot, Mf - 1))
        T_f = nlp.variable("flight_duration", 1, 1, MIN_FLIGHT, 0.6)
        sigma = nlp.variable("slack", 4, Q.size, 0.0, np.inf)
        sigma_f = nlp.variable("slack_flight", 4, Qf.size, 0.0, np.inf)

        alpha_M = A[:, -1]
        alpha_0 = R_b @ Af[:, -1]
        span = th_m - th_p
        # lift-off state (alpha_0 and alpha_1 do not enter at s = 1: placeholders)
        lo = zd.node(1.0, ca.horzcat(alpha_0, alpha_0, A), th_p, th_m, thd_m)
        q_lo, v_lo, k1_lo = lo[0], lo[1], lo[5]
        _, _, com_lo = fn.kinematics(q_lo)
        vcom_lo, L_com = fn.centroidal(q_lo, v_lo)
        alpha_f = ca.horzcat(alpha_M, alpha_M + T_f / Mf * v_lo[3:], Af)
        for leg in robot.legs:
            nlp.constrain("knee not hyperextended", leg.knee_sign * alpha_f[leg.knee_index - 3, 1])
        # flight: pitch by quadrature of the conserved angular momentum
        rates = ca.vertcat(*[fz.pitch_rate(float(s), alpha_f, T_f, L_com) for s in Qf.nodes])
        pitch_nodes = q_lo[2] + T_f * (ca.DM(Qf.cumulative) @ rates)
        pitch_td = q_lo[2] + T_f * ca.dot(ca.DM(Qf.weights), rates)
        flight_rate, flight_mech = [], []
        for k, s in enumerate(Qf.nodes):
            _, v, _, u, foot0, foot1 = fz.node(
                float(s), alpha_f, T_f, pitch_nodes[k], com_lo, vcom_lo, L_com
            )
            power = u * v[3:]
            flight_rate.append((c_P * u**2 + power) * T_f)  # [J] per unit s_f
            flight_mech.append(power * T_f)
            nlp.constrain("feet above ground in flight", foot0[1])
            nlp.constrain("feet above ground in flight", foot1[1])
        flight_rate = ca.horzcat(*flight_rate)
        nlp.constrain("flight slack >= electric power", sigma_f - flight_rate)
        q_td, v_td, _, _, foot0_td, foot1_td = fz.node(
            1.0, alpha_f, T_f, pitch_td, com_lo, vcom_lo, L_com
        )
        nlp.constrain("foot 1 touches down at T_f", foot1_td[1], 0.0, 0.0)
        nlp.constrain("feet above ground in flight", foot0_td[1])
        v_plus, impulse, _ = fn.impact(q_td, v_td)
        nlp.constrain("touchdown impulse Lambda_z > 0", impulse[1] / m, MIN_IMPULSE)
        nlp.constrain("impulse friction", (mu * impulse[1] - impulse[0]) / m)
        nlp.constrain("impulse friction", (mu * impulse[1] + impulse[0]) / m)
        v_rel = P @ v_plus
        omega_b = v_rel[3:]
        omega_th = v_rel[2] + ca.dot(c_b, omega_b)  # theta_dot+
        nlp.constrain("theta_dot+ > 0", omega_th, 0.05)
        nlp.constrain(
            "theta+ continues the pitch", th_p - (pitch_td + ca.dot(c_b, alpha_0)), 0.0, 0.0
        )
        alpha_1 = alpha_0 + span / M * omega_b / omega_th
        for leg in robot.legs:
            nlp.constrain("knee not hyperextended", leg.knee_sign * alpha_1[leg.knee_index - 3])
        alpha = ca.horzcat(alpha_0, alpha_1, A)
        L_plus = fn.momentum(q_td, v_plus, foot1_td)
        L_minus = thd_m / k1_lo
        nlp.constrain("L+ > 0", L_plus / (m * 1.0), 0.01)

        integrals = stance_integrals(zd, Q, alpha, th_p, th_m)
        stance = stance_terms(
            nlp,
            zd,
            Q,
            integrals,
            L_plus**2,
            sigma,
            alpha=alpha,
            th_p=th_p,
            th_m=th_m,
            c_P=c_P,
            mu=mu,
            clearance=self.swing_clearance,
            lift_off=True,
        )
        scale = m * robot.segment_lengths()[0][0] ** 2  # [kg m^2]
        nlp.constrain(
            "periodic orbit (L-)^2 = (L+)^2 + 2 int kappa2/kappa1",
            (L_minus**2 - L_plus**2 - 2 * integrals.integral) / scale**2,
            0.0,
            0.0,
        )
        step_length = foot1_td[0]
        step_time = stance.duration + T_f
        nlp.constrain("step length > 0", step_length, 0.05)
        nlp.constrain("average speed", step_length - speed * step_time, 0.0, 0.0)
        flight_work = ca.sum1(sigma_f) @ ca.DM(Qf.weights)
        nlp.objective = (stance.work + flight_work) / (weight * step_length)
        self.outputs = nlp.function(
            "running_outputs",
            {
                "alpha": alpha,
                "theta_plus": th_p,
                "theta_minus": th_m,
                "theta_dot_minus": thd_m,
                "alpha_flight": alpha_f,
                "flight_duration": T_f,
                "L_plus": L_plus,
                "L_minus": L_minus,
                "L_com": L_com,
                "delta": L_plus / L_minus,
                "stance_energy_rate": stance.energy_rate,
                "flight_energy_rate": flight_rate,
                "cot": nlp.objective,
                "step_length": step_length,
                "step_time": step_time,
            },
        )
        nlp.build()
        self.nlp = nlp

    # ---- initial points -------------------------------------------------------------
    def _with_slack(self, values: dict, speed: float) -> np.ndarray:
        values = dict(values)
        values["slack"] = np.zeros((4, self.quadrature.size))
        values["slack_flight"] = np.zeros((4, self.flight_quadrature.size))
        out = self.output_values(self.nlp.pack(values), speed)
        for key, name in (("slack", "stance_energy_rate"), ("slack_flight", "flight_energy_rate")):
            rate = np.nan_to_num(out[name], nan=0.0)
            values[key] = np.maximum(rate, 0.0) + 1.0
        return self.nlp.pack(values)

    def guess(
        self,
        speed: float,
        *,
        pitch: float = 0.15,
        knee_stance: float = 0.55,
        knee_back: float = 0.7,
        flight: float = 0.05,
        rate: float = 1.0,
    ) -> np.ndarray:
        """A symmetric running-like motion: bent stance knee, scissoring legs in flight.

        Trunk ``pitch`` [rad], stance and rear knee flexion [rad], ``flight`` duration [s],
        and theta_dot at lift-off ``rate`` times speed / leg length.
        """
        thigh, shank = self.robot.segment_lengths()[0]
        leg = thigh + shank
        phi = 0.2 * leg / 0.954 + 0.03 * (speed - 2.0)
        s = np.linspace(0, 1, 60)

        def joints(angle0, knee0, angle1, knee1):
            out = np.zeros((4, np.size(angle0)))
            for k, angle, knee in ((0, angle0, knee0), (1, angle1, knee1)):
                lg = self.robot.legs[k]
                out[lg.hip_index - 3] = lg.hip_sign * (angle - pitch - knee / 2)
                out[lg.knee_index - 3] = lg.knee_sign * knee
            return out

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
        alpha_f2 = lift_off + 2.0 / 3.0 * (touchdown - lift_off)
        values = {
            "alpha": alpha[:, 2:],
            "theta_plus": -phi,
            "theta_minus": phi,
            "theta_dot_minus": rate * speed / leg,
            "alpha_flight": np.column_stack([alpha_f2, touchdown]),
            "flight_duration": flight,
        }
        return self._with_slack(values, speed)

    def guess_from(self, parameters: dict, speed: float) -> np.ndarray:
        """The variables of a previous running solution (continuation)."""
        alpha = np.asarray(parameters["alpha"], dtype=float)
        if alpha.shape != (4, self.degree + 1):
            s = np.linspace(0, 1, 60)
            alpha = fit_bezier(bezier(alpha, s)[0], s, self.degree)
        alpha_f = np.asarray(parameters["alpha_flight"], dtype=float)
        if alpha_f.shape != (4, self.flight_degree + 1):
            s = np.linspace(0, 1, 30)
            alpha_f = fit_bezier(bezier(alpha_f, s)[0], s, self.flight_degree)
        values = {
            "alpha": alpha[:, 2:],
            "theta_plus": float(parameters["theta_plus"]),
            "theta_minus": float(parameters["theta_minus"]),
            "theta_dot_minus": float(parameters["theta_dot_minus"]),
            "alpha_flight": alpha_f[:, 2:],
            "flight_duration": float(parameters["flight_duration"]),
        }
        return self._with_slack(values, speed)
