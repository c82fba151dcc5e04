"""The stance phase, shared by walking and running: its NLP rows and its sampling.

Stance: leg 0's foot pinned at the origin, the joints on the Bézier virtual constraints
qb = h_d(s), s = (theta - theta+) / (theta- - theta+) (theta = pitch + c_b . qb [rad], the
phase variable), L the angular momentum about the stance foot [kg m^2/s].

NLP rows (:func:`stance_nodes`, :func:`stance_terms`): each Gauss node is one call of the
compiled :func:`stance_kernel`, with L^2 at the nodes lifted to variables tied to eq. (5)
(corrected, DESIGN.md):

    L(theta_k)^2 = L+^2 + 2 (theta- - theta+) sum_j Q[k, j] (kappa2 / kappa1)_j,
    theta_dot_k = kappa1_k L_k,     t_stance = (theta- - theta+) sum_k w_k / theta_dot_k,

and the electric energy per unit theta (eq. 6), c_P u^2 / theta_dot + u . dq_b/dtheta
[J/rad], bounded below by slack variables sigma (so max(., 0) of eq. 6 is exact at the
optimum). The ends (s = 0, 1) are calls of :func:`end_kernel`.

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
from planar_biped.errors import OptimizationFailed
from planar_biped.gaits.limits import (
    Limits,
    constrain_efforts,
    constrain_torque_rates,
    limit_checks,
)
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


@dataclass
class StanceTerms:
    """What the rest of a gait NLP needs from a stance phase."""

    theta_dot: ca.SX  # (N,) at the nodes
    duration: ca.SX  # [s]
    work: ca.SX  # [J] electric energy (through the slacks)
    mech_rate: ca.SX  # 4 x N, mechanical power / theta_dot [J/rad]
    energy_rate: ca.SX  # 4 x N, electric power / theta_dot [J/rad]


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


# ---- NLP side: the kernels (nlp.kernel_form) ------------------------------------------
KERNEL_ROWS = [
    "ground force F_z >= 0",
    "friction mu F_z - |F_x| >= 0",
    "friction mu F_z - |F_x| >= 0",
    "swing foot above ground",
    *["slack >= electric power"] * 4,
    "theta_dot > 0",
    "kappa1 > 0",
]
BRAKING_ROWS = ["slack >= braking_cost x braking power"] * 4
# the kernel's terms: kappa2/kappa1, 1/theta_dot, theta_dot, u (4), electric and mechanical
# energy per unit theta (4 + 4)
RATIO, INVERSE_RATE, RATE, TORQUE, ENERGY, MECH = 0, 1, 2, slice(3, 7), slice(7, 11), slice(11, 15)


def stance_kernel(zd: StanceZeroDynamics, braking: float = 0.0) -> NodeKernel:
    """The stance phase at one quadrature node as a kernel K(u, p) (nlp.kernel_form).

    u = (theta, span, qb (4), dqb/ds (4), d2qb/ds2 (4), L^2, sigma (4)) [rad, kg^2 m^4/s^2,
    J/rad], p = (c_P, mu, clearance there [m]). Rows, in the robot's units: F_z >= 0,
    |F_x| <= mu F_z, the swing foot above the clearance, sigma >= the electric energy rate
    (eq. 6), theta_dot > MIN_THETA_DOT, kappa1 > 0; with a ``braking`` cost k > 0 also
    sigma >= -k x the electric energy rate (:data:`BRAKING_ROWS`), so that sigma is
    max(P, 0) + k max(-P, 0) per unit theta at the optimum, exactly (an epigraph of two
    rows). Terms: see :data:`RATIO` ... :data:`MECH`.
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
    names = list(KERNEL_ROWS)
    if braking > 0:
        rows = ca.vertcat(rows, (sigma + braking * energy) / units.energy)
        names += BRAKING_ROWS
    terms = ca.vertcat(o["kappa2"] / o["kappa1"], 1 / th_dot, th_dot, u, energy, mech)
    n = len(names)
    return NodeKernel.of(
        "stance_node", u_in, p, rows, terms, names, np.zeros(n), np.full(n, np.inf)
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
    """The stance's quadrature nodes: per-node kernel terms and the lifted L^2."""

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
    the zero dynamics by :func:`stance_terms` (named ``prefix`` + L2_nodes: a prefix per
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


def stance_terms(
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
    limits: Limits | None = None,
    max_torque_rate: float | None = None,
) -> StanceTerms:
    """The stance's rows besides the nodes' own: L^2 at the nodes tied to eq. (5) (L+^2
    ``L2_plus`` [kg^2 m^4/s^2]), the ends' ground force and effort constraints (``ends``:
    (0, :func:`stance_end` there), (1, ...); with ``lift_off``, F = 0 at theta-: running),
    and the nodes' effort limits on the kernel's torques (into ``limits``: the NLP or a
    :class:`~planar_biped.gaits.limits.LimitRows`; None: not imposed, only checked densely),
    with ``max_torque_rate`` [N m/s] also the torque rate between neighbouring nodes and
    ends (:func:`~planar_biped.gaits.limits.constrain_torque_rates`).
    Returns the stance's time [s], work [J] and rates."""
    robot = zd.robot
    span = nodes.span
    target = L2_plus + 2 * span * (ca.DM(Q.cumulative) @ nodes.ratio)
    nlp.tie(nodes.L2_name, nodes.L2, target, scale=characteristic_momentum(robot) ** 2)
    if limits is not None:
        for t in nodes.terms:
            constrain_efforts(limits, robot, t[TORQUE])
    L2_ends = (L2_plus, L2_plus + 2 * nodes.integral)
    if limits is not None and max_torque_rate is not None:
        _stance_rates(limits, Q, nodes, ends, L2_ends, max_torque_rate)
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


def _stance_rates(limits: Limits, Q: Quadrature, nodes: StanceNodes, ends, L2_ends, rate) -> None:
    """|du/dt| <= ``rate`` [N m/s] between neighbouring points of the stance: its ends (s = 0,
    1) and the quadrature nodes, the time between two points by the trapezoid rule of
    dt = span / theta_dot ds."""
    s = [0.0, *(float(x) for x in Q.nodes), 1.0]
    (_, start), (_, end) = ends
    torques, inverse = [], []
    for o, L2 in ((start, L2_ends[0]), (end, L2_ends[1])):
        th_dot = o["kappa1"] * ca.sqrt(ca.fmax(L2, 0))
        torques.append(o["u_g"] + th_dot**2 * o["u_v"])
        inverse.append(1 / th_dot)
    torques[1:1] = [t[TORQUE] for t in nodes.terms]
    inverse[1:1] = [t[INVERSE_RATE] for t in nodes.terms]
    steps = [nodes.span * (s[k + 1] - s[k]) * (inverse[k] + inverse[k + 1]) / 2
             for k in range(len(s) - 1)]  # fmt: skip
    constrain_torque_rates(limits, torques, steps, rate)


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
