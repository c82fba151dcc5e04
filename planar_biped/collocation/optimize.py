"""Optimal gaits by direct collocation: the user-facing entry point, with its mesh rule.

:func:`optimize_collocation` solves the collocation NLP of a gait (:mod:`.walking`) from the
Bézier optimum at the same speed and settings (:func:`~planar_biped.gaits.optimize.optimize_gait`,
or a given ``warm_start`` gait), on N intervals, then again on 2 N intervals from the
N-interval solution's interpolants (IPOPT restarted with a small initial barrier,
:data:`REFINE_OPTIONS`), and returns the 2 N gait with the cost of transport at both meshes
in its parameters (``cot_N``, ``cot_2N``, ``mesh_change``: the mesh rule of DESIGN.md,
"numerical choices are reported with their convergence"). A point that did not converge is
never returned as optimal: OptimizationFailed carries it as ``.best``.
"""

from __future__ import annotations

import dataclasses
import time
from functools import lru_cache

import numpy as np

from planar_biped.collocation import mesh
from planar_biped.collocation.refine import LOCAL_TOLERANCE, interval_errors, refined_mesh
from planar_biped.collocation.sampling import walking_gait
from planar_biped.collocation.start import guess_from_gait
from planar_biped.collocation.walking import WalkingCollocation
from planar_biped.defaults import (
    DEFAULT_C_P,
    DEFAULT_MU,
    DEFAULT_ROBOT,
    DEFAULT_SETTINGS,
    ProblemSettings,
)
from planar_biped.errors import BadInput, OptimizationFailed
from planar_biped.gait import Gait
from planar_biped.gaits.optimize import check_inputs, optimize_gait
from planar_biped.model.robot import RobotSpec

DEFAULT_INTERVALS = 40  # N of the first, uniform mesh
MAX_REFINEMENTS = 3  # local refinements (bisections where the local error is largest)
MAX_INTERVALS = 160  # at most this many intervals before the final mesh check (2 N)
# a refinement starts from the coarser solution's interpolants: a small monotone barrier,
# the bound multipliers mu-based, the least-squares constraint multipliers kept up to 1e6
REFINE_OPTIONS = {
    "ipopt.mu_strategy": "monotone",
    "ipopt.mu_init": 1e-5,
    "ipopt.bound_mult_init_method": "mu-based",
    "ipopt.bound_push": 1e-6,
    "ipopt.bound_frac": 1e-6,
    "ipopt.constr_mult_init_max": 1e6,
}
MAX_ITERATIONS = 3000


@lru_cache(maxsize=8)
def _problem(spec: RobotSpec, _sha: str, gait: str, fractions: tuple, clearance: float,
             free_phase: bool, max_torque_rate: float | None, refine: bool):  # fmt: skip
    """The (cached) collocation NLP; ``refine``: its IPOPT starts at a small barrier."""
    if gait != "walking":
        raise BadInput(f"collocation supports walking only so far, got {gait!r}")
    problem = WalkingCollocation(
        spec.load(), fractions=np.array(fractions), clearance=clearance,
        free_phase=free_phase, max_torque_rate=max_torque_rate,
    )  # fmt: skip
    if refine:
        problem.nlp.build(REFINE_OPTIONS)
    return problem


def problem_for(spec: RobotSpec, gait: str, fractions, clearance: float, *,
                free_phase: bool = False, max_torque_rate: float | None = None,
                refine: bool = False):  # fmt: skip
    """The collocation NLP of a gait for a robot on a mesh (an interval count: uniform, or
    the intervals' fractions), cached per URDF content and settings."""
    if isinstance(fractions, int):
        fractions = mesh.uniform(fractions)
    rate = None if max_torque_rate is None else float(max_torque_rate)
    key = tuple(float(w) for w in np.asarray(fractions) / np.sum(fractions))
    return _problem(spec, spec.load().urdf_sha256, gait, key, float(clearance),
                    bool(free_phase), rate, refine)  # fmt: skip


def refined_values(values: dict, phases, fractions: np.ndarray) -> dict:
    """A solution's variables (its phases on their meshes) on the mesh ``fractions``: q, v
    from the cubic Hermite interpolants, a, u, F and the slacks from the quadratics."""
    tau = mesh.phase_of_points(fractions)
    out = {}
    for phase in phases:
        p, w = phase.name, phase.fractions
        T = float(values[f"{p}_duration"])
        out[f"{p}_duration"] = T
        out[f"{p}_q"] = mesh.cubic(values[f"{p}_q"], values[f"{p}_v"], T, tau, w)[0].T
        out[f"{p}_v"] = mesh.cubic(values[f"{p}_v"], values[f"{p}_a"], T, tau, w)[0].T
        for name in ("a", "u", "F", "slack"):
            if f"{p}_{name}" in values:
                out[f"{p}_{name}"] = mesh.quadratic(values[f"{p}_{name}"], T, tau, w)[0].T
    return out


def optimize_collocation(
    robot: str | RobotSpec = DEFAULT_ROBOT,
    gait: str = "walking",
    speed: float = 2.0,
    *,
    settings: ProblemSettings = DEFAULT_SETTINGS,
    c_P: float = DEFAULT_C_P,
    mu: float = DEFAULT_MU,
    intervals: int = DEFAULT_INTERVALS,
    free_phase: bool = False,
    max_torque_rate: float | None = None,
    warm_start: Gait | None = None,
    refinements: int = MAX_REFINEMENTS,
    tolerance: float = LOCAL_TOLERANCE,
    max_intervals: int = MAX_INTERVALS,
    check_mesh: bool = True,
) -> Gait:
    """The minimum cost-of-transport gait at an average speed [m/s] by direct collocation.

    ``robot``: URDF path, shipped name or RobotSpec; ``settings``: the Bézier problem's
    (clearance [m]; degree and nodes of the warm start); ``c_P`` [W/(N m)^2], ``mu``;
    ``intervals``: N of the first, uniform mesh, refined up to ``refinements`` times where
    the local error exceeds ``tolerance`` [rad] or a check between the points fails
    (:mod:`.refine`, at most ``max_intervals``); with ``check_mesh`` the final mesh is
    solved again with every interval halved (the mesh rule: cot at N and 2 N; the 2 N gait
    is returned). ``free_phase``: drop theta_dot > 0; ``max_torque_rate`` [N m/s]: an
    actuator bound on |du/dt| (None: none); ``warm_start``: a gait of the same kind to start
    from (default: the Bézier optimum at this speed and settings). Raises
    OptimizationFailed (``.best``: the unconverged gait) when a solve does not converge or
    the dense check fails.
    """
    check_inputs(speed, c_P, mu)
    if isinstance(intervals, bool) or not isinstance(intervals, int) or intervals < 4:
        raise BadInput(f"intervals must be an integer of at least 4, got {intervals!r}")
    if max_torque_rate is not None and not max_torque_rate > 0:
        raise BadInput(f"max_torque_rate must be positive [N m/s], got {max_torque_rate!r}")
    spec = RobotSpec.of(robot)
    started = time.perf_counter()
    if warm_start is None:
        warm_start = _bezier_start(spec, gait, speed, settings, c_P, mu)
    search = _Search(spec, gait, settings.clearance, free_phase, max_torque_rate,
                     {"speed": speed, "c_P": c_P, "mu": mu})  # fmt: skip
    problem = search.problem(mesh.uniform(intervals))
    solution = search.solve(problem, guess_from_gait(problem, warm_start, c_P))
    history = [_summary(problem, solution)]
    for _ in range(refinements):
        if not solution.converged:
            break
        errors, bad = interval_errors(problem, solution.values, mu)
        history[-1]["largest_local_error"] = float(errors.max())
        finer = refined_mesh(problem.fractions, errors, bad, tolerance, max_intervals)
        if finer is None:
            break
        problem, solution = search.refine(problem, solution, finer)
        history.append(_summary(problem, solution))
    record = {"refinements": history, "N": problem.intervals, "local_tolerance": tolerance}
    coarse = walking_gait(problem, solution, **search.sample, mesh_record=record)
    record["cot_N"] = coarse.metrics["cot"] if solution.converged else None
    result = coarse
    if check_mesh and coarse.converged:
        fine, second = search.refine(problem, solution, mesh.bisected(problem.fractions))
        record.update(cot_2N=None, **{f"{k}_2N": v for k, v in _summary(fine, second).items()})
        result = walking_gait(fine, second, **search.sample, mesh_record=record)
        if result.converged:
            record["cot_2N"] = result.metrics["cot"]
            record["mesh_change"] = abs(record["cot_2N"] - record["cot_N"]) / record["cot_N"]
            result = walking_gait(fine, second, **search.sample, mesh_record=record)
    total = time.perf_counter() - started
    result = dataclasses.replace(result, solver={**result.solver, "total_time": total,
                                 "warm_start_cot": warm_start.metrics["cot"]})  # fmt: skip
    if not result.converged:
        reasons = "; ".join(result.solver.get("reasons", [])[:3]) or result.solver["status"]
        raise OptimizationFailed(
            f"no converged {gait} collocation at {speed} m/s: {reasons}", best=result
        )
    return result


class _Search:
    """The NLPs of one optimization (mesh by mesh) and their solves."""

    def __init__(self, spec, gait, clearance, free_phase, max_torque_rate, params) -> None:
        self.spec, self.gait, self.clearance, self.params = spec, gait, clearance, params
        self.options = {"free_phase": free_phase, "max_torque_rate": max_torque_rate}
        self.sample = {**params, "urdf_given": spec.urdf}

    def problem(self, fractions, refine: bool = False):
        return problem_for(self.spec, self.gait, fractions, self.clearance, **self.options,
                           refine=refine)  # fmt: skip

    def solve(self, problem, x0):
        return problem.nlp.solve(x0, self.params, max_iterations=MAX_ITERATIONS)

    def refine(self, problem, solution, fractions):
        """The NLP on a finer mesh, solved from the interpolants of ``solution``: with
        :data:`REFINE_OPTIONS`, and again with IPOPT's adaptive barrier from its default
        start when that fails."""
        finer = self.problem(fractions, refine=True)
        x0 = finer.nlp.pack(refined_values(solution.values, problem.phases, finer.fractions))
        result = self.solve(finer, x0)
        if not result.converged:
            finer = self.problem(fractions)
            result = self.solve(finer, x0)
        return finer, result


def _summary(problem, solution) -> dict:
    """What the gait file records of one mesh's solve."""
    return {"intervals": problem.intervals, "cot_nlp": float(solution.objective),
            "converged": solution.converged, "iterations": solution.iterations,
            "solve_time": solution.wall_time}  # fmt: skip


def _bezier_start(spec, gait, speed, settings, c_P, mu) -> Gait:
    """The Bézier optimum at the same speed and settings (its best point if unconverged)."""
    try:
        return optimize_gait(gait, speed, robot=spec, c_P=c_P, mu=mu, degree=settings.degree,
                             nodes=settings.nodes, clearance=settings.clearance,
                             min_flight=settings.min_flight)  # fmt: skip
    except OptimizationFailed as exc:
        if exc.best is None:
            raise
        return exc.best


__all__ = ["optimize_collocation", "problem_for", "refined_values"]
