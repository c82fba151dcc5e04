"""The touchdown of the gait NLPs: the rigid impact of foot 1 as a kernel, the HZD invariance
conditions and the impulse's constraints.

Touchdown (Westervelt et al. 2007, Thm. 6.2 and section 6.3.1): a rigid inelastic impact of
foot 1, M (v+ - v-) = J_c' Lambda, J_c v+ = 0 (:class:`~planar_biped.model.functions.
RobotFunctions` ``impact``), then the legs are relabelled (q -> R q). The post-impact state
lies on the stance zero-dynamics manifold when alpha_0 is the relabelled pre-impact joint
configuration and alpha_1 = alpha_0 + (theta- - theta+) / M qb_dot+ / theta_dot+
(:func:`second_points`). Velocities in the free model's coordinates (m/s, rad/s), the
impulse in N s, angular momenta about the landing foot in kg m^2/s (y component).

Two kernels (:class:`~planar_biped.nlp.kernel_form.NodeKernel`) hold the impact, so its
9 x 9 system and its second derivatives stay out of the NLP's outer graph:
:func:`impact_kernel` (walking: the stance's end and the impact there, per unit
theta_dot-) and :func:`touchdown_kernel` (running and the transitions: the impact after a
flight, or between two steps).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from planar_biped.defaults import MIN_IMPULSE, MIN_MOMENTUM_PLUS
from planar_biped.gaits.stance import end_terms
from planar_biped.hzd.zero_dynamics import StanceZeroDynamics
from planar_biped.model.functions import RobotFunctions, named
from planar_biped.model.robot import Robot
from planar_biped.model.scales import Scales
from planar_biped.nlp.kernel_form import NodeKernel, split_terms
from planar_biped.nlp.program import NLP


@dataclass
class PostImpact:
    """The touchdown of foot 1 as NLP expressions (legs relabelled where said)."""

    v_plus: ca.SX  # (7,) velocity after the impact (old labels)
    impulse: ca.SX  # (2,) [N s] on foot 1
    released_foot_velocity: ca.SX  # (2,) [m/s] of foot 0 after the impact
    theta_dot: ca.SX  # theta_dot+ (relabelled): per unit theta_dot- for walking, [rad/s] running
    joint_rates: ca.SX  # (4,) qb_dot+ (relabelled), same unit as theta_dot


# the impact kernels' terms, in order: v+ (7), the impulse (2), the released foot's velocity
# (2), theta_dot+ and qb_dot+ (4) relabelled, and L+ about foot 1
IMPACT_TERMS = {"v_plus": 7, "impulse": 2, "released_foot_velocity": 2, "theta_dot": 1,
                "joint_rates": 4, "momentum": 1}  # fmt: skip


def _impact_terms(functions: RobotFunctions, zd: StanceZeroDynamics, q, v, foot1) -> list:
    """The :data:`IMPACT_TERMS` of the impact of foot 1 (at ``foot1``) at (q, v-)."""
    o = named(functions.impact, q, v)
    v_rel = ca.DM(functions.robot.swap_matrix) @ o["v_plus"]
    joint_rates = v_rel[3:]
    theta_dot = v_rel[2] + ca.dot(ca.DM(zd.c_b), joint_rates)
    momentum = functions.momentum(q, o["v_plus"], foot1)
    return [o["v_plus"], o["impulse"], o["foot0_velocity"], theta_dot, joint_rates, momentum]


def impact_kernel(functions: RobotFunctions, zd: StanceZeroDynamics) -> NodeKernel:
    """The stance's end with the impact of foot 1 there, for a unit theta_dot- (walking): an
    end kernel (:func:`~planar_biped.gaits.stance.end_kernel`) whose terms are END_TERMS, then
    :data:`IMPACT_TERMS` (``momentum``: L+ about foot 1)."""
    u_in, p = ca.SX.sym("u", 14), ca.SX.sym("p", 1)
    end = end_terms(zd, u_in)
    impact = _impact_terms(functions, zd, end["q"], end["v_dir"], end["swing_foot"])
    terms = ca.vertcat(*end.values(), *impact)
    return NodeKernel.of("stance_impact", u_in, p, ca.SX(0, 1), terms, [], [], [])


def touchdown_kernel(functions: RobotFunctions, zd: StanceZeroDynamics) -> NodeKernel:
    """The impact of foot 1 after a flight (running): u = (pitch [rad], q_b (4) [rad], v- (7)),
    terms :data:`IMPACT_TERMS`. Evaluated with the base at the origin: neither the impact nor
    the angular momentum about the landing foot depends on where the robot is."""
    u_in, p = ca.SX.sym("u", 12), ca.SX.sym("p", 1)
    q = ca.vertcat(0, 0, u_in[:5])
    foot1 = functions.kinematics(q)[1]
    terms = ca.vertcat(*_impact_terms(functions, zd, q, u_in[5:], foot1))
    return NodeKernel.of("touchdown", u_in, p, ca.SX(0, 1), terms, [], [], [])


def impact_of(terms: dict[str, ca.SX]) -> PostImpact:
    """The :class:`PostImpact` in the terms of an :func:`impact_kernel` or
    :func:`touchdown_kernel` call (by name)."""
    return PostImpact(terms["v_plus"], terms["impulse"], terms["released_foot_velocity"],
                      terms["theta_dot"], terms["joint_rates"])  # fmt: skip


def touchdown(
    nlp: NLP, kernel: NodeKernel, q, v, joints, units: Scales, prefix: str = ""
) -> tuple[dict[str, ca.SX], ca.SX]:
    """A call of :func:`touchdown_kernel` at (q, v-): its inputs that are not linear in the
    variables lifted (the pitch, v-; ``joints`` are q_b there, the last Bézier points). Returns
    the impact's terms (:data:`IMPACT_TERMS`) and the lifted pitch [rad]."""
    pitch = nlp.lift(f"{prefix}touchdown_pitch", q[2])
    u = ca.vertcat(
        pitch,
        joints,
        nlp.lift(f"{prefix}touchdown_base_velocity", v[:2], scale=units.speed),
        nlp.lift(f"{prefix}touchdown_rates", v[2:], scale=units.rate),
    )
    return split_terms(nlp.node(kernel, u, ca.DM([0.0])), IMPACT_TERMS), pitch


def second_points(alpha_0: ca.SX, span: ca.SX, degree: int, post: PostImpact) -> ca.SX:
    """alpha_1: the velocity part of the HZD invariance condition (the Bézier slope at s = 0)."""
    return alpha_0 + span / degree * post.joint_rates / post.theta_dot


def constrain_impulse(nlp: NLP, impulse: ca.SX, mu: ca.SX, robot: Robot, unit: float) -> None:
    """Lambda_z > 0 (per unit mass, at least MIN_IMPULSE) and the impulse in the friction cone.

    ``unit`` is the robot's unit of the impulse per mass (model.scales): its speed for a
    physical impulse [m/s], its length for walking's impulse per unit theta_dot- [m]; the
    rows and the bound are in it.
    """
    mass = robot.mass
    lowest = MIN_IMPULSE * unit
    nlp.constrain("touchdown impulse Lambda_z > 0", impulse[1] / mass, lowest, scale=unit)
    nlp.constrain("impulse friction", (mu * impulse[1] - impulse[0]) / mass, scale=unit)
    nlp.constrain("impulse friction", (mu * impulse[1] + impulse[0]) / mass, scale=unit)


def constrain_positive_momentum(nlp: NLP, robot: Robot, L_plus: ca.SX) -> None:
    """L+ > 0 [kg m^2/s] after a touchdown from flight (per unit mass, at least
    :data:`~planar_biped.defaults.MIN_MOMENTUM_PLUS` in the robot's unit of m^2/s)."""
    per_mass = Scales.of(robot).unit(2, 0, -1)  # [m^2/s]: L+ per unit mass
    nlp.constrain("L+ > 0", L_plus / robot.mass, MIN_MOMENTUM_PLUS * per_mass, scale=per_mass)
