"""From an optimized transition to a :class:`~planar_biped.sequence.Sequence`: dense samples.

Each transition step is sampled like a periodic gait (:mod:`~planar_biped.gaits.stance`,
:mod:`~planar_biped.gaits.flight`): the stance zero dynamics theta_dot = kappa1 L,
L_dot = kappa2 (eq. 4) integrated in time from the step's L+ to theta-, the flight pitch from
the conserved angular momentum about the centre of mass, the metrics (eqs. 6, 7) from dense
samples, the touchdown impact from Pinocchio, and the dense feasibility checks of the periodic
gaits. The mismatch with the two orbits is measured on these samples, not taken from the
optimizer: the first step's first state against the source orbit's post-impact state, the
last step's touchdown state and, after the impact and the leg relabelling, its post-impact
state against the target orbit's, and between steps the relabelled post-impact state of one
step against the first sample of the next.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from planar_biped.gaits.flight import flight_checks
from planar_biped.gaits.stance import (
    HEIGHT_TOLERANCE,
    stance_checks,
    stance_in_time,
    stance_samples,
)
from planar_biped.gaits.step_sampling import (
    dense_flight,
    file_trajectory,
    lift_off,
    lift_off_check,
    step_metrics,
)
from planar_biped.model.impact import running_touchdown, walking_impact
from planar_biped.nlp.assemble import DENSE_SAMPLES, knee_checks
from planar_biped.sequence import Sequence, TransitionStep, provenance

if TYPE_CHECKING:
    from planar_biped.gait import Gait
    from planar_biped.gaits.transition_problem import TransitionProblem
    from planar_biped.model.robot import Robot
    from planar_biped.nlp.program import Solution

# [m, rad] and [m/s, rad/s]: the sampled transition against the orbits it joins. The
# optimizer meets the matching exactly on its quadrature; the dense time integration of the
# same zero dynamics differs by the quadrature error (about 1e-7 here), far below this.
MISMATCH_TOLERANCE = 1e-4


class FlightArc(NamedTuple):
    """A flight's virtual constraints: Bézier points (4 x (M_f + 1)), duration T_f [s] and
    the angular momentum about the centre of mass L_com [kg m^2/s]."""

    alpha_flight: np.ndarray
    flight_duration: float
    L_com: float


def _stance_foot_frame(robot: Robot, q: np.ndarray, v: np.ndarray):
    """Relabel the legs after a touchdown and put the new stance foot at x = 0."""
    q, v = robot.swap_legs(q), robot.swap_legs(v)
    q[0] -= robot.foot_position(q, 0)[0]
    return q, v


def _mismatch(q, v, q_ref, v_ref) -> tuple[float, float]:
    return float(np.abs(q - q_ref).max()), float(np.abs(v - v_ref).max())


def sample_step(problem: TransitionProblem, k: int, out: dict, *, c_P: float, mu: float):
    """Step k of the optimized transition: (TransitionStep, its (q-, v+) at touchdown
    (legs not relabelled), dense-check reasons)."""
    robot, zd, running = problem.robot, problem.zd, problem.kind == "running"
    alpha = np.asarray(out[f"{k}.alpha"], dtype=float)
    th_p, th_m, L_plus = (out[f"{k}.{n}"] for n in ("theta_plus", "theta_minus", "L_plus"))
    args = (zd, alpha, th_p, th_m)
    reasons: list[str] = []
    T_s, clock = stance_in_time(*args, L_plus)
    if T_s is None:
        reasons.append("the zero dynamics do not reach theta-")
        T_s = clock.end
    t_stance = np.linspace(0.0, T_s, DENSE_SAMPLES)
    stance = stance_samples(*args, clock, t_stance)
    parts = [(t_stance, stance)]
    parameters = _stance_parameters(problem, k, out, alpha)
    T_f, flight_arc = 0.0, None
    if running:
        arc = FlightArc(
            np.asarray(out[f"{k}.alpha_flight"], dtype=float),
            out[f"{k}.flight_duration"],
            out[f"{k}.L_com"],
        )
        T_f, flight_arc = arc.flight_duration, (problem.fz, arc, lift_off(stance))
        s_flight, flight = dense_flight(problem.fz, arc, stance)
        parts.append((T_s + T_f * s_flight, flight))
        parameters.update(
            alpha_flight=arc.alpha_flight.tolist(),
            flight_duration=T_f,
            L_com=arc.L_com,
            theta_dot_minus=out[f"{k}.theta_dot_minus"],
            flight_degree=problem.flight_degree,
            flight_nodes=problem.flight_quadrature.size,
        )
        q_end, v_end = flight["q"][-1], flight["v"][-1]
        hits = running_touchdown(robot, q_end, v_end)
        reasons += lift_off_check(stance, robot) + flight_checks(flight)
    else:
        q_end, v_end = lift_off(stance)
        hits = walking_impact(robot, q_end, v_end)
    if not hits.admissible:
        reasons.append("touchdown impact not admissible")
    if not running and abs(robot.foot_position(q_end, 1)[1]) > HEIGHT_TOLERANCE:
        reasons.append("foot 1 is not on the ground at touchdown")
    step_length = float(robot.foot_position(q_end, 1)[0])  # the stance foot is at x = 0
    metrics = step_metrics(robot, parts, c_P, (q_end, v_end, hits), step_length, (T_s, T_f))
    parameters["delta"] = metrics["delta"]  # L+ after the touchdown ending it / its L-
    reasons += stance_checks(stance, robot, mu, lift_off=running)
    trajectory = file_trajectory(robot, args, clock, T_s, flight_arc)
    reasons += knee_checks(robot, trajectory.q)
    speed = step_length / metrics["step_duration"]
    step = TransitionStep(problem.kind, speed, metrics, parameters, trajectory)
    return step, (q_end, hits.v_plus), [f"step {k + 1}: {r}" for r in reasons]


def _stance_parameters(problem: TransitionProblem, k: int, out: dict, alpha) -> dict:
    """What a transition step records of its stance (as a gait file's parameters)."""
    return {
        "alpha": alpha.tolist(),
        "theta_plus": out[f"{k}.theta_plus"],
        "theta_minus": out[f"{k}.theta_minus"],
        "L_plus": out[f"{k}.L_plus"],
        "L_minus": out[f"{k}.L_minus"],
        "degree": problem.degree,
        "nodes": problem.quadrature.size,
        "phase_variable": "theta = pitch + hip_0 + knee_0 / 2",
    }


def sample_transition(
    problem: TransitionProblem,
    source: Gait,
    target: Gait,
    solution: Solution,
    out: dict,
    *,
    command: str | None = None,
) -> Sequence:
    """The sampled transition with its cost, mismatch and an honest ``converged`` flag."""
    robot = problem.robot
    c_P, mu = source.c_P, source.mu
    reasons = (
        []
        if solution.converged
        else [
            f"IPOPT: {solution.status} (worst: {solution.worst_constraint}, "
            f"{solution.max_violation:.2e})"
        ]
    )
    steps, ends = [], []
    for k in range(problem.steps):
        step, end, step_reasons = sample_step(problem, k, out, c_P=c_P, mu=mu)
        steps.append(step)
        ends.append(end)
        reasons += step_reasons
    first, last = steps[0].trajectory, steps[-1].trajectory
    src, dst = source.trajectory, target.trajectory
    mismatch = {}
    mismatch["start_q"], mismatch["start_v"] = _mismatch(first.q[0], first.v[0], src.q[0], src.v[0])
    mismatch["touchdown_q"], mismatch["touchdown_v"] = _mismatch(
        last.q[-1][1:], last.v[-1], dst.q[-1][1:], dst.v[-1]
    )
    q_next, v_next = _stance_foot_frame(robot, *ends[-1])
    mismatch["post_impact_q"], mismatch["post_impact_v"] = _mismatch(
        q_next, v_next, dst.q[0], dst.v[0]
    )
    for k in range(problem.steps - 1):
        q_k, v_k = _stance_foot_frame(robot, *ends[k])
        nxt = steps[k + 1].trajectory
        mismatch[f"continuity_{k + 1}_q"], mismatch[f"continuity_{k + 1}_v"] = _mismatch(
            q_k, v_k, nxt.q[0], nxt.v[0]
        )
    for name, value in mismatch.items():
        if not value <= MISMATCH_TOLERANCE:
            reasons.append(f"mismatch {name} = {value:.3g} > {MISMATCH_TOLERANCE}")
    weight = robot.mass * robot.gravity_acceleration
    energy = sum(s.metrics["cot"] * weight * s.metrics["step_length"] for s in steps)
    distance = sum(s.metrics["step_length"] for s in steps)
    duration = sum(s.metrics["step_duration"] for s in steps)
    metrics = {
        "cot": energy / (weight * distance),
        "energy": energy,
        "distance": distance,
        "duration": duration,
        "speed": distance / duration,
    }
    solver = {
        "status": solution.status,
        "success": solution.converged,
        "iterations": solution.iterations,
        "wall_time": solution.wall_time,
        "max_violation": solution.max_violation,
        "worst_constraint": solution.worst_constraint,
        "cot_quadrature": out["cot"],
        "reasons": reasons,
    }
    return Sequence(
        problem.direction,
        source,
        target,
        tuple(steps),
        not reasons,
        metrics,
        mismatch,
        solver,
        provenance(command),
    )
