"""What the walking and running NLPs share: the touchdown with the HZD invariance conditions,
solving at a speed, and sampling the result.

A subclass builds ``self.nlp`` (:class:`~planar_biped.nlp.program.NLP`) and ``self.outputs`` (a
function of the variables and parameters whose outputs include every field of its orbit
dataclass, ``cot`` and the slack integrands), and provides ``guess(speed)`` and the
``sample(problem, orbit, solution, ...)`` that turns an orbit into a gait.

Touchdown (Westervelt et al. 2007, Thm. 6.2 and section 6.3.1): a rigid impact of foot 1
(:class:`~planar_biped.model.functions.RobotFunctions` ``impact``), then the legs are
relabelled; the post-impact state lies on the stance zero-dynamics manifold when alpha_0 is
the relabelled pre-impact joint configuration and alpha_1 = alpha_0 + (theta- - theta+) / M
qb_dot+ / theta_dot+ (:func:`post_impact`).
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from planar_biped.defaults import MIN_IMPULSE
from planar_biped.errors import BadInput
from planar_biped.gait import Gait
from planar_biped.gaits.stance import (
    LIMIT_TOLERANCE,
    ImposedLimits,
    LimitRows,
    end_kernel,
    end_terms,
    stance_kernel,
)
from planar_biped.hzd.quadrature import gauss_legendre
from planar_biped.hzd.zero_dynamics import StanceZeroDynamics
from planar_biped.model.functions import RobotFunctions, named
from planar_biped.model.robot import Robot
from planar_biped.model.scales import Scales
from planar_biped.nlp.compiled import load_kernels
from planar_biped.nlp.kernel_form import NodeKernel, split_terms
from planar_biped.nlp.program import NLP, Solution

LIMIT_SLACK = 1e-9  # [rad], [effort]: a relaxed optimum within this of the URDF limits keeps them
EFFORT_RETRIES = 3  # re-solves with the nodes' effort bound tightened by the dense overshoot


@dataclass
class PostImpact:
    """The touchdown of foot 1 as NLP expressions (legs relabelled where said)."""

    v_plus: ca.SX  # (7,) velocity after the impact (old labels)
    impulse: ca.SX  # (2,) [N s] on foot 1
    released_foot_velocity: ca.SX  # (2,) [m/s] of foot 0 after the impact
    theta_dot: ca.SX  # theta_dot+ (relabelled): per unit theta_dot- for walking, [rad/s] running
    joint_rates: ca.SX  # (4,) qb_dot+ (relabelled), same unit as theta_dot


def post_impact(
    functions: RobotFunctions, zd: StanceZeroDynamics, q: ca.SX, v: ca.SX
) -> PostImpact:
    """The impact of foot 1 at (q, v-) and the relabelled post-impact rates."""
    o = named(functions.impact, q, v)
    v_rel = ca.DM(functions.robot.swap_matrix) @ o["v_plus"]
    joint_rates = v_rel[3:]
    theta_dot = v_rel[2] + ca.dot(ca.DM(zd.c_b), joint_rates)
    return PostImpact(o["v_plus"], o["impulse"], o["foot0_velocity"], theta_dot, joint_rates)


IMPACT_TERMS = {"v_plus": 7, "impulse": 2, "released_foot_velocity": 2, "theta_dot": 1,
                "joint_rates": 4, "momentum": 1}  # fmt: skip


def _impact_terms(functions: RobotFunctions, zd: StanceZeroDynamics, q, v, foot1) -> list:
    """The :data:`IMPACT_TERMS` of the impact of foot 1 (at ``foot1``) at (q, v-)."""
    post = post_impact(functions, zd, q, v)
    momentum = functions.momentum(q, post.v_plus, foot1)
    return [post.v_plus, post.impulse, post.released_foot_velocity, post.theta_dot,
            post.joint_rates, momentum]  # fmt: skip


def impact_kernel(functions: RobotFunctions, zd: StanceZeroDynamics) -> NodeKernel:
    """The stance's end with the impact of foot 1 there, for a unit theta_dot- (walking): an
    end kernel (:func:`~planar_biped.gaits.stance.end_kernel`) whose terms are END_TERMS, then
    :data:`IMPACT_TERMS` (:func:`post_impact`; ``momentum``: L+ about foot 1). Compiled with
    the other kernels, it keeps the impact's 9 x 9 system and its second derivatives out of
    the NLP's outer graph."""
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


def constrain_knees(
    nlp: NLP, robot: Robot, points: ca.SX, limits: ImposedLimits | LimitRows | None = None
) -> None:
    """Knees not hyperextended, and the URDF's position limits [rad] (into ``limits``; None:
    not imposed, only checked densely), at Bézier points that are expressions (alpha_0,
    alpha_1, the first flight points), not bounded variables."""
    for leg in robot.legs:
        flexion = points[leg.knee_index - 3] - robot.standing[leg.knee_index]
        nlp.constrain("knee not hyperextended", leg.knee_sign * flexion)
    for k, (lower, upper) in enumerate(robot.position_limits):
        if limits is not None and (np.isfinite(lower) or np.isfinite(upper)):
            name = f"position limit of {robot.joint_names[k]}"
            limits.constrain(name, points[k], max(lower, -1e20), min(upper, 1e20))


def constrain_relabelled(
    nlp: NLP, robot: Robot, points: ca.SX, limits: ImposedLimits | LimitRows
) -> None:
    """The limits at the relabelled points alpha_0 = R alpha_M, needed only when the two legs'
    URDF limits differ (otherwise R maps the bounds of alpha_M onto themselves)."""
    lower, upper = robot.position_limits.T
    swap = robot.swap_matrix[3:, 3:]
    flipped = np.sort(np.stack([swap @ np.nan_to_num(lower), swap @ np.nan_to_num(upper)]), 0)
    same = np.allclose(flipped, np.stack([np.nan_to_num(lower), np.nan_to_num(upper)]))
    if not same:
        constrain_knees(nlp, robot, points, limits)


NLP_FORMS = ("kernel", "condensed")


def nlp_form() -> str:
    """The gait NLPs' form: ``PLANAR_BIPED_NLP`` = kernel (default: per-node kernels, compiled,
    gaits.kernel_form) or condensed (the previous form: one SX graph differentiated whole)."""
    return check_form(os.environ.get("PLANAR_BIPED_NLP", "kernel").strip() or "kernel")


def check_form(form: str) -> str:
    """``form`` if it is one of :data:`NLP_FORMS`, else BadInput."""
    if form not in NLP_FORMS:
        raise BadInput(f"the NLP form must be one of {', '.join(NLP_FORMS)}, got {form!r}")
    return form


class GaitProblem:
    """Base of :class:`~planar_biped.walking.WalkingProblem` and the running one."""

    orbit_type: ClassVar[type]
    nlp: NLP  # the NLP with the URDF's limits set aside (LimitRows)
    limit_margin: Any  # CasADi (x, p) -> the smallest margin of those limits
    swing_clearance: float  # [m]

    def __init__(
        self,
        robot: Robot,
        *,
        degree: int,
        nodes: int,
        functions: RobotFunctions | None,
        form: str | None = None,
    ) -> None:
        """The stance-phase parts both gaits share: the zero dynamics and the quadrature."""
        self.robot = robot
        self.degree = degree
        self.functions = functions or RobotFunctions(robot)
        self.zd = StanceZeroDynamics(self.functions, degree)
        self.quadrature = gauss_legendre(nodes)
        self.units = Scales.of(robot)  # the NLP's rows and variables in the robot's units
        self.kernel_form = (check_form(form) if form else nlp_form()) == "kernel"
        self.kernel = stance_kernel(self.zd) if self.kernel_form else None
        self.end_kernel = end_kernel(self.zd) if self.kernel_form else None
        # [rad] theta of the standing pose: the stance leg's angle from the vertical is
        # theta - theta_standing (0 for a URDF standing at q = 0)
        stand = robot.standing
        self.theta_standing = float(stand[2] + self.zd.c_b @ stand[3:])

    def _build(self, limited: bool = False) -> NLP:
        raise NotImplementedError

    def new_nlp(self) -> NLP:
        """An empty NLP of this problem's form (kernel form: the kernels compiled)."""
        nlp = NLP()
        if self.kernel_form:
            nlp.kernel_loader = load_kernels
        return nlp

    def limited_nlp(self) -> NLP:
        """The NLP with the URDF's limits as constraints (built on first use)."""
        if getattr(self, "_limited", None) is None:
            self._limited = self._build(limited=True)
        return self._limited

    def guess(self, speed: float) -> np.ndarray:
        raise NotImplementedError

    def random_guess(self, speed: float, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def sample(self, orbit: Any, solution: Solution, **options: Any) -> Gait:
        raise NotImplementedError

    def discretization(self) -> dict[str, int]:
        """What a gait file records of the discretization (Bézier degree, quadrature nodes)."""
        return {
            "degree": self.degree,
            "nodes": self.quadrature.size,
            "clearance": self.swing_clearance,
        }

    def output_values(
        self, x: np.ndarray, speed: float, c_P: float = 0.0, mu: float = 0.8
    ) -> dict[str, Any]:
        """The named outputs at a variable vector (scalars as float, the rest as arrays)."""
        values = self.outputs(x, [speed, c_P, mu])
        out = {}
        for name, value in zip(self.outputs.name_out(), values, strict=True):
            array = np.asarray(value)
            out[name] = float(array.ravel()[0]) if array.size == 1 else array
        return out

    def solve(
        self,
        speed: float,
        *,
        c_P: float,
        mu: float = 0.8,
        guess: np.ndarray | None = None,
        multipliers: dict | None = None,
        effort_share: float | None = None,
        max_iterations: int | None = None,
        guessed: bool | None = None,
    ) -> tuple[Solution, Any]:
        """Run IPOPT at one speed [m/s]; returns the raw solution and its orbit parameters.

        The URDF's limits are set aside first and imposed when the relaxed optimum breaks one;
        ``effort_share`` imposes them at once, the nodes' effort bounds scaled by it.
        ``max_iterations`` bounds each IPOPT run (relaxed and limited; default 1000).
        ``guessed``: ``guess`` is a constructed start (default: when no ``guess`` is given,
        :meth:`guess` is); the limited NLP's solve from the relaxed optimum continues that
        start (:meth:`NLP.solve`).
        """
        guessed = guess is None if guessed is None else guessed
        x0 = self.guess(speed) if guess is None else guess
        run = {"max_iterations": max_iterations, "guessed": guessed}
        params = {"speed": speed, "c_P": c_P, "mu": mu}
        if effort_share is None:
            solution = self.nlp.solve(x0, params, multipliers, **run)
            margin = float(self.limit_margin(solution.x, [speed, c_P, mu]))
            # the relaxed optimum breaks a URDF limit (a failed relaxed solve has no optimum
            # to correct: it is the answer, not a start for 1000 more iterations)
            if solution.converged and not margin >= -LIMIT_SLACK:
                effort_share, x0 = 1.0, solution.x
        if effort_share is not None:
            params["effort_share"] = effort_share
            solution = self.limited_nlp().solve(x0, params, multipliers, **run)
        out = self.output_values(solution.x, speed, c_P, mu)
        fields = dataclasses.fields(self.orbit_type)
        return solution, self.orbit_type(**{f.name: out[f.name] for f in fields})

    def optimize(
        self,
        speed: float,
        *,
        c_P: float,
        mu: float = 0.8,
        guess: np.ndarray | None = None,
        multipliers: dict | None = None,
        urdf_given: str | None = None,
        max_iterations: int | None = None,
        guessed: bool | None = None,
    ) -> Gait:
        """Solve and sample: the gait with its metrics and honest ``converged`` flag.

        The effort limits hold at the quadrature nodes; when the dense samples of a converged
        solution find a torque beyond one between the nodes, the nodes' bound is tightened by
        that overshoot and the limited NLP solved again from the point (at most
        :data:`EFFORT_RETRIES` times).
        ``max_iterations`` bounds every IPOPT run of it (default 1000); ``guessed`` as for
        :meth:`solve`.
        """
        options = {"speed": speed, "c_P": c_P, "mu": mu, "urdf_given": urdf_given}
        limit = {"max_iterations": max_iterations}
        first = {"guess": guess, "multipliers": multipliers, "guessed": guessed}
        solution, orbit = self.solve(speed, c_P=c_P, mu=mu, **first, **limit)
        gait = self.sample(orbit, solution, **options)
        share = 1.0
        for _ in range(EFFORT_RETRIES):
            if not solution.converged:  # no optimum to correct (a random start unconverged
                break  # after its 250 iterations was given 250 more here)
            overshoot = self._effort_overshoot(gait)
            if overshoot <= 1.0 + LIMIT_TOLERANCE:
                break
            share /= overshoot * (1.0 + 1e-4)
            warm = {"lam_x": solution.lam_x, "lam_g": solution.lam_g}
            solution, orbit = self.solve(
                speed,
                c_P=c_P,
                mu=mu,
                guess=solution.x,
                multipliers=warm,
                effort_share=share,
                **limit,
            )
            gait = self.sample(orbit, solution, **options)
        return gait

    def _effort_overshoot(self, gait: Gait) -> float:
        """The largest dense torque over its effort limit, hips and knees (<= 1: within)."""
        efforts = self.robot.effort_limits
        hips = [leg.hip_index - 3 for leg in self.robot.legs]
        knees = [leg.knee_index - 3 for leg in self.robot.legs]
        return max(
            gait.metrics["u_max_hip"] / float(efforts[hips].min()),
            gait.metrics["u_max_knee"] / float(efforts[knees].min()),
        )
