"""The stance phase inside a gait NLP: quadrature of eq. (5), step time, cost, constraints.

Shared by walking and running. Given the Bézier points, theta+ and theta- and the squared
angular momentum after touchdown L+^2, the zero dynamics give at the Gauss nodes

    L(theta_k)^2 = L+^2 + 2 (theta- - theta+) sum_j Q[k, j] (kappa2 / kappa1)_j,
    theta_dot_k = kappa1_k L_k,     t_stance = (theta- - theta+) sum_k w_k / theta_dot_k,

and the electric energy per unit theta, c_P u^2 / theta_dot + u . dq_b/dtheta, bounded
below by slack variables sigma (so max(., 0) of eq. 6 is exact at the optimum).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planar_biped.nlp import NLP
from planar_biped.quadrature import Quadrature
from planar_biped.robot import Robot
from planar_biped.zero_dynamics import StanceZeroDynamics

MIN_THETA_DOT = 0.2  # [rad/s] lower bound of theta_dot along the step (monotonic phase)


def knee_bounds(robot: Robot, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of Bézier points (4 x columns): knees not hyperextended (sign * q >= 0).

    By the convex-hull property of Bézier curves, non-negative knee control points keep
    the knee flexed over the whole phase.
    """
    lower = np.full((4, columns), -1.6)
    upper = np.full((4, columns), 1.6)
    for leg in robot.legs:
        row = leg.knee_index - 3
        if leg.knee_sign > 0:
            lower[row], upper[row] = 0.0, 2.5
        else:
            lower[row], upper[row] = -2.5, 0.0
    return lower, upper


@dataclass
class StanceIntegrals:
    """The configuration-only part of the stance zero dynamics at the Gauss nodes."""

    units: list
    kappa1: ca.SX
    ratio: ca.SX  # kappa2 / kappa1 at the nodes
    integral: ca.SX  # int kappa2 / kappa1 dtheta over the stance (eq. 5, corrected)
    span: ca.SX


@dataclass
class StanceTerms:
    theta_dot: ca.SX  # (N,) at the nodes
    duration: ca.SX  # [s]
    work: ca.SX  # [J] electric energy (through the slacks)
    mech_rate: ca.SX  # 4 x N, mechanical power / theta_dot [J/rad]
    energy_rate: ca.SX  # 4 x N, electric power / theta_dot [J/rad]


def stance_integrals(
    zd: StanceZeroDynamics, Q: Quadrature, alpha: ca.SX, th_p: ca.SX, th_m: ca.SX
) -> StanceIntegrals:
    span = th_m - th_p
    units = [zd.unit(float(s), alpha, th_p, th_m) for s in Q.nodes]
    k1 = ca.vertcat(*[o[8] for o in units])
    ratio = ca.vertcat(*[o[9] for o in units]) / k1
    integral = span * ca.dot(ca.DM(Q.weights), ratio)
    return StanceIntegrals(units, k1, ratio, integral, span)


def stance_terms(
    nlp: NLP,
    zd: StanceZeroDynamics,
    Q: Quadrature,
    integrals: StanceIntegrals,
    L2_plus: ca.SX,
    sigma: ca.SX,
    *,
    alpha: ca.SX,
    th_p: ca.SX,
    th_m: ca.SX,
    c_P: ca.SX,
    mu: ca.SX,
    clearance: float,
    lift_off: bool,
) -> StanceTerms:
    """Adds the stance constraints to ``nlp`` and returns time, cost and rates.

    Constraints: F_z >= 0 and |F_x| <= mu F_z at the nodes and both ends (with ``lift_off``,
    F = 0 at theta-: running), the swing foot above a clearance profile
    ``clearance * 4 s (1 - s)`` [m], theta_dot > 0, kappa1 > 0, sigma >= energy rate.
    """
    robot = zd.robot
    weight = robot.mass * robot.gravity_acceleration
    span, k1, units = integrals.span, integrals.kappa1, integrals.units
    L2 = L2_plus + 2 * span * (ca.DM(Q.cumulative) @ integrals.ratio)
    th_dot = k1 * ca.sqrt(ca.fmax(L2, 1e-9))

    def force_constraints(F: ca.SX) -> None:
        nlp.constrain("friction mu F_z - |F_x| >= 0", (mu * F[1] - F[0]) / weight)
        nlp.constrain("friction mu F_z - |F_x| >= 0", (mu * F[1] + F[0]) / weight)

    energy_rate, mech_rate = [], []
    for k, o in enumerate(units):
        _, v_dir, _, _, u_g, u_v, F_g, F_v, _, _, foot1 = o
        u = u_g + th_dot[k] ** 2 * u_v
        F = F_g + th_dot[k] ** 2 * F_v
        mech = u * v_dir[3:]  # [J/rad]: v_dir[3:] = d q_b / d theta
        energy_rate.append(c_P * u**2 / th_dot[k] + mech)
        mech_rate.append(mech)
        s = Q.nodes[k]
        nlp.constrain("ground force F_z >= 0", F[1] / weight)
        force_constraints(F)
        nlp.constrain("swing foot above ground", foot1[1] - clearance * 4 * s * (1 - s))
    L2_minus = L2_plus + 2 * integrals.integral
    for s, L2_end in ((0.0, L2_plus), (1.0, L2_minus)):  # the step's ends
        o = zd.unit(s, alpha, th_p, th_m)
        F = o[6] + o[8] ** 2 * ca.fmax(L2_end, 0) * o[7]
        if lift_off and s == 1.0:  # F_z = 0 closes the friction cone: F_x = 0 too
            nlp.constrain("lift-off: F = 0 at theta-", F / weight, 0.0, 0.0)
        else:
            nlp.constrain("ground force F_z >= 0", F[1] / weight)
            force_constraints(F)
    energy_rate = ca.horzcat(*energy_rate)
    nlp.constrain("slack >= electric power", sigma - energy_rate)
    nlp.constrain("theta_dot > 0", th_dot**2 - MIN_THETA_DOT**2)
    nlp.constrain("kappa1 > 0", 1 / k1)
    duration = span * ca.dot(ca.DM(Q.weights), 1 / th_dot)
    work = span * ca.sum1(sigma) @ ca.DM(Q.weights)
    return StanceTerms(th_dot, duration, work, ca.horzcat(*mech_rate), energy_rate)
