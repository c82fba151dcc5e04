"""The stance phase, shared by walking and running: its NLP side and its sampling side.

NLP side (:func:`stance_integrals`, :func:`stance_terms`): quadrature of eq. (5), step time,
cost and constraints. Given the Bézier points, theta+ and theta- and the squared
angular momentum after touchdown L+^2, the zero dynamics give at the Gauss nodes

    L(theta_k)^2 = L+^2 + 2 (theta- - theta+) sum_j Q[k, j] (kappa2 / kappa1)_j,
    theta_dot_k = kappa1_k L_k,     t_stance = (theta- - theta+) sum_k w_k / theta_dot_k,

and the electric energy per unit theta, c_P u^2 / theta_dot + u . dq_b/dtheta, bounded
below by slack variables sigma (so max(., 0) of eq. 6 is exact at the optimum).

Sampling side (:func:`stance_in_time`, :func:`stance_samples`, :func:`stance_checks`): the zero
dynamics theta_dot = kappa1 L, L_dot = kappa2 (eq. 4) followed in time from the post-impact
state to theta- (quadrature in the phase on 2001 phases, :mod:`planar_biped.hzd.clock`), the
step sampled on the zero-dynamics manifold with the optimizer's own formulas, and the
constraints re-checked on the dense samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planar_biped.defaults import MIN_THETA_DOT
from planar_biped.errors import OptimizationFailed, RobotModelError
from planar_biped.hzd.bezier import bezier
from planar_biped.hzd.clock import PhaseClock, phase_clock
from planar_biped.hzd.quadrature import Quadrature
from planar_biped.hzd.zero_dynamics import StanceZeroDynamics
from planar_biped.model.functions import at_samples, named
from planar_biped.model.robot import Robot
from planar_biped.model.scales import Scales, characteristic_momentum
from planar_biped.nlp.compiled import compiled_function
from planar_biped.nlp.kernel_form import NodeKernel, split_terms
from planar_biped.nlp.program import NLP

FORCE_TOLERANCE = 1e-4  # [m g] dense check of the ground force and friction cone
HEIGHT_TOLERANCE = 1e-4  # [m] dense check: a foot below the ground


def clearance(s, height: float):
    """Lowest allowed swing-foot height [m] at phase s in [0, 1]: height 16 s^2 (1 - s)^2.

    ``height`` at mid-step, and zero value *and zero slope* at lift-off (s = 0) and touchdown
    (s = 1): the bound neither forces the released foot up at a finite speed nor makes the
    swing foot land descending (a bound like 4 s (1 - s) does both, and with them a lossy
    impact). Works on floats, arrays and CasADi expressions.
    """
    return height * 16 * s**2 * (1 - s) ** 2


LIMIT_TOLERANCE = 1e-6  # [rad], [effort]: dense check of the URDF's position and effort limits


def knee_bounds(robot: Robot, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of Bézier points (4 x columns) [rad]: the design box about the standing pose
    (``robot.standing``: hips within +-1.6, knees not hyperextended, sign * q in [0, 2.5])
    within the URDF's joint position limits.

    By the convex-hull property of Bézier curves, control points within the bounds keep the
    joint within them over the whole phase.

    Raises:
        RobotModelError: a joint's URDF limits leave no room in the design box.
    """
    lower = np.full(4, -1.6)
    upper = np.full(4, 1.6)
    for leg in robot.legs:
        row = leg.knee_index - 3
        if leg.knee_sign > 0:
            lower[row], upper[row] = 0.0, 2.5
        else:
            lower[row], upper[row] = -2.5, 0.0
    lower, upper = lower + robot.standing[3:], upper + robot.standing[3:]  # about standing
    lower = np.maximum(lower, robot.position_limits[:, 0])
    upper = np.minimum(upper, robot.position_limits[:, 1])
    for k in np.flatnonzero(lower > upper):
        raise RobotModelError(
            f"{robot.urdf_path.name}: the limits of joint {robot.joint_names[k]!r} "
            f"{robot.position_limits[k].tolist()} rad leave it no motion in the gait design "
            "range (hips within +-1.6 rad, knees flexed: sign * q in [0, 2.5] rad)"
        )
    return np.tile(lower[:, None], (1, columns)), np.tile(upper[:, None], (1, columns))


class LimitRows:
    """The URDF-limit constraints of a gait NLP kept aside instead of constrained.

    The gait NLPs are solved with the limits first set aside (the NLP of a robot whose limits
    never bind is then exactly the unlimited one) and again with them as constraints when the
    relaxed optimum breaks one (:meth:`GaitProblem.solve`): a relaxed optimum that keeps the
    limits is an optimum of the limited problem too. ``constrain`` has NLP's signature.
    """

    effort_share = 1.0  # the effort limits at full value

    def __init__(self) -> None:
        self._rows: list[ca.SX] = []

    def constrain(self, _name: str, expr: ca.SX, lower=0.0, upper=np.inf) -> None:
        """Record lower <= expr <= upper as the margins expr - lower and upper - expr."""
        expr = ca.vec(expr)
        if np.isfinite(lower):
            self._rows.append(expr - lower)
        if np.isfinite(upper):
            self._rows.append(upper - expr)

    def function(self, nlp: NLP) -> ca.Function:
        """(x, p) -> the smallest margin of every limit row (negative: a limit is broken)."""
        rows = ca.vertcat(*self._rows) if self._rows else ca.SX(1, 1) + np.inf
        return nlp.function("limit_margin", {"margin": ca.mmin(rows)})


class ImposedLimits:
    """The URDF-limit constraints imposed in ``nlp``; the effort limits at the quadrature
    nodes scaled by the parameter ``effort_share`` (<= 1: tightened so that the torque between
    the nodes stays within the limit too, :meth:`GaitProblem.optimize`)."""

    def __init__(self, nlp: NLP) -> None:
        self.nlp = nlp
        self.effort_share = nlp.parameter("effort_share")

    def constrain(self, name: str, expr: ca.SX, lower=0.0, upper=np.inf) -> None:
        self.nlp.constrain(name, expr, lower, upper)


def constrain_efforts(limits: ImposedLimits | LimitRows, robot: Robot, u: ca.SX) -> None:
    """|u_i| <= effort_share x effort limit of joint i (4,) [N m], for the joints the URDF
    limits."""
    for k in np.flatnonzero(np.isfinite(robot.effort_limits)):
        effort = float(robot.effort_limits[k]) * limits.effort_share
        limits.constrain(f"effort limit of {robot.joint_names[k]}", u[k] / effort, -1.0, 1.0)


def limit_checks(robot: Robot, q: np.ndarray, u: np.ndarray) -> list[str]:
    """The dense check of the URDF's joint position [rad] and effort [N m] limits on samples
    q (n, 7) and u (n, 4)."""
    reasons = []
    joints = q[:, 3:]
    for k, name in enumerate(robot.joint_names):
        lower, upper = robot.position_limits[k]
        beyond = max(lower - joints[:, k].min(), joints[:, k].max() - upper)
        if beyond > LIMIT_TOLERANCE:
            reasons.append(
                f"dense check: joint {name} beyond its position limit by {beyond:.3g} rad"
            )
        effort = robot.effort_limits[k]
        worst = float(np.abs(u[:, k]).max()) if len(u) else 0.0
        if worst > effort * (1 + LIMIT_TOLERANCE):
            reasons.append(
                f"dense check: joint {name} needs {worst:.4g} N m, beyond its effort limit "
                f"{effort:g} N m"
            )
    return reasons


@dataclass
class StanceIntegrals:
    """The configuration-only part of the stance zero dynamics at the Gauss nodes."""

    units: list[dict]  # the outputs of StanceZeroDynamics.unit at each node, by name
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
    units = [named(zd.unit, float(s), alpha, th_p, th_m) for s in Q.nodes]
    k1 = ca.vertcat(*[o["kappa1"] for o in units])
    ratio = ca.vertcat(*[o["kappa2"] for o in units]) / k1
    integral = span * ca.dot(ca.DM(Q.weights), ratio)
    return StanceIntegrals(units, k1, ratio, integral, span)


def _stance_ends(nlp, robot, ends, mu, lift_off, limits) -> None:
    """The ground force (lift-off: F = 0 at theta-) and effort constraints at both ends:
    ``ends`` = ((s, the unit outputs there, L^2 there), ...)."""
    weight = robot.mass * robot.gravity_acceleration
    for s, o, L2_end in ends:
        td2_end = o["kappa1"] ** 2 * ca.fmax(L2_end, 0)
        F = o["F_g"] + td2_end * o["F_v"]
        if limits is not None:
            constrain_efforts(limits, robot, o["u_g"] + td2_end * o["u_v"])
        if lift_off and s == 1.0:  # F_z = 0 closes the friction cone: F_x = 0 too
            nlp.constrain("lift-off: F = 0 at theta-", F / weight, 0.0, 0.0)
        else:
            nlp.constrain("ground force F_z >= 0", F[1] / weight)
            nlp.constrain("friction mu F_z - |F_x| >= 0", (mu * F[1] - F[0]) / weight)
            nlp.constrain("friction mu F_z - |F_x| >= 0", (mu * F[1] + F[0]) / weight)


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
    height: float,
    lift_off: bool,
    limits: ImposedLimits | LimitRows | None = None,
) -> StanceTerms:
    """Adds the stance constraints to ``nlp`` and returns time, cost and rates.

    Constraints: F_z >= 0 and |F_x| <= mu F_z at the nodes and both ends (with ``lift_off``,
    F = 0 at theta-: running), the swing foot above :func:`clearance` of ``height`` [m],
    the URDF's effort limits at the nodes and both ends (into ``limits``: the NLP or a
    :class:`LimitRows`; None: not imposed, only checked densely), theta_dot > 0,
    kappa1 > 0, sigma >= energy rate.
    """
    robot = zd.robot
    weight = robot.mass * robot.gravity_acceleration
    units_of = Scales.of(robot)  # every row in the robot's units (model.scales)
    span, k1, units = integrals.span, integrals.kappa1, integrals.units
    L2 = L2_plus + 2 * span * (ca.DM(Q.cumulative) @ integrals.ratio)
    th_dot = k1 * ca.sqrt(ca.fmax(L2, 1e-9 * units_of.momentum**2))

    def force_constraints(F: ca.SX) -> None:
        nlp.constrain("friction mu F_z - |F_x| >= 0", (mu * F[1] - F[0]) / weight)
        nlp.constrain("friction mu F_z - |F_x| >= 0", (mu * F[1] + F[0]) / weight)

    energy_rate, mech_rate = [], []
    for k, o in enumerate(units):
        u = o["u_g"] + th_dot[k] ** 2 * o["u_v"]
        F = o["F_g"] + th_dot[k] ** 2 * o["F_v"]
        mech = u * o["v_dir"][3:]  # [J/rad]: v_dir[3:] = d q_b / d theta
        energy_rate.append(c_P * u**2 / th_dot[k] + mech)
        mech_rate.append(mech)
        s = Q.nodes[k]
        nlp.constrain("ground force F_z >= 0", F[1] / weight)
        force_constraints(F)
        above = o["swing_foot"][1] - clearance(s, height)
        nlp.constrain("swing foot above ground", above, scale=units_of.length)
        if limits is not None:
            constrain_efforts(limits, robot, u)
    L2_minus = L2_plus + 2 * integrals.integral
    ends = [
        (s, named(zd.unit, s, alpha, th_p, th_m), L2) for s, L2 in ((0.0, L2_plus), (1.0, L2_minus))
    ]
    _stance_ends(nlp, robot, ends, mu, lift_off, limits)
    energy_rate = ca.horzcat(*energy_rate)
    nlp.constrain("slack >= electric power", sigma - energy_rate, scale=units_of.energy)
    min_rate = MIN_THETA_DOT * units_of.rate
    nlp.constrain("theta_dot > 0", th_dot**2 - min_rate**2, scale=units_of.rate**2)
    nlp.constrain("kappa1 > 0", 1 / k1, scale=units_of.inertia)
    duration = span * ca.dot(ca.DM(Q.weights), 1 / th_dot)
    work = span * ca.sum1(sigma) @ ca.DM(Q.weights)
    return StanceTerms(th_dot, duration, work, ca.horzcat(*mech_rate), energy_rate)


# ---- NLP side, kernel form (gaits.kernel_form) -----------------------------------------
KERNEL_ROWS = [
    "ground force F_z >= 0",
    "friction mu F_z - |F_x| >= 0",
    "friction mu F_z - |F_x| >= 0",
    "swing foot above ground",
    *["slack >= electric power"] * 4,
    "theta_dot > 0",
    "kappa1 > 0",
]
# the kernel's terms: kappa2/kappa1, 1/theta_dot, theta_dot, u (4), electric and mechanical
# energy per unit theta (4 + 4)
RATIO, INVERSE_RATE, RATE, TORQUE, ENERGY, MECH = 0, 1, 2, slice(3, 7), slice(7, 11), slice(11, 15)


def stance_kernel(zd: StanceZeroDynamics) -> NodeKernel:
    """The stance phase at one quadrature node as a kernel K(u, p) (gaits.kernel_form).

    u = (theta, span, qb (4), dqb/ds (4), d2qb/ds2 (4), L^2, sigma (4)) [rad, kg^2 m^4/s^2,
    J/rad], p = (c_P, mu, clearance there [m]). Rows, in the robot's units: F_z >= 0,
    |F_x| <= mu F_z, the swing foot above the clearance, sigma >= the electric energy rate
    (eq. 6), theta_dot > MIN_THETA_DOT, kappa1 > 0. Terms: see :data:`RATIO` ... :data:`MECH`.
    """
    robot = zd.robot
    weight = robot.mass * robot.gravity_acceleration
    units = Scales.of(robot)
    u_in, p = ca.SX.sym("u", 19), ca.SX.sym("p", 3)
    theta, span, qb, dh, ddh = u_in[0], u_in[1], u_in[2:6], u_in[6:10], u_in[10:14]
    L2, sigma = u_in[14], u_in[15:19]
    c_P, mu, lowest = p[0], p[1], p[2]
    o = named(zd.core, theta, span, qb, dh, ddh)
    th_dot = o["kappa1"] * ca.sqrt(ca.fmax(L2, 1e-9 * units.momentum**2))
    u = o["u_g"] + th_dot**2 * o["u_v"]
    F = o["F_g"] + th_dot**2 * o["F_v"]
    mech = u * o["v_dir"][3:]  # [J/rad]: v_dir[3:] = d q_b / d theta
    energy = c_P * u**2 / th_dot + mech
    min_rate = MIN_THETA_DOT * units.rate
    rows = ca.vertcat(
        F[1] / weight,
        (mu * F[1] - F[0]) / weight,
        (mu * F[1] + F[0]) / weight,
        (o["swing_foot"][1] - lowest) / units.length,
        (sigma - energy) / units.energy,
        (th_dot**2 - min_rate**2) / units.rate**2,
        (1 / o["kappa1"]) / units.inertia,
    )
    terms = ca.vertcat(o["kappa2"] / o["kappa1"], 1 / th_dot, th_dot, u, energy, mech)
    n = len(KERNEL_ROWS)
    return NodeKernel.of(
        "stance_node", u_in, p, rows, terms, KERNEL_ROWS, np.zeros(n), np.full(n, np.inf)
    )


END_TERMS = {"q": 7, "v_dir": 7, "u_g": 4, "u_v": 4, "F_g": 2, "F_v": 2, "kappa1": 1,
             "kappa2": 1, "swing_foot": 2}  # fmt: skip


def end_kernel(zd: StanceZeroDynamics) -> NodeKernel:
    """The stance zero dynamics at one point as a kernel without rows (the step's ends):
    u = (theta, span, qb, dqb/ds, d2qb/ds2) (14), terms: :data:`END_TERMS` of
    ``zd.core``."""
    u_in, p = ca.SX.sym("u", 14), ca.SX.sym("p", 1)
    terms = ca.vertcat(*end_terms(zd, u_in).values())
    return NodeKernel.of("stance_end", u_in, p, ca.SX(0, 1), terms, [], [], [])


def end_terms(zd: StanceZeroDynamics, u_in: ca.SX) -> dict[str, ca.SX]:
    """The :data:`END_TERMS` of an end kernel's input u (14)."""
    o = named(zd.core, u_in[0], u_in[1], u_in[2:6], u_in[6:10], u_in[10:14])
    return {name: o[name] for name in END_TERMS}


def stance_end(
    nlp: NLP,
    kernel: NodeKernel,
    alpha,
    th_p,
    th_m,
    s: float,
    layout: dict[str, int] = END_TERMS,
) -> dict[str, ca.SX]:
    """The terms at phase s of the stance (a call of :func:`end_kernel`, or of a kernel of the
    same input whose terms are ``layout``, e.g. with the impact there)."""
    span = th_m - th_p
    qb, dh, ddh = bezier(alpha, s)
    terms = nlp.node(kernel, ca.vertcat(th_p + s * span, span, qb, dh, ddh), ca.DM([0.0]))
    return split_terms(terms, layout)


@dataclass
class StanceNodes:
    """The stance nodes of the kernel form: per-node kernel terms and the lifted L^2."""

    terms: list[ca.SX]  # each node's term placeholders
    L2: ca.SX  # (N,) L^2 at the nodes [kg^2 m^4/s^2], variables
    L2_name: str  # their name in the NLP
    ratio: ca.SX  # (N,) kappa2 / kappa1
    integral: ca.SX  # int kappa2 / kappa1 dtheta over the stance (eq. 5)
    span: ca.SX


def stance_nodes(
    nlp: NLP,
    zd: StanceZeroDynamics,
    kernel: NodeKernel,
    Q: Quadrature,
    sigma: ca.SX,
    *,
    alpha: ca.SX,
    th_p: ca.SX,
    th_m: ca.SX,
    c_P: ca.SX,
    mu: ca.SX,
    height: float,
    prefix: str = "",
) -> StanceNodes:
    """One kernel call per quadrature node (``alpha``, ``th_p``, ``th_m`` linear in the
    variables: the second Bézier points lifted), with L^2 at the nodes as variables tied to
    the zero dynamics by :func:`stance_node_terms` (named ``prefix`` + L2_nodes: a prefix per
    stance where an NLP has several)."""
    N = Q.size
    name = f"{prefix}L2_nodes"
    L2 = nlp.variable(name, N, 1, scale=characteristic_momentum(zd.robot) ** 2)
    span = th_m - th_p
    terms = []
    for k, s in enumerate(Q.nodes):
        qb, dh, ddh = bezier(alpha, float(s))
        u = ca.vertcat(th_p + float(s) * span, span, qb, dh, ddh, L2[k], sigma[:, k])
        terms.append(nlp.node(kernel, u, ca.vertcat(c_P, mu, clearance(float(s), height))))
    ratio = ca.vertcat(*[t[RATIO] for t in terms])
    integral = span * ca.dot(ca.DM(Q.weights), ratio)
    return StanceNodes(terms, L2, name, ratio, integral, span)


def stance_node_terms(
    nlp: NLP,
    zd: StanceZeroDynamics,
    Q: Quadrature,
    nodes: StanceNodes,
    L2_plus: ca.SX,
    sigma: ca.SX,
    *,
    ends: list[tuple[float, dict]],
    mu: ca.SX,
    lift_off: bool,
    limits: ImposedLimits | LimitRows | None = None,
) -> StanceTerms:
    """:func:`stance_terms` of the kernel form: L^2 at the nodes tied to eq. (5), the ends'
    force and effort constraints (``ends``: (0, :func:`stance_end` there), (1, ...)), and the
    nodes' effort limits on the kernel's torques."""
    robot = zd.robot
    span = nodes.span
    target = L2_plus + 2 * span * (ca.DM(Q.cumulative) @ nodes.ratio)
    nlp.tie(nodes.L2_name, nodes.L2, target, scale=characteristic_momentum(robot) ** 2)
    if limits is not None:
        for t in nodes.terms:
            constrain_efforts(limits, robot, t[TORQUE])
    L2_ends = (L2_plus, L2_plus + 2 * nodes.integral)
    _stance_ends(nlp, robot, [(s, o, L2) for (s, o), L2 in zip(ends, L2_ends, strict=True)],
                 mu, lift_off, limits)  # fmt: skip
    duration = span * ca.dot(ca.DM(Q.weights), ca.vertcat(*[t[INVERSE_RATE] for t in nodes.terms]))
    work = span * ca.sum1(sigma) @ ca.DM(Q.weights)
    return StanceTerms(
        ca.vertcat(*[t[RATE] for t in nodes.terms]),
        duration,
        work,
        ca.horzcat(*[t[MECH] for t in nodes.terms]),
        ca.horzcat(*[t[ENERGY] for t in nodes.terms]),
    )


# ---- sampling side ----------------------------------------------------------------
MAX_STANCE_TIMES = 50.0  # [in units of sqrt(leg / g)] longest stance the clock follows
CLOCK_PHASES = 2001  # phases of the stance clock's quadrature (2 M + 1)


def stance_in_time(
    zd: StanceZeroDynamics, alpha, th_p: float, th_m: float, L_plus: float
) -> tuple[float | None, PhaseClock]:
    """The stance from (theta+, L+ [kg m^2/s]) to theta- in time, by quadrature in the phase
    (:func:`~planar_biped.hzd.clock.phase_clock`, eq. 5 and t = int d theta / theta_dot).

    Returns (duration [s] or None, clock): None when theta_dot vanishes first (L reaches 0:
    the robot falls back) or the stance outlasts :data:`MAX_STANCE_TIMES` sqrt(leg / g).
    The work is fixed (:data:`CLOCK_PHASES` evaluations of kappa1, kappa2) whatever the orbit.

    Raises:
        OptimizationFailed: nothing to sample (the dynamics never leave theta+).
    """
    span = th_m - th_p
    robot = zd.robot
    leg = sum(robot.segment_lengths()[0])
    t_limit = MAX_STANCE_TIMES * float(np.sqrt(leg / robot.gravity_acceleration))
    s = np.linspace(0.0, 1.0, CLOCK_PHASES)
    n = len(s)
    kappas = at_samples(compiled_function(zd.kappas), n, s[None, :], alpha, th_p, th_m)
    k1, k2 = kappas["kappa1"].ravel(), kappas["kappa2"].ravel()
    nothing = (
        "the stance zero dynamics of the solver's last point do not move from theta+ "
        "(theta_dot vanishes at once): no gait to sample"
    )
    if not (np.isfinite(k1[0]) and np.isfinite(L_plus) and span != 0) or k1[0] * L_plus <= 0:
        raise OptimizationFailed(nothing)
    clock = phase_clock(k1, k2, span, L_plus, t_limit)
    if len(clock.t) < 2:
        raise OptimizationFailed(nothing)
    return (clock.end if clock.reached else None), clock


def stance_samples(
    zd: StanceZeroDynamics, alpha, th_p: float, th_m: float, clock: PhaseClock, times
) -> dict[str, np.ndarray]:
    """q, v, a, u, F, swing foot on the stance manifold at the given times [s]."""
    s, L = clock.at(times)
    s = np.clip(s, 0.0, 1.0)
    if clock.reached and np.isclose(times[-1], clock.end):
        s[-1] = 1.0
    n = len(times)
    o = at_samples(compiled_function(zd.unit), n, s[None, :], alpha, th_p, th_m)
    th_dot = o["kappa1"].ravel() * L
    td2 = th_dot**2
    return {
        "s": s,
        "q": o["q"].T,
        "v": (o["v_dir"] * th_dot).T,
        "a": (o["a_g"] + o["a_v"] * td2).T,
        "u": (o["u_g"] + o["u_v"] * td2).T,
        "F": (o["F_g"] + o["F_v"] * td2).T,
        "swing": o["swing_foot"].T,
    }


def stance_checks(dense: dict, robot: Robot, mu: float, lift_off: bool) -> list[str]:
    """The dense check of a sampled stance: ground force, friction cone, swing foot height,
    the URDF's joint position and effort limits."""
    reasons = limit_checks(robot, dense["q"], dense["u"])
    weight = robot.mass * robot.gravity_acceleration
    F = dense["F"] / weight
    if -F[:, 1].min() > FORCE_TOLERANCE:
        reasons.append(f"dense check: ground force F_z < 0 by {-F[:, 1].min():.3g} m g")
    cone = mu * F[:, 1] - np.abs(F[:, 0])
    if lift_off:  # the cone closes at lift-off (F = 0): judge it relative to the load
        cone = cone[:-1]
    if -cone.min() > FORCE_TOLERANCE:
        reasons.append(f"dense check: friction cone by {-cone.min():.3g} m g")
    interior = (dense["s"] > 1e-3) & (dense["s"] < 1 - 1e-3)
    if not interior.any():  # a degenerate orbit: check every sample
        interior[:] = True
    if -(dense["swing"][interior, 1]).min() > HEIGHT_TOLERANCE:
        reasons.append("dense check: swing foot below the ground in stance")
    return reasons
