"""Optimal gaits by direct collocation: the user-facing entry point, with its mesh rule.

:func:`optimize_collocation` solves the collocation NLP of a gait (:mod:`.walking`) from the
Bézier optimum at the same speed and settings (:func:`~planar_biped.gaits.optimize.optimize_gait`,
or a given ``warm_start`` gait), on N intervals, then again on 2 N intervals from the
N-interval solution's interpolants (IPOPT restarted with a small initial barrier,
:data:`REFINE_OPTIONS`), and returns the 2 N gait with the cost of transport at both meshes
in its parameters (``cot_N``, ``cot_2N``, ``mesh_change``: the mesh rule of DESIGN.md,
"numerical choices are reported with their convergence"). A point that did not converge is
never returned as optimal: OptimizationFailed carries it as ``.best``.

The NLP is not convex (eq. 6's u qdot, and the braking arcs that max(., 0) makes free): from
different starts IPOPT reaches local optima a few per cent apart (docs/convergence.md gives
their spread over the convergence study's collocation points). ``starts`` = K solves
from the Bézier optima of stance degrees D, D + 3, ..., D + 3 (K - 1) and keeps the cheapest
converged gait; its ``starts`` parameter lists every start's outcome.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from planar_biped.collocation import mesh
from planar_biped.collocation.refine import LOCAL_TOLERANCE, interval_errors, refined_mesh
from planar_biped.collocation.running import RunningCollocation
from planar_biped.collocation.sampling import jsonable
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
from planar_biped.gaits.optimize import check_inputs, check_settings, optimize_gait
from planar_biped.model.robot import RobotSpec

GAITS = {
    "walking": WalkingCollocation,
    "running": RunningCollocation,
}  # the collocation NLP of each gait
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
MESH_TOLERANCE = 1e-3  # the mesh rule: cot at N and 2 N within 0.1 %
START_DEGREE_STEP = 3  # start k of a multi-start: the Bézier optimum of stance degree D + 3 k


@dataclass(frozen=True)
class Options:
    """What makes a collocation NLP besides its mesh (hashable: a cache key): the gait, the
    Bézier problem's settings it shares (clearance [m], shortest flight [s], the torque rate
    bound [N m/s] and the braking cost, :class:`~planar_biped.defaults.ProblemSettings`),
    ``free_phase`` (theta_dot > 0 dropped) and ``virtual_degree`` (the joints held on a
    Bézier virtual constraint of that degree in theta: the Bézier problem transcribed in
    time, a validation; None: free)."""

    gait: str
    clearance: float
    min_flight: float
    max_torque_rate: float | None
    braking_cost: float
    free_phase: bool = False
    virtual_degree: int | None = None

    @classmethod
    def of(cls, gait: str, settings: ProblemSettings, **extra) -> Options:
        rate = settings.max_torque_rate
        return cls(gait, float(settings.clearance), float(settings.min_flight),
                   None if rate is None else float(rate), float(settings.braking_cost),
                   **extra)  # fmt: skip


@lru_cache(maxsize=8)
def _problem(spec: RobotSpec, _sha: str, options: Options, fractions: tuple, refine: bool):
    """The (cached) collocation NLP; ``refine``: its IPOPT starts at a small barrier."""
    if options.gait not in GAITS:
        raise BadInput(f"gait must be one of {', '.join(GAITS)}, got {options.gait!r}")
    problem = GAITS[options.gait](spec.load(), fractions=np.array(fractions), options=options)
    if refine:
        problem.nlp.build(REFINE_OPTIONS)
    return problem


def problem_for(spec: RobotSpec, options: Options, fractions, *, refine: bool = False):
    """The collocation NLP of a gait for a robot on a mesh (an interval count: uniform, or
    the intervals' fractions), cached per URDF content and options."""
    if isinstance(fractions, int):
        fractions = mesh.uniform(fractions)
    key = tuple(float(w) for w in np.asarray(fractions) / np.sum(fractions))
    return _problem(spec, spec.load().urdf_sha256, options, key, refine)


def refined_values(values: dict, phases, fractions: np.ndarray, c_P: float) -> dict:
    """A solution's variables (its phases on their meshes) on the mesh ``fractions``: q, v
    from the cubic Hermite interpolants, a, u and F from the quadratics, the slacks the
    electric power there, max(c_P u^2 + u qdot, 0) [W] (eq. 6; interpolated, they would
    fall below it where a torque spikes, and the start would be infeasible by kW)."""
    tau = mesh.phase_of_points(fractions)
    out = {}
    for phase in phases:
        p, w = phase.name, phase.fractions
        T = float(values[f"{p}_duration"])
        out[f"{p}_duration"] = T
        out[f"{p}_q"] = mesh.cubic(values[f"{p}_q"], values[f"{p}_v"], T, tau, w)[0].T
        out[f"{p}_v"] = mesh.cubic(values[f"{p}_v"], values[f"{p}_a"], T, tau, w)[0].T
        for name in ("a", "u", "F"):
            if f"{p}_{name}" in values:
                out[f"{p}_{name}"] = mesh.quadratic(values[f"{p}_{name}"], T, tau, w)[0].T
        u, rates = out[f"{p}_u"], out[f"{p}_v"][phase.joint_rows]
        out[f"{p}_slack"] = np.maximum(c_P * u**2 + u * rates, 0.0) + 1e-3 * phase.power_unit
    if "virtual_alpha" in values:  # the virtual constraints do not depend on the mesh
        out["virtual_alpha"] = values["virtual_alpha"]
    return out


def check_collocation(gait: str, intervals: int, virtual_degree: int | None = None) -> None:
    """One-line BadInput for a gait the collocation does not transcribe or a bad mesh."""
    if gait not in GAITS:
        known = ", ".join(GAITS)
        raise BadInput(f"--method collocation transcribes {known} so far, not {gait!r}")
    if isinstance(intervals, bool) or not isinstance(intervals, int) or intervals < 4:
        raise BadInput(f"intervals must be an integer of at least 4, got {intervals!r}")
    if virtual_degree is not None and (not isinstance(virtual_degree, int) or virtual_degree < 4):
        raise BadInput(f"virtual_degree must be an integer of at least 4, got {virtual_degree!r}")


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
    virtual_degree: int | None = None,
    warm_start: Gait | None = None,
    refinements: int = MAX_REFINEMENTS,
    tolerance: float = LOCAL_TOLERANCE,
    max_intervals: int = MAX_INTERVALS,
    check_mesh: bool = True,
    max_iterations: int = MAX_ITERATIONS,
    starts: int = 1,
    earlier: Gait | None = None,
) -> Gait:
    """The minimum cost-of-transport gait at an average speed [m/s] by direct collocation.

    ``robot``: URDF path, shipped name or RobotSpec; ``settings``: the Bézier problem's
    (clearance [m], shortest flight [s], ``max_torque_rate`` [N m/s] on |du/dt|,
    ``braking_cost``; degree and nodes of the Bézier warm start); ``c_P`` [W/(N m)^2],
    ``mu``; ``intervals``: N of the first, uniform mesh, refined up to ``refinements`` times
    where the local error exceeds ``tolerance`` [rad] or a check between the points fails
    (:mod:`.refine`, at most ``max_intervals``); with ``check_mesh`` the final mesh is
    solved again with every interval halved (the mesh rule: cot at N and 2 N; the 2 N gait
    is returned). ``free_phase``: drop theta_dot > 0; ``virtual_degree``: hold the joints on
    a Bézier of that degree in theta (the Bézier problem in time); ``warm_start``: a gait of
    the same kind to start from (default: the Bézier optimum at this speed and settings).
    ``max_iterations``: IPOPT's limit per solve. ``starts``: solve from the Bézier optima of
    stance degrees D, D + 3, ... (D = ``settings.degree``; the first start is ``warm_start``
    when given) and return the cheapest converged gait, every start's outcome in its
    ``starts`` parameter. ``earlier``: this optimization's converged gait from a run with
    fewer starts (a sweep resumed with more): its starts are not solved again, and it stays
    a candidate. Raises OptimizationFailed (``.best``: the first start's unconverged gait)
    when no start converges or passes the dense check.
    """
    check_inputs(speed, c_P, mu)
    check_settings(settings)
    check_collocation(gait, intervals, virtual_degree)
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 1:
        raise BadInput(f"starts must be a positive integer, got {starts!r}")
    spec = RobotSpec.of(robot)
    options = Options.of(gait, settings, free_phase=bool(free_phase),
                         virtual_degree=virtual_degree)  # fmt: skip
    started = time.perf_counter()
    search = _Search(spec, options, {"speed": speed, "c_P": c_P, "mu": mu}, max_iterations)
    mesh_options = (intervals, refinements, tolerance, max_intervals, check_mesh)
    records, outcomes = _starts(search, gait, settings, warm_start, earlier, starts,
                                mesh_options)  # fmt: skip
    converged = [o for o in outcomes if o[2].converged]
    label, start_cot, result = min(converged, key=lambda o: o[2].metrics["cot"],
                                   default=outcomes[0])  # fmt: skip
    solver = {**result.solver, "total_time": time.perf_counter() - started,
              "warm_start_cot": start_cot}  # fmt: skip
    record = {"start": label, "starts": records}
    parameters = {**result.parameters, **jsonable(record)}
    result = dataclasses.replace(result, solver=solver, parameters=parameters)
    if not result.converged:
        reasons = "; ".join(result.solver.get("reasons", [])[:3]) or result.solver["status"]
        raise OptimizationFailed(
            f"no converged {gait} collocation at {speed} m/s: {reasons}", best=result
        )
    return result


def _starts(search, gait: str, settings: ProblemSettings, warm_start, earlier, starts: int,
            mesh_options: tuple) -> tuple[list[dict], list[tuple]]:  # fmt: skip
    """(every start's record, the (label, start cot, gait) of each solved start) of a
    multi-start: ``earlier``'s starts, then the Bézier optima of stance degrees D + 3 k."""
    spec, params = search.spec, search.params
    speed, c_P, mu = params["speed"], params["c_P"], params["mu"]
    records, outcomes = _earlier_starts(earlier)
    for k in range(len(records), starts):
        degree = settings.degree + START_DEGREE_STEP * k
        if k == 0 and warm_start is not None:
            start, label = warm_start, "the given warm start"
        else:
            label = f"Bézier optimum, stance degree {degree}"
            degree_settings = dataclasses.replace(settings, degree=degree)
            try:
                start = _bezier_start(spec, gait, speed, degree_settings, c_P, mu)
            except OptimizationFailed as exc:  # no start of that degree: the others stand
                if not outcomes:
                    raise
                records.append({"start": label, "start_cot": None, "converged": False,
                                "cot": None, "reason": str(exc)})  # fmt: skip
                continue
        outcomes.append((label, start.metrics["cot"], _from_start(search, start, *mesh_options)))
        records.append(_start_record(*outcomes[-1]))
    return records, outcomes


def _start_record(label: str, start_cot: float | None, result: Gait) -> dict:
    """What a gait file records of one start of a multi-start (``start_cot``: its warm
    start's cost of transport)."""
    p = result.parameters
    return {"start": label, "start_cot": start_cot, "converged": result.converged,
            "cot": result.metrics["cot"], "mesh_change": p.get("mesh_change"),
            "solve_time": result.solver.get("total_time")}  # fmt: skip


def _earlier_starts(earlier: Gait | None) -> tuple[list[dict], list[tuple]]:
    """(the start records, the candidate outcomes) an earlier run's converged gait brings:
    its recorded starts (one, in a file from before multi-starts), itself the candidate."""
    if earlier is None:
        return [], []
    if not earlier.converged:
        raise BadInput("earlier must be a converged collocation gait (an unconverged one is "
                       "solved again from its starts)")  # fmt: skip
    label = earlier.parameters.get("start", "an earlier run's start")
    outcome = (label, earlier.solver.get("warm_start_cot"), earlier)
    records = earlier.parameters.get("starts") or [_start_record(*outcome)]
    return [dict(r) for r in records], [outcome]


def _from_start(search, start: Gait, intervals, refinements, tolerance, max_intervals,
                check_mesh) -> Gait:  # fmt: skip
    """The collocation gait from one start: N intervals, the local refinements, the 2 N
    check (converged or not; its mesh record in its parameters)."""
    started = time.perf_counter()
    problem = search.problem(mesh.uniform(intervals))
    solution = search.solve(problem, guess_from_gait(problem, start, search.params["c_P"]))
    problem, solution, record = _refine_locally(search, problem, solution, refinements,
                                                tolerance, max_intervals)  # fmt: skip
    result = search.gait(problem, solution)
    record["cot_N"] = result.metrics["cot"] if result.converged else None
    if check_mesh and result.converged:
        fine, second = search.refine(problem, solution, mesh.bisected(problem.fractions))
        record.update(cot_2N=None, **{f"{k}_2N": v for k, v in _summary(fine, second).items()})
        result = search.gait(fine, second)
        if result.converged:
            record["cot_2N"] = result.metrics["cot"]
            record["mesh_change"] = abs(record["cot_2N"] - record["cot_N"]) / record["cot_N"]
            record["mesh_converged"] = record["mesh_change"] <= MESH_TOLERANCE
    solver = {k: v for k, v in result.solver.items() if k != "warm_start"}  # mesh-bound
    solver.update(total_time=time.perf_counter() - started)
    parameters = {**result.parameters, **jsonable(record)}
    return dataclasses.replace(result, solver=solver, parameters=parameters)


def _refine_locally(search, problem, solution, refinements, tolerance, max_intervals):
    """(problem, solution, mesh record) after up to ``refinements`` local refinements."""
    history = [_summary(problem, solution)]
    for _ in range(refinements):
        if not solution.converged:
            break
        errors, bad = interval_errors(problem, solution.values, search.params["mu"])
        history[-1]["largest_local_error"] = float(errors.max())
        finer = refined_mesh(problem.fractions, errors, bad, tolerance, max_intervals)
        if finer is None:
            break
        problem, solution = search.refine(problem, solution, finer)
        history.append(_summary(problem, solution))
    record = {"refinements": history, "N": problem.intervals, "local_tolerance": tolerance}
    return problem, solution, record


class _Search:
    """The NLPs of one optimization (mesh by mesh) and their solves."""

    def __init__(self, spec: RobotSpec, options: Options, params: dict, iterations: int):
        self.spec, self.options, self.params = spec, options, params
        self.iterations = iterations
        self.sample = {**params, "urdf_given": spec.urdf}

    def problem(self, fractions, refine: bool = False):
        return problem_for(self.spec, self.options, fractions, refine=refine)

    def solve(self, problem, x0):
        return problem.nlp.solve(x0, self.params, max_iterations=self.iterations)

    def gait(self, problem, solution) -> Gait:
        return problem.gait_of(solution, **self.sample)

    def refine(self, problem, solution, fractions):
        """The NLP on a finer mesh, solved from the interpolants of ``solution``: with
        :data:`REFINE_OPTIONS`, and again with IPOPT's adaptive barrier from its default
        start when that fails."""
        finer = self.problem(fractions, refine=True)
        c_P = self.params["c_P"]
        x0 = finer.nlp.pack(refined_values(solution.values, problem.phases, finer.fractions, c_P))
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


def _bezier_start(spec, gait, speed, settings: ProblemSettings, c_P, mu) -> Gait:
    """The Bézier optimum at the same speed and settings (its best point if unconverged)."""
    try:
        return optimize_gait(gait, speed, robot=spec, c_P=c_P, mu=mu,
                             **dataclasses.asdict(settings))  # fmt: skip
    except OptimizationFailed as exc:
        if exc.best is None:
            raise
        return exc.best


__all__ = ["Options", "check_collocation", "optimize_collocation", "problem_for", "refined_values"]
