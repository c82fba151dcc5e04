"""The walk-run transition: ``optimize_transition`` from a gait to a gait (issue 17).

The problem is :class:`~planar_biped.gaits.transition_problem.TransitionProblem` (the steps, their
HZD boundary conditions and cost); it is solved on its fine quadrature from the guess built
from the two orbits, and when that fails first on the periodic gaits' quadrature and then
refined from there; the result is sampled and checked densely
(:mod:`planar_biped.gaits.transition_sampling`). A transition is reported converged only when IPOPT
converged, the dense checks passed and the samples meet both orbits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from planar_biped.errors import BadInput, OptimizationFailed
from planar_biped.gait import Gait
from planar_biped.model.robot import Robot
from planar_biped.sequence import Sequence

if TYPE_CHECKING:  # CasADi only when a transition is optimized
    from planar_biped.gaits.transition_problem import TransitionProblem

_PROBLEMS: dict[tuple, TransitionProblem] = {}  # per robot, kind, steps and quadrature


def check_pair(source: Gait, target: Gait) -> str:
    """The direction of a transition from ``source`` to ``target``, or a one-line BadInput."""
    kinds = (source.gait, target.gait)
    if kinds[0] == kinds[1]:
        raise BadInput(f"a transition joins a walking and a running gait, got two {kinds[0]} gaits")
    if source.robot["urdf_sha256"] != target.robot["urdf_sha256"]:
        raise BadInput(
            f"the gaits are of different robots ({source.robot['name']}, "
            f"{target.robot['name']}: URDF sha256 differs)"
        )
    if (source.c_P, source.mu) != (target.c_P, target.mu):
        raise BadInput(
            f"the gaits were optimized with different c_P or mu ({source.c_P}, {source.mu} "
            f"and {target.c_P}, {target.mu})"
        )
    for gait in (source, target):
        if not gait.converged:
            raise BadInput(f"the {gait.gait} gait at {gait.speed} m/s is not converged")
    return "walk_to_run" if kinds[0] == "walking" else "run_to_walk"


def bezier_degrees(source: Gait, target: Gait) -> dict[str, int]:
    """The transition steps' stance and flight Bézier degrees: those of the orbit whose kind
    the steps are (walk -> run: the running gait's; run -> walk: the walking gait's), the
    flight degree the running gait's."""
    walking, running = (source, target) if source.gait == "walking" else (target, source)
    steps = running if source.gait == "walking" else walking
    stance = np.asarray(steps.parameters["alpha"]).shape[1] - 1
    flight = np.asarray(running.parameters["alpha_flight"]).shape[1] - 1
    return {"degree": int(stance), "flight_degree": int(flight)}


def optimize_transition(
    source: Gait,
    target: Gait,
    *,
    steps: int | None = None,
    robot: Robot | None = None,
    command: str | None = None,
) -> Sequence:
    """The minimum-energy transition from ``source`` to ``target`` (walking and running
    gaits of one robot, any speeds [m/s]) in ``steps`` (1 or 2) steps; None: the fewest
    that work (one step, else two: run -> walk at 2 m/s needs two for the human model).

    Returns a :class:`~planar_biped.sequence.Sequence` of the two gaits and the sampled
    transition steps. Raises BadInput for an unusable pair, and OptimizationFailed (``best``:
    the unconverged sequence) when IPOPT fails, the dense checks fail or the sampled
    transition misses the orbits by more than its tolerance.
    """
    from planar_biped.gait import robot_of  # CasADi only when a transition is optimized
    from planar_biped.gaits.transition_problem import COARSE_NODES, NODES
    from planar_biped.gaits.transition_problem import TransitionProblem as Problem
    from planar_biped.gaits.transition_sampling import sample_transition
    from planar_biped.model.functions import RobotFunctions

    if steps is None:
        try:
            return optimize_transition(source, target, steps=1, robot=robot, command=command)
        except OptimizationFailed as one:
            try:
                return optimize_transition(source, target, steps=2, robot=robot, command=command)
            except OptimizationFailed as two:
                raise OptimizationFailed(f"{one}; and in 2 steps: {two}", best=two.best) from None
    if steps not in (1, 2):
        raise BadInput(f"steps must be 1 or 2, got {steps!r}")
    direction = check_pair(source, target)
    robot = robot or robot_of(source)
    degrees = bezier_degrees(source, target)
    key: tuple[Any, ...] = (
        str(robot.urdf_path), robot.urdf_sha256, tuple(robot.joint_names), direction, steps,
        *degrees.values(),
    )  # fmt: skip

    def problem_of(nodes: int) -> TransitionProblem:
        if (*key, nodes) not in _PROBLEMS:
            _PROBLEMS[(*key, nodes)] = Problem(
                robot, direction, steps, nodes=nodes, functions=RobotFunctions(robot), **degrees
            )
        return _PROBLEMS[(*key, nodes)]

    problem = problem_of(NODES)
    physics: dict[str, Any] = {"c_P": source.c_P, "mu": source.mu}
    # from the orbit guess (at 1.8 and 2 m/s, 1 and 2 steps, both directions: the sequences
    # of the coarse-then-fine path to 1e-8 in cot, in 0.3-2.4 instead of 0.3-3.9 s)
    solution, out = problem.solve(source, target, **physics)
    if not solution.converged:  # the periodic gaits' quadrature first, then refined
        first, _ = problem_of(COARSE_NODES).solve(source, target, **physics)
        retry, retry_out = problem.solve(source, target, **physics, start=first.values)
        if retry.converged or retry.max_violation < solution.max_violation:
            solution, out = retry, retry_out
    sequence = sample_transition(problem, source, target, solution, out, command=command)
    if not sequence.converged:
        raise OptimizationFailed(
            f"no feasible {direction} transition from {source.gait} at {source.speed} m/s to "
            f"{target.gait} at {target.speed} m/s in {steps} step(s): "
            + "; ".join(sequence.solver["reasons"][:3]),
            best=sequence,
        )
    return sequence
