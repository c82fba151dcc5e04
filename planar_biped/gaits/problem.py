"""What the walking and running NLPs share: the stance's zero dynamics and kernels, solving
at a speed with the URDF's limits set aside then imposed, and the effort retries.

A subclass builds ``self.nlp`` (:class:`~planar_biped.nlp.program.NLP`) and ``self.outputs`` (a
function of the variables and parameters whose outputs include every field of its orbit
dataclass, ``cot`` and the slack integrands), and provides ``guess(speed)`` and the
``sample(orbit, solution, ...)`` that turns an orbit into a gait. The rows of each phase are
written once, as calls of its kernels: the stance (:mod:`~planar_biped.gaits.stance`), the
flight (:mod:`~planar_biped.gaits.flight`) and the touchdown
(:mod:`~planar_biped.gaits.touchdown`).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from planar_biped.defaults import DEFAULT_MU, MIN_DEGREE
from planar_biped.gait import Gait
from planar_biped.gaits.limits import (
    LIMIT_TOLERANCE,
    ImposedLimits,
    LimitRows,
    Limits,
    rate_checks,
)
from planar_biped.gaits.stance import end_kernel, stance_kernel
from planar_biped.hzd.bezier import bezier, fit_bezier
from planar_biped.hzd.quadrature import gauss_legendre
from planar_biped.hzd.zero_dynamics import StanceZeroDynamics
from planar_biped.model.functions import RobotFunctions
from planar_biped.model.robot import Robot
from planar_biped.model.scales import Scales
from planar_biped.nlp.compiled import load_kernels
from planar_biped.nlp.program import NLP, Solution, named_values

LIMIT_SLACK = 1e-9  # [rad], [effort]: a relaxed optimum within this of the URDF limits keeps them
EFFORT_RETRIES = 3  # re-solves with the nodes' effort bound tightened by the dense overshoot


FIT_SAMPLES = 60  # phases at which a stance's curves are sampled to fit Bézier points
FLIGHT_FIT_SAMPLES = 30  # the same for a flight's


def refit(alpha, degree: int, samples: int = FIT_SAMPLES) -> np.ndarray:
    """Bézier points ``alpha`` (4 x (M + 1)) [rad] as points of ``degree``: themselves when
    M is the degree, else the least-squares fit of their curve at ``samples`` phases."""
    alpha = np.asarray(alpha, dtype=float)
    if alpha.shape == (4, degree + 1):
        return alpha
    s = np.linspace(0, 1, samples)
    return fit_bezier(bezier(alpha, s)[0], s, degree)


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
        max_torque_rate: float | None = None,
        braking_cost: float = 0.0,
    ) -> None:
        """The stance-phase parts both gaits share: the zero dynamics, the quadrature and the
        stance kernels; ``max_torque_rate`` [N m/s] and ``braking_cost`` as in
        :class:`~planar_biped.defaults.ProblemSettings`."""
        if degree < MIN_DEGREE:
            raise ValueError(f"stance Bézier degree must be at least {MIN_DEGREE}, got {degree}")
        self.robot = robot
        self.degree = degree
        self.functions = functions or RobotFunctions(robot)
        self.zd = StanceZeroDynamics(self.functions, degree)
        self.quadrature = gauss_legendre(nodes)
        self.units = Scales.of(robot)  # the NLP's rows and variables in the robot's units
        self.max_torque_rate = max_torque_rate
        self.braking_cost = float(braking_cost)
        self.kernel = stance_kernel(self.zd, self.braking_cost)
        self.end_kernel = end_kernel(self.zd)
        # [rad] theta of the standing pose: the stance leg's angle from the vertical is
        # theta - theta_standing (0 for a URDF standing at q = 0)
        stand = robot.standing
        self.theta_standing = float(stand[2] + self.zd.c_b @ stand[3:])

    kind: ClassVar[str]  # "walking" or "running"

    def _build(self, limited: bool = False) -> NLP:
        """The NLP; with ``limited`` the URDF's limits are constraints, else set aside (and
        this problem's ``nlp``, ``outputs`` and ``limit_margin`` are set)."""
        nlp = self.new_nlp()
        limits = ImposedLimits(nlp) if limited else LimitRows()
        speed, c_P, mu = nlp.parameter("speed"), nlp.parameter("c_P"), nlp.parameter("mu")
        outputs = self._rows(nlp, limits, speed, c_P, mu)
        if limited:
            nlp.build()
            return nlp
        self.limit_margin = limits.function(nlp)
        self.outputs = nlp.function(f"{self.kind}_outputs", outputs)
        nlp.build()
        self.nlp = nlp
        return nlp

    def _rows(self, nlp: NLP, limits: Limits, speed, c_P, mu) -> dict:
        """The gait's variables, rows and objective in ``nlp`` (parameters: speed [m/s], c_P
        [W/(N m)^2], mu); returns the named outputs."""
        raise NotImplementedError

    def new_nlp(self) -> NLP:
        """An empty NLP whose kernels are compiled (:mod:`planar_biped.nlp.compiled`)."""
        return NLP(kernel_loader=load_kernels)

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

    def discretization(self) -> dict[str, Any]:
        """What a gait file records of the discretization (Bézier degree, quadrature nodes)
        and design bounds; the torque rate bound and the braking cost only when set (a file
        without them has the paper's problem)."""
        recorded: dict[str, Any] = {
            "degree": self.degree,
            "nodes": self.quadrature.size,
            "clearance": self.swing_clearance,
        }
        if self.max_torque_rate is not None:
            recorded["max_torque_rate"] = self.max_torque_rate
        if self.braking_cost:
            recorded["braking_cost"] = self.braking_cost
        return recorded

    def output_values(
        self, x: np.ndarray, speed: float, c_P: float = 0.0, mu: float = DEFAULT_MU
    ) -> dict[str, Any]:
        """The named outputs at a variable vector (scalars as float, the rest as arrays)."""
        return named_values(self.outputs, x, [speed, c_P, mu])

    def solve(
        self,
        speed: float,
        *,
        c_P: float,
        mu: float = DEFAULT_MU,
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
        mu: float = DEFAULT_MU,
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
        """The largest dense torque over its effort limit, hips and knees, and with a torque
        rate bound the largest dense rate over it (<= 1: within)."""
        efforts = self.robot.effort_limits
        hips = [leg.hip_index - 3 for leg in self.robot.legs]
        knees = [leg.knee_index - 3 for leg in self.robot.legs]
        rate = 0.0
        if self.max_torque_rate is not None:
            rate = gait.solver["torque_rate_max"] / self.max_torque_rate
        return max(
            gait.metrics["u_max_hip"] / float(efforts[hips].min()),
            gait.metrics["u_max_knee"] / float(efforts[knees].min()),
            rate,
        )

    def rate_record(self, gait: Gait, parts: list) -> Gait:
        """With a torque rate bound: the dense samples' largest rate [N m/s] in the gait's
        ``solver`` record (``torque_rate_max``) and, beyond the bound, a reason that makes
        it unconverged (:func:`~planar_biped.gaits.limits.rate_checks`)."""
        if self.max_torque_rate is None:
            return gait
        peak, reasons = rate_checks(parts, self.max_torque_rate)
        solver = {**gait.solver, "torque_rate_max": peak}
        solver["reasons"] = list(solver.get("reasons", [])) + reasons
        return dataclasses.replace(gait, solver=solver, converged=gait.converged and not reasons)
