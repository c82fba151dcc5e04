"""A solved collocation NLP as a :class:`~planar_biped.gait.Gait`: samples, metrics, checks.

The samples are :func:`~.reconstruct.stance_samples` (the mesh's interpolants completed by
the URDF's Pinocchio dynamics); the metrics (eqs. 6, 7), the touchdown impact and the dense
feasibility checks are the Bézier gaits' own (:mod:`planar_biped.nlp.assemble`,
:func:`planar_biped.gaits.stance.stance_checks`), so both methods are judged alike. The
``parameters`` record the method, the mesh, the largest defect, the torque rates and the time
at the effort limits, and the virtual constraints fitted for the paper's controller
(:mod:`.fit`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planar_biped.collocation.fit import fit_virtual_constraints
from planar_biped.collocation.reconstruct import effort_time, stance_samples, theta_of
from planar_biped.defaults import MIN_THETA_DOT
from planar_biped.gait import Gait
from planar_biped.gaits.stance import stance_checks
from planar_biped.hzd.phase import PHASE_VARIABLE, phase_weights
from planar_biped.metrics import energy_metrics
from planar_biped.model.impact import walking_impact
from planar_biped.nlp.assemble import (
    DENSE_SAMPLES,
    FILE_SAMPLES,
    assemble,
    impact_metrics,
    torques,
    trajectory_of,
)
from planar_biped.nlp.program import Solution

METHOD = "collocation"


class _Record:
    """The ``parameters`` of a collocation gait, in the orbit interface assemble expects."""

    def __init__(self, values: dict[str, Any]) -> None:
        self.values = values

    def to_dict(self) -> dict[str, Any]:
        return dict(self.values)


def jsonable(x: Any) -> Any:
    """x with NumPy arrays and scalars as lists and Python numbers (for a gait file)."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.floating | np.integer):
        return x.item()
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    return x


def walking_gait(
    problem, solution: Solution, *, speed: float, c_P: float, mu: float,
    urdf_given: str | None = None,
) -> Gait:  # fmt: skip
    """The walking gait of a solved :class:`~.walking.WalkingCollocation`."""
    robot = problem.robot
    values = solution.values
    T = float(values["stance_duration"])
    t_dense = np.linspace(0.0, T, DENSE_SAMPLES)
    dense = stance_samples(robot, values, "stance", t_dense, problem.fractions)
    q_end, v_end = dense["q"][-1], dense["v"][-1]
    step_length = float(robot.foot_position(q_end, 1)[0] - robot.foot_position(q_end, 0)[0])
    weight_length = robot.mass * robot.gravity_acceleration * step_length
    hits = walking_impact(robot, q_end, v_end)
    reasons: list[str] = []
    if not hits.admissible:
        reasons.append("impact not admissible (Lambda_z <= 0 or the released foot stays down)")
    L_minus = robot.angular_momentum(q_end, v_end, robot.foot_position(q_end, 0))
    metrics = energy_metrics(
        t_dense, dense["u"], dense["v"][:, 3:], c_P=c_P, weight_times_length=weight_length
    )
    metrics.update(torques(robot, dense["u"]))
    metrics.update(impact_metrics(robot, q_end, v_end, hits, weight_length, L_minus))
    metrics.update(step_length=step_length, step_duration=T, step_frequency=1.0 / T,
                   stance_duration=T, flight_duration=0.0)  # fmt: skip
    theta = theta_of(robot, dense["q"])
    theta_dot = dense["v"][:, 2] + dense["v"][:, 3:] @ phase_weights(robot)
    dense["s"] = (theta - theta[0]) / (theta[-1] - theta[0])
    reasons += stance_checks(dense, robot, mu, lift_off=False)
    monotone = bool(theta_dot.min() > 0)
    if not problem.free_phase and theta_dot.min() < MIN_THETA_DOT * problem.units.rate * 0.99:
        reasons.append(f"dense check: theta_dot falls to {theta_dot.min():.3g} rad/s")
    t = np.linspace(0.0, T, FILE_SAMPLES)
    file_samples = stance_samples(robot, values, "stance", t, problem.fractions)
    trajectory = trajectory_of(robot, t, ["stance"] * FILE_SAMPLES, [file_samples])
    out = problem.output_values(solution.x, speed, c_P, mu)
    fit = fit_virtual_constraints(theta, theta_dot, dense["q"][:, 3:], dense["v"][:, 3:])
    record = {
        "method": METHOD,
        **(fit or {"fit_error": None}),
        "L_minus": L_minus,
        "delta": metrics["delta"],
        "phase_variable": PHASE_VARIABLE,
        "theta_monotone": monotone,
        "theta_dot_min": float(theta_dot.min()),
        "peak_torque_rate": float(np.abs(dense["u_rate"]).max()),
        "effort_limit_time": effort_time(robot, t_dense, dense["u"]),
        "max_defect": float(np.abs(out["defects"]).max()),
        "free_phase": problem.free_phase,
        "max_torque_rate": problem.max_torque_rate,
        "braking_cost": problem.options.braking_cost,
        "virtual_degree": problem.options.virtual_degree,
    }
    return assemble(
        "walking", problem, _Record(jsonable(record)), solution, speed=speed, c_P=c_P,
        mu=mu, urdf_given=urdf_given, reasons=reasons, metrics=metrics,
        trajectory=trajectory, cot_quadrature=float(out["cot"]),
    )  # fmt: skip
