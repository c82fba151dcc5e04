"""The collocation points as per-point kernels (:mod:`planar_biped.nlp.kernel_form`).

Every kernel is built from :class:`~planar_biped.model.functions.RobotFunctions` (the CasADi
mirror of the URDF's Pinocchio model): there is no second copy of the model here.

- **Stance point** (:func:`stance_point_kernel`): the stance foot (leg 0) pinned at the world
  origin, minimal coordinates q_s = (pitch, q_b) (5) [rad]; the base follows from the foot,
  (x, z) = -r(q_s) with r the foot's position relative to the base, so the foot is *exactly*
  on the ground and at rest for any q_s, v_s. Input u = (q_s, v_s, a_s (5) [rad/s^2],
  torques u (4) [N m], ground force F = (F_x, F_z) [N]); rows: the 7-DOF equations of motion
  M(q) a + h(q, v) - S u - J_0^T F = 0 (DESIGN.md, stance) with a = (-J_r a_s - Jdot_r v_s,
  a_s); terms :data:`STANCE_TERMS`.
- **Flight point** (:func:`flight_point_kernel`): the free 7-DOF model, u = (q, v, a, u) and
  rows M a + h - S u = 0; terms :data:`FLIGHT_TERMS`.
- **Impacts** (:func:`walking_impact_kernel`, :func:`touchdown_kernel`): the rigid impact of
  foot 1 (Westervelt et al. 2007, section 3.4.2; ``RobotFunctions.impact``), terms
  :data:`IMPACT_TERMS`.

Rows are divided by the robot's weight m g [N] (base rows) or m g l [N m] (the pitch and the
joints), in the robot's units (:class:`~planar_biped.model.scales.Scales`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planar_biped.model.dynamics import ACTUATION
from planar_biped.model.functions import RobotFunctions, named
from planar_biped.nlp.kernel_form import NodeKernel

STANCE_TERMS = {"base": 2, "base_velocity": 2, "foot1": 2}  # [m], [m/s], [m] world x-z
FLIGHT_TERMS = {"foot0": 2, "foot1": 2}  # [m] world x-z
IMPACT_TERMS = {"v_plus": 7, "impulse": 2, "released_foot_velocity": 2, "foot1": 2,
                "L_minus": 1, "L_plus": 1}  # fmt: skip


def stance_state(functions: RobotFunctions, q_s: ca.SX, v_s: ca.SX) -> tuple[ca.SX, ...]:
    """(q, v, J_r, Jdot_r v_s) of the 7-DOF model with foot 0 pinned at the origin, from the
    minimal coordinates q_s (5) [rad] and rates v_s (5) [rad/s]."""
    r = functions.kinematics(ca.vertcat(0, 0, q_s))[0]  # foot 0 from the base [m]
    J_r = ca.jacobian(r, q_s)
    drift = ca.jtimes(J_r @ v_s, q_s, v_s)
    q = ca.vertcat(-r, q_s)
    v = ca.vertcat(-J_r @ v_s, v_s)
    return q, v, J_r, drift


def _eom_rows(functions: RobotFunctions, q, v, a, u, force=None) -> ca.SX:
    """M a + h - S u (- J_0^T F) (7,), base rows per m g, the others per m g l."""
    robot = functions.robot
    o = named(functions.dynamics, q, v)
    residual = o["M"] @ a + o["h"] - ca.DM(ACTUATION) @ u
    if force is not None:
        residual = residual - o["J0"].T @ force
    weight = robot.mass * robot.gravity_acceleration
    leg = sum(robot.segment_lengths()[0])
    scale = ca.DM([weight, weight] + [weight * leg] * 5)
    return residual / scale


def stance_point_kernel(functions: RobotFunctions) -> NodeKernel:
    """The stance equations of motion at one collocation point (module docstring)."""
    u_in, p = ca.SX.sym("u", 21), ca.SX.sym("p", 1)
    q_s, v_s, a_s, u, force = u_in[:5], u_in[5:10], u_in[10:15], u_in[15:19], u_in[19:21]
    q, v, J_r, drift = stance_state(functions, q_s, v_s)
    a = ca.vertcat(-J_r @ a_s - drift, a_s)
    rows = _eom_rows(functions, q, v, a, u, force)
    foot1 = functions.kinematics(q)[1]
    terms = ca.vertcat(q[:2], v[:2], foot1)
    names = ["stance equations of motion"] * 7
    return NodeKernel.of("colloc_stance", u_in, p, rows, terms, names, np.zeros(7), np.zeros(7))


def flight_point_kernel(functions: RobotFunctions) -> NodeKernel:
    """The flight equations of motion at one collocation point (module docstring)."""
    u_in, p = ca.SX.sym("u", 25), ca.SX.sym("p", 1)
    q, v, a, u = u_in[:7], u_in[7:14], u_in[14:21], u_in[21:25]
    rows = _eom_rows(functions, q, v, a, u)
    feet = functions.kinematics(q)
    terms = ca.vertcat(feet[0], feet[1])
    names = ["flight equations of motion"] * 7
    return NodeKernel.of("colloc_flight", u_in, p, rows, terms, names, np.zeros(7), np.zeros(7))


def _impact_terms(functions: RobotFunctions, q: ca.SX, v: ca.SX) -> ca.SX:
    """:data:`IMPACT_TERMS` of foot 1 touching down at (q, v-) (legs not relabelled)."""
    o = named(functions.impact, q, v)
    feet = functions.kinematics(q)
    L_minus = functions.momentum(q, v, feet[0])
    L_plus = functions.momentum(q, o["v_plus"], feet[1])
    return ca.vertcat(o["v_plus"], o["impulse"], o["foot0_velocity"], feet[1], L_minus, L_plus)


def walking_impact_kernel(functions: RobotFunctions) -> NodeKernel:
    """The walking impact at the stance's last point: u = (q_s, v_s-) (10); ``L_minus`` about
    the stance foot, ``L_plus`` about the touching foot [kg m^2/s]."""
    u_in, p = ca.SX.sym("u", 10), ca.SX.sym("p", 1)
    q, v, _, _ = stance_state(functions, u_in[:5], u_in[5:])
    terms = _impact_terms(functions, q, v)
    return NodeKernel.of("colloc_walk_impact", u_in, p, ca.SX(0, 1), terms, [], [], [])


def touchdown_kernel(functions: RobotFunctions) -> NodeKernel:
    """The running touchdown at the flight's last point: u = (q, v-) (14)."""
    u_in, p = ca.SX.sym("u", 14), ca.SX.sym("p", 1)
    terms = _impact_terms(functions, u_in[:7], u_in[7:])
    return NodeKernel.of("colloc_touchdown", u_in, p, ca.SX(0, 1), terms, [], [], [])
