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

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planar_biped.bezier import bezier, fit_bezier
from planar_biped.evaluate import walking_gait
from planar_biped.nlp import NLP
from planar_biped.problem import GaitProblem
from planar_biped.robot import Robot
from planar_biped.stance_phase import knee_bounds, stance_integrals, stance_terms
from planar_biped.zero_dynamics import RobotFunctions

SWING_CLEARANCE = 0.02  # [m] swing-foot clearance at mid-step, shaped 4 s (1 - s)
MIN_IMPULSE = 1e-3  # [N s per kg] normal touchdown impulse per unit of robot mass
MIN_LIFTOFF_SPEED = 0.01  # [m/s] upward speed of the released foot after the impact


@dataclass(frozen=True)
class WalkingOrbit:
    """The parameters that rebuild a walking orbit: Bézier points and the orbit's L-."""

    alpha: np.ndarray  # 4 x (M + 1)
    theta_plus: float
    theta_minus: float
    L_minus: float  # [kg m^2/s] angular momentum about the stance foot before impact
    delta: float

    def to_dict(self) -> dict:
        return {
            "alpha": self.alpha.tolist(),
            "theta_plus": self.theta_plus,
            "theta_minus": self.theta_minus,
            "L_minus": self.L_minus,
            "delta": self.delta,
            "phase_variable": "theta = pitch + hip_0 + knee_0 / 2",
        }


class WalkingProblem(GaitProblem):
    """The walking NLP for one robot, Bézier degree and quadrature size; solve per speed."""

    orbit_type = WalkingOrbit
    sample = staticmethod(walking_gait)

    def __init__(
        self,
        robot: Robot,
        *,
        degree: int = 6,
        nodes: int = 30,
        functions: RobotFunctions | None = None,
    ) -> None:
        super().__init__(robot, degree=degree, nodes=nodes, functions=functions)
        self.swing_clearance = SWING_CLEARANCE
        self._build()

    def _build(self) -> None:
        robot, zd, Q = self.robot, self.zd, self.quadrature
        fn, M, N = self.functions, self.degree, Q.size
        m, g = robot.mass, robot.gravity_acceleration
        c_b = ca.DM(zd.c_b)
        R_b = ca.DM(zd.swap_joints())
        P = ca.DM(robot.swap_matrix)
        nlp = NLP()
        speed, c_P, mu = nlp.parameter("speed"), nlp.parameter("c_P"), nlp.parameter("mu")
        A = nlp.variable("alpha", 4, M - 1, *knee_bounds(robot, M - 1))
        th_m = nlp.variable("theta_minus", 1, 1, 0.02, 1.2)
        sigma = nlp.variable("slack", 4, N, 0.0, np.inf)

        alpha_M = A[:, -1]
        alpha_0 = R_b @ alpha_M
        th_p = th_m - ca.dot(c_b, alpha_M) + ca.dot(c_b, alpha_0)
        span = th_m - th_p
        # pre-impact state for a unit theta_dot (alpha_1 does not enter at s = 1)
        pre = zd.node(1.0, ca.horzcat(alpha_0, alpha_0, A), th_p, th_m, 1.0)
        q_m, v_m, k1_m, foot1_m = pre[0], pre[1], pre[5], pre[7]
        v_plus, impulse, foot0_vel = fn.impact(q_m, v_m)
        v_rel = P @ v_plus
        omega_b = v_rel[3:]
        omega_th = v_rel[2] + ca.dot(c_b, omega_b)  # theta_dot+ per unit theta_dot-
        alpha_1 = alpha_0 + span / M * omega_b / omega_th
        alpha = ca.horzcat(alpha_0, alpha_1, A)
        delta = fn.momentum(q_m, v_plus, foot1_m) * k1_m  # L+ / L-, L- = 1 / kappa1(theta-)

        integrals = stance_integrals(zd, Q, alpha, th_p, th_m)
        integral = integrals.integral
        L2_minus = 2 * integral / (1 - delta**2)  # the closed-form periodic orbit
        stance = stance_terms(
            nlp,
            zd,
            Q,
            integrals,
            delta**2 * L2_minus,
            sigma,
            alpha=alpha,
            th_p=th_p,
            th_m=th_m,
            c_P=c_P,
            mu=mu,
            clearance=self.swing_clearance,
            lift_off=False,
        )
        step_time = stance.duration
        step_length = foot1_m[0]
        nlp.constrain("orbit integral > 0", integral / (m * g))
        nlp.constrain("delta^2 < 1", 1 - delta**2, 1e-3)
        nlp.constrain("delta > 0", delta)
        nlp.constrain("theta_dot+ > 0", omega_th)
        nlp.constrain("touchdown impulse Lambda_z > 0", impulse[1] / m, MIN_IMPULSE)
        nlp.constrain("impulse friction", (mu * impulse[1] - impulse[0]) / m)
        nlp.constrain("impulse friction", (mu * impulse[1] + impulse[0]) / m)
        nlp.constrain("released foot lifts off", foot0_vel[1], MIN_LIFTOFF_SPEED)
        for leg in robot.legs:  # alpha_1 is computed, so its knee entries are constraints
            row = leg.knee_index - 3
            nlp.constrain("knee not hyperextended", leg.knee_sign * alpha_1[row])
        nlp.constrain("swing foot touches down at theta-", foot1_m[1], 0.0, 0.0)
        nlp.constrain("step length > 0", step_length, 0.05)
        nlp.constrain("average speed", step_length - speed * step_time, 0.0, 0.0)
        nlp.objective = stance.work / (m * g * step_length)
        mech = stance.mech_rate
        self.outputs = nlp.function(
            "walking_outputs",
            {
                "alpha": alpha,
                "theta_plus": th_p,
                "theta_minus": th_m,
                "L_minus": ca.sqrt(ca.fmax(L2_minus, 0)),
                "delta": delta,
                "step_time": step_time,
                "step_length": step_length,
                "energy_rate": stance.energy_rate,
                "cot": nlp.objective,
                "positive_work": span
                * ca.sum1(ca.fmax(mech, 0))
                @ ca.DM(Q.weights)
                / (m * g * step_length),
            },
        )
        nlp.build()
        self.nlp = nlp

    def _with_slack(self, alpha_free: np.ndarray, theta_minus: float, speed: float):
        """A full variable vector with slacks just above the integrand at that point."""
        values = {
            "alpha": alpha_free,
            "theta_minus": theta_minus,
            "slack": np.zeros((4, self.quadrature.size)),
        }
        rate = self.output_values(self.nlp.pack(values), speed)["energy_rate"]
        values["slack"] = np.maximum(np.nan_to_num(rate, nan=0.0), 0.0) + 1.0
        return self.nlp.pack(values)

    def guess(
        self,
        speed: float,
        *,
        step: float | None = None,
        pitch: float = 0.12,
        knee: float = 0.15,
        swing_knee: float = 0.9,
    ) -> np.ndarray:
        """A simple symmetric gait as the initial point: straight-ish legs, swing knee bent.

        ``step`` [m] (default from the speed and leg length), trunk ``pitch`` [rad], stance
        ``knee`` flexion [rad] and the extra ``swing_knee`` flexion at mid-swing [rad].
        """
        thigh, shank = self.robot.segment_lengths()[0]
        leg = thigh + shank
        if step is None:
            step = float(np.clip(0.22 + 0.16 * speed, 0.3, 0.8)) * leg / 0.954
        phi = np.arcsin(min(0.45 * step / leg, 0.9))
        s = np.linspace(0, 1, 60)
        stance_angle = -phi + 2 * phi * s
        swing_angle = phi - 2 * phi * s
        swing_knee = knee + swing_knee * np.sin(np.pi * s) ** 2
        curves = np.zeros((4, s.size))
        for leg_k, angle, knee_k in (
            (0, stance_angle, np.full_like(s, knee)),
            (1, swing_angle, swing_knee),
        ):
            lg = self.robot.legs[leg_k]
            curves[lg.hip_index - 3] = lg.hip_sign * (angle - pitch - knee_k / 2)
            curves[lg.knee_index - 3] = lg.knee_sign * knee_k
        alpha = fit_bezier(curves, s, self.degree)
        return self._with_slack(alpha[:, 2:], phi, speed)

    def guess_from(self, parameters: dict, speed: float) -> np.ndarray:
        """The variables of a previous walking solution (continuation in speed or c_P)."""
        alpha = np.asarray(parameters["alpha"], dtype=float)
        if alpha.shape != (4, self.degree + 1):  # another degree: refit the curves
            s = np.linspace(0, 1, 60)
            alpha = fit_bezier(bezier(alpha, s)[0], s, self.degree)
        return self._with_slack(alpha[:, 2:], float(parameters["theta_minus"]), speed)
