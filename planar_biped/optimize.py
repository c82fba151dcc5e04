"""Optimal gaits: the user-facing entry point (``optimize_gait``) over the gait problems.

One call optimizes one (robot, gait, speed, c_P) and returns a :class:`Gait` whose
``converged`` flag is honest; a failed run raises :class:`OptimizationFailed` carrying the
best point found as a gait (``converged`` False) so nothing is lost. Problems are built once
per robot, gait and discretization and reused (the symbolic graph takes about a second).
"""

from __future__ import annotations

import functools
import math
from functools import lru_cache

import numpy as np

from planar_biped.errors import BadInput, OptimizationFailed
from planar_biped.gait import GAITS, Gait
from planar_biped.robot import Robot, resolve_urdf

# c_P [W/(N m)^2]: the motor copper-loss coefficient R / (k_t n)^2 (DESIGN.md, c_P protocol).
# Calibrated to Table 1, walking at 2 m/s: the static (copper-loss) work w_stat = 0.0577 of the
# paper (`planar-biped calibrate --quantity w_stat`, 80 kg human model). Matching the walking
# cot 0.1421 instead would need c_P ~ 1e-5 (w_stat ~ 0.0002): this model's optimal walk spends
# 0.141 in mechanical work alone, more than the 0.084 the paper's cot leaves for it (README).
DEFAULT_C_P = 4.49e-3
DEFAULT_MU = 0.8
DEFAULT_DEGREE = 6
DEFAULT_NODES = 30
ANCHOR_SPEED = {"walking": 1.2, "running": 2.0}  # [m/s] where the default guesses converge
MAX_CONTINUATION = 1.5  # [m/s] farthest a failed cold start is reached by continuation


def check_inputs(speed: float, c_P: float, mu: float) -> None:
    """One-line BadInput for non-physical options."""
    for name, value, allow_zero in (("speed", speed, False), ("c_P", c_P, True), ("mu", mu, False)):
        if not isinstance(value, int | float) or not math.isfinite(value):
            raise BadInput(f"{name} must be a finite number, got {value!r}")
        if value < 0 or (value == 0 and not allow_zero):
            rule = "non-negative" if allow_zero else "positive"
            raise BadInput(f"{name} must be {rule}, got {value!r}")


@lru_cache(maxsize=8)
def _robot(urdf: str) -> Robot:
    return Robot(urdf)


def problem_for(urdf: str, gait: str, degree: int = DEFAULT_DEGREE, nodes: int = DEFAULT_NODES):
    """The (cached) NLP of a gait for a robot (URDF path or shipped name)."""
    return _problem(str(urdf), gait, int(degree), int(nodes))


@lru_cache(maxsize=8)
def _problem(urdf: str, gait: str, degree: int, nodes: int):
    robot = _robot(urdf)
    if gait == "walking":
        from planar_biped.walking import WalkingProblem

        return WalkingProblem(robot, degree=degree, nodes=nodes)
    if gait == "running":
        from planar_biped.running import RunningProblem

        return RunningProblem(robot, degree=degree, nodes=nodes)
    raise BadInput(f"gait must be one of {', '.join(GAITS)}, got {gait!r}")


def optimize_gait(
    gait: str,
    speed: float,
    *,
    robot: str = "human_five_link",
    c_P: float = DEFAULT_C_P,
    mu: float = DEFAULT_MU,
    degree: int = DEFAULT_DEGREE,
    nodes: int = DEFAULT_NODES,
    warm_start: Gait | None = None,
    also_cold: bool = False,
) -> Gait:
    """The minimum cost-of-transport gait at an average speed [m/s].

    ``robot`` is a URDF path or a shipped name; ``c_P`` [W/(N m)^2] the motor loss
    coefficient; ``mu`` the friction coefficient; ``warm_start`` a neighbouring solution of
    the same gait and robot (continuation); ``also_cold`` also solves from the default guess
    and keeps the cheaper converged gait (local optima). Raises OptimizationFailed (with
    ``.best``) when the solver does not converge or the dense feasibility check fails.
    """
    if gait not in GAITS:
        raise BadInput(f"gait must be one of {', '.join(GAITS)}, got {gait!r}")
    check_inputs(speed, c_P, mu)
    urdf = str(robot)
    resolve_urdf(urdf)  # a clear error before any work
    problem = problem_for(urdf, gait, degree, nodes)
    solve = functools.partial(problem.optimize, c_P=c_P, mu=mu, urdf_given=urdf)
    if warm_start is not None and warm_start.gait == gait:
        result = solve(speed, **_warm_arguments(problem, warm_start, speed))
        if also_cold or not result.converged:  # a cold start too
            result = _better(result, solve(speed))
    else:
        result = solve(speed)
    if not result.converged:  # cold failed: continue from the speed the guess suits best
        anchor = _anchor(problem, gait)
        if abs(speed - anchor) <= MAX_CONTINUATION:
            result = _better(result, _from_anchor(problem, anchor, speed, solve))
    if not result.converged:
        reasons = "; ".join(result.solver.get("reasons", [])) or result.solver.get("status")
        raise OptimizationFailed(
            f"no converged {gait} gait at {speed} m/s: {reasons} "
            f"(best point: cot {result.metrics['cot']:.4f})",
            best=result,
        )
    return result


def _warm_arguments(problem, warm_start: Gait, speed: float) -> dict:
    """guess (and multipliers, when the NLP is the same) from a neighbouring gait."""
    stored = warm_start.solver.get("warm_start") or {}
    if len(stored.get("x", [])) == problem.nlp.size[0]:  # same NLP: the full point
        return {"guess": np.asarray(stored["x"], dtype=float), "multipliers": stored}
    return {"guess": problem.guess_from(warm_start.parameters, speed)}


def _better(a: Gait, b: Gait) -> Gait:
    """The converged one, else the cheaper best point."""
    if a.converged != b.converged:
        return a if a.converged else b
    return a if a.metrics["cot"] <= b.metrics["cot"] else b


def _anchor(problem, gait: str) -> float:
    """The speed [m/s] where the default guess converges, Froude-scaled to the leg length."""
    thigh, shank = problem.robot.segment_lengths()[0]
    return ANCHOR_SPEED[gait] * math.sqrt((thigh + shank) / 0.954)


def _from_anchor(problem, anchor: float, speed: float, solve) -> Gait:
    """Continuation in speed from the anchor to ``speed`` in steps of at most 0.2 m/s."""
    steps = max(1, math.ceil(abs(speed - anchor) / 0.2))
    current = solve(anchor)
    for v in np.linspace(anchor, speed, steps + 1)[1:]:
        if not current.converged:
            break
        current = solve(float(v), **_warm_arguments(problem, current, float(v)))
    return current


__all__ = ["DEFAULT_C_P", "DEFAULT_MU", "check_inputs", "optimize_gait", "problem_for"]
