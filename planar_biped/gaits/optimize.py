"""Optimal gaits: the user-facing entry point (``optimize_gait``) over the gait problems.

One call optimizes one (robot, gait, speed, c_P) and returns a :class:`Gait` whose
``converged`` flag is honest; a failed run raises :class:`OptimizationFailed` carrying the
best point found as a gait (``converged`` False) so nothing is lost. Problems are built once
per robot, gait and discretization and reused (the symbolic graph takes about a second).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from functools import lru_cache
from typing import Any

import numpy as np

from planar_biped.defaults import (
    ANCHOR_SPEED,
    CONTINUATION_STEP,
    DEFAULT_C_P,
    DEFAULT_DEGREE,
    DEFAULT_MU,
    DEFAULT_NODES,
    DEFAULT_ROBOT,
    FLIGHT_DEGREE,
    MAX_CONTINUATION,
    MIN_DEGREE,
    MIN_FLIGHT,
    MIN_FLIGHT_DEGREE,
    RANDOM_START_ITERATIONS,
    SWING_CLEARANCE,
    ProblemSettings,
)
from planar_biped.errors import BadInput, OptimizationFailed
from planar_biped.gait import GAITS, Gait
from planar_biped.model.robot import RobotSpec

BEST_WITHIN = 1e-3  # a start "reached the best" when its cot is within 0.1 % of it
# optima whose cot is within this (relative) of the cheapest are of equal cost: the rule
# among them is the lower peak torque u_max, then the earlier start (see choose)
EQUAL_COST = 1e-5
SHOWN_REASONS = 3  # a failure's message names its first reasons; the best point has them all
RUNNING_EIGENVALUE = (
    "max_eigenvalue bounds walking's delta^2 only: running's restricted Poincaré map is not "
    "delta^2 (its lift-off and touchdown move with the orbit; docs/validation.md)"
)


def check_inputs(speed: float, c_P: float, mu: float) -> None:
    """One-line BadInput for non-physical options."""
    for name, value, allow_zero in (("speed", speed, False), ("c_P", c_P, True), ("mu", mu, False)):
        if not isinstance(value, int | float) or not math.isfinite(value):
            raise BadInput(f"{name} must be a finite number, got {value!r}")
        if value < 0 or (value == 0 and not allow_zero):
            rule = "non-negative" if allow_zero else "positive"
            raise BadInput(f"{name} must be {rule}, got {value!r}")


def problem_for(
    robot: str | RobotSpec,
    gait: str,
    degree: int = DEFAULT_DEGREE,
    nodes: int = DEFAULT_NODES,
    *,
    clearance: float = SWING_CLEARANCE,
    min_flight: float = MIN_FLIGHT,
    flight_degree: int = FLIGHT_DEGREE,
    max_torque_rate: float | None = None,
    braking_cost: float = 0.0,
    max_eigenvalue: float | None = None,
):
    """The (cached) NLP of a gait for a robot (URDF path, shipped name or RobotSpec), of the
    settings :class:`~planar_biped.defaults.ProblemSettings` names."""
    spec = RobotSpec.of(robot)
    rate = None if max_torque_rate is None else float(max_torque_rate)
    bound = None if max_eigenvalue is None else float(max_eigenvalue)
    settings = ProblemSettings(
        int(degree), int(nodes), float(clearance), float(min_flight), int(flight_degree),
        rate, float(braking_cost), bound,
    )  # fmt: skip
    return _problem(spec, spec.load().urdf_sha256, gait, settings)


@lru_cache(maxsize=8)
def _problem(spec: RobotSpec, _sha256: str, gait: str, settings: ProblemSettings):
    """Keyed on the URDF's content too: an edited URDF gets a new problem."""
    robot = spec.load()
    common: dict[str, Any] = {
        "degree": settings.degree, "nodes": settings.nodes, "clearance": settings.clearance,
        "max_torque_rate": settings.max_torque_rate, "braking_cost": settings.braking_cost,
    }  # fmt: skip
    if gait == "walking":
        from planar_biped.gaits.walking import WalkingProblem

        return WalkingProblem(robot, **common, max_eigenvalue=settings.max_eigenvalue)
    if gait == "running":
        if settings.max_eigenvalue is not None:
            raise BadInput(RUNNING_EIGENVALUE)
        from planar_biped.gaits.running import RunningProblem

        flight: dict[str, Any] = {
            "min_flight": settings.min_flight, "flight_degree": settings.flight_degree
        }  # fmt: skip
        return RunningProblem(robot, **common, **flight)
    raise BadInput(f"gait must be one of {', '.join(GAITS)}, got {gait!r}")


def optimize_gait(
    gait: str,
    speed: float,
    *,
    robot: str | RobotSpec = DEFAULT_ROBOT,
    c_P: float = DEFAULT_C_P,
    mu: float = DEFAULT_MU,
    degree: int = DEFAULT_DEGREE,
    nodes: int = DEFAULT_NODES,
    clearance: float = SWING_CLEARANCE,
    min_flight: float = MIN_FLIGHT,
    flight_degree: int = FLIGHT_DEGREE,
    max_torque_rate: float | None = None,
    braking_cost: float = 0.0,
    max_eigenvalue: float | None = None,
    warm_start: Gait | None = None,
    also_cold: bool = False,
    starts: int = 1,
    seed: int = 0,
) -> Gait:
    """The minimum cost-of-transport gait at an average speed [m/s].

    ``robot`` is a URDF path, a shipped name or a :class:`RobotSpec` (URDF and mapping);
    ``c_P`` [W/(N m)^2] the motor loss coefficient; ``mu`` the friction coefficient;
    ``degree``, ``nodes``, ``clearance`` [m], ``min_flight`` [s], ``flight_degree``,
    ``max_torque_rate`` [N m/s], ``braking_cost`` and ``max_eigenvalue`` (walking: delta^2,
    the restricted Poincaré map's eigenvalue, at most this) the NLP's settings
    (:class:`~planar_biped.defaults.ProblemSettings`);
    ``warm_start`` a neighbouring solution of the same gait and robot (continuation);
    ``also_cold`` also solves from the default guess and keeps the cheaper converged gait
    (local optima). ``starts`` > 1 also solves from ``starts - 1`` seeded random initial
    guesses (:meth:`random_guess`: step length, trunk pitch, knee flexions, swing-leg
    retraction), each given :data:`RANDOM_START_ITERATIONS` IPOPT iterations, and keeps the
    cheapest converged gait; its ``solver`` record says how many starts converged and how
    many reached the best cot within 0.1 %. Raises OptimizationFailed
    (with ``.best``) when no start converges or the dense feasibility check fails.
    """
    if not isinstance(starts, int) or starts < 1:
        raise BadInput(f"starts must be a positive integer, got {starts!r}")
    settings = ProblemSettings(degree, nodes, clearance, min_flight, flight_degree,
                               max_torque_rate, braking_cost, max_eigenvalue)  # fmt: skip
    problem, solve, unsampled = _search(gait, speed, robot, c_P, mu, settings)
    tried = [_first_start(problem, solve, gait, speed, warm_start, also_cold)]
    tried += [_random_start(problem, solve, speed, k, seed) for k in range(1, starts)]
    return best_of_starts(gait, speed, tried, unsampled, seed)


def optimize_start(
    gait: str,
    speed: float,
    start: int,
    *,
    robot: str | RobotSpec = DEFAULT_ROBOT,
    c_P: float = DEFAULT_C_P,
    mu: float = DEFAULT_MU,
    degree: int = DEFAULT_DEGREE,
    nodes: int = DEFAULT_NODES,
    clearance: float = SWING_CLEARANCE,
    min_flight: float = MIN_FLIGHT,
    flight_degree: int = FLIGHT_DEGREE,
    max_torque_rate: float | None = None,
    braking_cost: float = 0.0,
    max_eigenvalue: float | None = None,
    warm_start: Gait | None = None,
    also_cold: bool = False,
    seed: int = 0,
) -> tuple[Gait | None, list[str]]:
    """One start of :func:`optimize_gait`'s multi-start, on its own (a sweep runs a point's
    starts in parallel): ``start`` 0 is the warm (or default) start with its fallbacks,
    ``start`` k > 0 the k-th seeded random start. Returns its gait (None: no point to
    sample) and the reasons of the points that gave none; :func:`best_of_starts` of a
    point's starts is :func:`optimize_gait`'s result."""
    settings = ProblemSettings(degree, nodes, clearance, min_flight, flight_degree,
                               max_torque_rate, braking_cost, max_eigenvalue)  # fmt: skip
    problem, solve, unsampled = _search(gait, speed, robot, c_P, mu, settings)
    if start == 0:
        return _first_start(problem, solve, gait, speed, warm_start, also_cold), unsampled
    return _random_start(problem, solve, speed, start, seed), unsampled


def check_settings(settings: ProblemSettings) -> None:
    """One-line BadInput for settings the NLP cannot take (naming the setting)."""
    s = settings
    if not (math.isfinite(s.clearance) and s.clearance >= 0):
        raise BadInput(f"clearance must be a non-negative length [m], got {s.clearance!r}")
    if not (math.isfinite(s.min_flight) and s.min_flight > 0):
        raise BadInput(f"min_flight must be a positive duration [s], got {s.min_flight!r}")
    for name, value, lowest in (
        ("degree", s.degree, MIN_DEGREE),
        ("flight_degree", s.flight_degree, MIN_FLIGHT_DEGREE),
    ):
        if not isinstance(value, int) or value < lowest:
            raise BadInput(f"{name} must be an integer of at least {lowest}, got {value!r}")
    rate = s.max_torque_rate
    finite = isinstance(rate, int | float) and math.isfinite(rate)
    if rate is not None and not (finite and rate > 0):
        raise BadInput(f"max_torque_rate must be a positive rate [N m/s] or None, got {rate!r}")
    k = s.braking_cost
    if not (isinstance(k, int | float) and math.isfinite(k) and k >= 0):
        raise BadInput(f"braking_cost must be a non-negative number, got {k!r}")
    bound = s.max_eigenvalue
    real = isinstance(bound, int | float) and not isinstance(bound, bool)
    if bound is not None and not (real and 0 < bound < 1):  # NaN fails 0 < bound
        raise BadInput(f"max_eigenvalue must be a number in (0, 1) or None, got {bound!r}")


def _search(gait, speed, robot, c_P, mu, settings: ProblemSettings):
    """The inputs checked (one-line BadInput), then (problem, solve, unsampled): the gait's
    NLP, one sampled solve of it (:func:`_attempt`) and the reasons of the solver points
    that gave no gait to sample."""
    if gait not in GAITS:
        raise BadInput(f"gait must be one of {', '.join(GAITS)}, got {gait!r}")
    check_inputs(speed, c_P, mu)
    spec = RobotSpec.of(robot)
    check_settings(settings)
    # a clear error for a bad URDF first
    problem = problem_for(spec, gait, **dataclasses.asdict(settings))
    unsampled: list[str] = []
    solve = functools.partial(
        _attempt, problem.optimize, unsampled, c_P=c_P, mu=mu, urdf_given=spec.urdf
    )
    return problem, solve, unsampled


def _first_start(
    problem, solve, gait: str, speed: float, warm_start: Gait | None, also_cold: bool
) -> Gait | None:
    """From the warm start (and with ``also_cold`` the default guess too), else the default
    guess, else the continuation from the anchor speed."""
    result = None
    if warm_start is not None and warm_start.gait == gait:
        result = solve(speed, **_warm_arguments(problem, warm_start, speed))
        if also_cold or result is None or not result.converged:  # a cold start too
            result = _better(result, solve(speed))
    else:
        result = solve(speed)
    if result is None or not result.converged:  # cold failed: continue from the anchor speed
        anchor = ANCHOR_SPEED[gait] * problem.units.speed  # the human's, Froude-scaled
        if abs(speed - anchor) <= MAX_CONTINUATION * problem.units.speed:
            result = _better(result, _from_anchor(problem, anchor, speed, solve))
    return result


def _random_start(problem, solve, speed: float, k: int, seed: int) -> Gait | None:
    """The k-th seeded random start, given :data:`RANDOM_START_ITERATIONS` iterations."""
    guess = problem.random_guess(speed, np.random.default_rng([seed, k]))
    return solve(speed, guess=guess, guessed=True, max_iterations=RANDOM_START_ITERATIONS)


def best_of_starts(
    gait: str, speed: float, tried: list[Gait | None], unsampled: list[str], seed: int = 0
) -> Gait:
    """The cheapest converged of a point's starts (the first start first, then the random
    ones in order; with more than one start its ``solver`` record says how many converged
    and how many reached the best cot within 0.1 %). Raises OptimizationFailed (with
    ``.best`` when a point was sampled) when none converged."""
    best = choose(tried)
    if best is not None and len(tried) > 1:
        cots = [g.metrics["cot"] for g in tried if g is not None and g.converged]
        record = {
            "starts": len(tried),
            "seed": seed,
            "random_start_iterations": RANDOM_START_ITERATIONS,
            "starts_converged": len(cots),
            "starts_at_best": sum(c <= best.metrics["cot"] * (1 + BEST_WITHIN) for c in cots),
            "start_cots": cots,
        }
        best = dataclasses.replace(best, solver={**best.solver, "multi_start": record})
    if best is None:
        raise OptimizationFailed(f"no converged {gait} gait at {speed} m/s: {_named(unsampled)}")
    if not best.converged:
        reasons = _named(best.solver.get("reasons", [])) or best.solver.get("status")
        raise OptimizationFailed(
            f"no converged {gait} gait at {speed} m/s: {reasons} "
            f"(best point: cot {best.metrics['cot']:.4f})",
            best=best,
        )
    return best


def _named(reasons: list[str]) -> str:
    """The first :data:`SHOWN_REASONS` distinct reasons, and how many more there are."""
    distinct = list(dict.fromkeys(reasons))
    more = len(distinct) - SHOWN_REASONS
    return "; ".join(distinct[:SHOWN_REASONS]) + (f"; and {more} more" if more > 0 else "")


def _attempt(optimize, unsampled: list[str], speed: float, **options) -> Gait | None:
    """One solve and sampling; None (its reason kept in ``unsampled``) when the solver's
    point has no gait to sample, so one degenerate start never ends the whole search."""
    try:
        return optimize(speed, **options)
    except OptimizationFailed as exc:
        if exc.best is not None:
            raise
        unsampled.append(str(exc))
        return None


def _warm_arguments(problem, warm_start: Gait, speed: float) -> dict:
    """guess (and multipliers, when the NLP is the same) from a neighbouring gait."""
    stored = warm_start.solver.get("warm_start") or {}
    if len(stored.get("x", [])) == problem.nlp.size[0]:  # same NLP: the full point
        return {"guess": np.asarray(stored["x"], dtype=float), "multipliers": stored}
    return {"guess": problem.guess_from(warm_start.parameters, speed)}


def choose(candidates: list[Gait | None]) -> Gait | None:
    """The one rule among a point's optima, the same for ``optimize`` and a sweep: of the
    converged candidates, those whose cot is within :data:`EQUAL_COST` (relative) of the
    cheapest are of equal cost, and of these the one with the lower peak torque u_max [N m]
    wins, then the earlier candidate (the order of the starts: deterministic). Without a
    converged one, the cheapest unconverged point (None: no gait was sampled)."""
    found = [(k, g) for k, g in enumerate(candidates) if g is not None]
    if not found:
        return None
    converged = [(k, g) for k, g in found if g.converged]
    if not converged:
        return min(found, key=lambda kg: (kg[1].metrics["cot"], kg[0]))[1]
    cheapest = min(g.metrics["cot"] for _, g in converged)
    equal = [
        (k, g) for k, g in converged if g.metrics["cot"] <= cheapest + EQUAL_COST * abs(cheapest)
    ]
    return min(equal, key=lambda kg: (kg[1].metrics["u_max"], kg[0]))[1]


def _better(a: Gait | None, b: Gait | None) -> Gait | None:
    """:func:`choose` of two candidates, ``a`` the earlier."""
    return choose([a, b])


def _from_anchor(problem, anchor: float, speed: float, solve) -> Gait | None:
    """Continuation in speed from the anchor to ``speed`` in steps of at most
    :data:`CONTINUATION_STEP` (Froude-scaled)."""
    steps = max(1, math.ceil(abs(speed - anchor) / (CONTINUATION_STEP * problem.units.speed)))
    current = solve(anchor)
    for v in np.linspace(anchor, speed, steps + 1)[1:]:
        if current is None or not current.converged:
            break
        current = solve(float(v), **_warm_arguments(problem, current, float(v)))
    return current


__all__ = [
    "best_of_starts",
    "check_inputs",
    "check_settings",
    "choose",
    "optimize_gait",
    "optimize_start",
    "problem_for",
]
