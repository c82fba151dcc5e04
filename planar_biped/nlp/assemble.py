"""From an orbit's samples to a :class:`~planar_biped.gait.Gait`: trajectory, checks, verdict.

The metrics (eqs. 6, 7) are recomputed from dense samples and the touchdown impact from
Pinocchio; feasibility is re-checked on the dense samples, so a gait is reported converged
only when the solver converged *and* the dense check passes.
"""

from __future__ import annotations

import math

import numpy as np

from planar_biped.gait import Gait, Trajectory
from planar_biped.metrics import torque_metrics
from planar_biped.model.robot import Robot
from planar_biped.nlp.program import Solution

FILE_SAMPLES = 301  # samples of the step in a gait file
MIN_FLIGHT_SAMPLES = 50  # at least this many of them in a running gait's flight
DENSE_SAMPLES = 4001  # samples of the dense check and the metrics
SPEED_TOLERANCE = 1e-3  # relative error of the average speed


def knee_checks(robot: Robot, q: np.ndarray) -> list[str]:
    """The dense check that no knee hyperextends (sign * (q_knee - standing) >= 0)."""
    reasons = []
    for leg in robot.legs:
        flexion = q[:, leg.knee_index] - robot.standing[leg.knee_index]
        worst = float((leg.knee_sign * flexion).min())
        if worst < -1e-6:
            reasons.append(f"dense check: knee {leg.knee} hyperextended by {-worst:.3g} rad")
    return reasons


def trajectory_of(robot: Robot, t, phase, parts: list[dict]) -> Trajectory:
    """The file's trajectory from sampled phases (dicts of q, v, a, u, F), in order."""
    legs = robot.legs
    stack = {k: np.vstack([p[k] for p in parts]) for k in ("q", "v", "a", "u", "F")}
    return Trajectory(
        coordinates=robot.coordinates,
        legs=((legs[0].hip, legs[0].knee), (legs[1].hip, legs[1].knee)),
        feet=(legs[0].foot, legs[1].foot),
        t=t,
        phase=tuple(phase),
        q=stack["q"],
        v=stack["v"],
        a=stack["a"],
        u=stack["u"],
        grf=stack["F"],
    )


def assemble(
    kind: str,
    problem,
    orbit,
    solution: Solution,
    *,
    speed,
    c_P,
    mu,
    urdf_given,
    reasons,
    metrics,
    trajectory,
    cot_quadrature,
    notes: list[str] | None = None,
) -> Gait:
    """The Gait of a sampled orbit: adds the solver's verdict and the remaining dense checks.

    ``converged`` is true only when IPOPT converged and no check found a reason.
    """
    robot = problem.robot
    if not solution.converged:
        reasons.insert(
            0,
            f"IPOPT: {solution.status} (worst: {solution.worst_constraint}, "
            f"{solution.max_violation:.2e})",
        )
    speed_found = metrics["step_length"] / metrics["step_duration"]
    if abs(speed_found - speed) > SPEED_TOLERANCE * speed:
        reasons.append(f"average speed {speed_found:.4f} m/s differs from {speed}")
    if not 0.0 < metrics["delta"] < 1.0:
        reasons.append(f"delta = {metrics['delta']:.4f} is not in (0, 1)")
    reasons += knee_checks(robot, trajectory.q)
    parameters = {**orbit.to_dict(), **problem.discretization()}
    return Gait(
        gait=kind,
        speed=float(speed),
        c_P=float(c_P),
        mu=float(mu),
        converged=not reasons,
        robot={
            "name": robot.name,
            "urdf": urdf_given or robot.name,
            "urdf_sha256": robot.urdf_sha256,
            "mass": robot.mass,
        },
        metrics=metrics,
        parameters=parameters,
        trajectory=trajectory,
        solver={
            "status": solution.status,
            "success": solution.converged,
            "iterations": solution.total_iterations,  # over every re-solve
            "wall_time": solution.total_wall_time,
            "solves": solution.solves,
            "max_violation": solution.max_violation,
            "worst_constraint": solution.worst_constraint,
            "cot_quadrature": cot_quadrature,
            "cot_quadrature_error": cot_quadrature - metrics["cot"],
            "reasons": reasons,
            "warm_start": solution.warm_start(),
            **({"notes": notes} if notes else {}),
        },
    )


def impact_metrics(robot: Robot, q, v, hits, weight_length: float, L_minus: float) -> dict:
    """w_imp = (E_kin- - E_kin+) / (m g l_step) and delta = L+ / L- of a touchdown (Table 1);
    NaN where the point is degenerate (no step, or no momentum before it: a stance whose
    theta_dot vanished), which the point's dense check reports."""
    e_minus = robot.kinetic_energy(q, v)
    e_plus = robot.kinetic_energy(q, hits.v_plus)
    L_plus = robot.angular_momentum(q, hits.v_plus, robot.foot_position(q, 1))
    return {"w_imp": _ratio(e_minus - e_plus, weight_length), "delta": _ratio(L_plus, L_minus)}


def _ratio(a: float, b: float) -> float:
    """a / b, NaN for b = 0."""
    return float(a) / float(b) if b != 0 else math.nan


def torques(robot: Robot, u: np.ndarray) -> dict:
    """u_max, u_max_hip, u_max_knee [N m] of sampled torques u (n, 4)."""
    hips = [leg.hip_index - 3 for leg in robot.legs]
    knees = [leg.knee_index - 3 for leg in robot.legs]
    return torque_metrics(u, hips, knees)
