"""A solved collocation NLP as a :class:`~planar_biped.gait.Gait`: samples, metrics, checks.

The samples are :func:`~.reconstruct.stance_samples` and :func:`~.reconstruct.flight_samples`
(the mesh's interpolants completed by the URDF's Pinocchio dynamics); the metrics (eqs. 6,
7), the touchdown impact and the dense feasibility checks are the Bézier gaits' own
(:mod:`planar_biped.nlp.assemble`, :func:`planar_biped.gaits.stance.stance_checks`), so
both methods are judged alike. The
``parameters`` record the method, the mesh, the largest defect, the torque rates and the time
at the effort limits, and the virtual constraints fitted for the paper's controller
(:mod:`.fit`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planar_biped.collocation.fit import fit_flight_constraints, fit_virtual_constraints
from planar_biped.collocation.reconstruct import (
    effort_time,
    flight_samples,
    stance_samples,
    theta_of,
)
from planar_biped.defaults import MIN_THETA_DOT
from planar_biped.gait import Gait
from planar_biped.gaits.flight import flight_checks
from planar_biped.gaits.stance import stance_checks
from planar_biped.hzd.phase import PHASE_VARIABLE, phase_weights
from planar_biped.metrics import energy_metrics
from planar_biped.model.impact import running_touchdown, walking_impact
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
SAMPLES_PER_INTERVAL = 8  # samples of the gait file and of the metrics per mesh interval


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


def _phase_samples(problem, values: dict, phase: str, times: np.ndarray) -> dict:
    """One phase's samples at times [s] from its start (stance or flight)."""
    sample = stance_samples if phase == "stance" else flight_samples
    return sample(problem.robot, values, phase, times, problem.fractions)


def mesh_times(fractions: np.ndarray, duration: float, per_interval: int) -> np.ndarray:
    """Times [s] from a phase's start: ``per_interval`` + 1 in each interval of the mesh,
    the shared knots once. The samples are dense where the mesh is (a torque spike that the
    refinement resolved is resolved by the samples too) and closer together toward the knots
    (Chebyshev-Lobatto spacing): the torques' slope jumps there, and a finite difference of
    the samples across a knot (a reader's check of a = dv/dt) errs by that jump times the
    samples' spacing."""
    knots = np.concatenate([[0.0], np.cumsum(fractions)]) / np.sum(fractions) * duration
    local = (1 - np.cos(np.pi * np.arange(per_interval) / per_interval)) / 2
    inner = (knots[:-1, None] + np.outer(np.diff(knots), local)).ravel()
    return np.concatenate([inner, [duration]])


def _step(problem, values: dict, samples: int) -> tuple[np.ndarray, list[str], list[dict]]:
    """(t, phase names, per-phase samples) of one step, at least ``samples`` in all, at
    least SAMPLES_PER_INTERVAL in each interval (:func:`mesh_times`): t = 0 just after the
    touchdown, the flight (running) from just after the lift-off to the touchdown."""
    n_phases = len(problem.phases)
    per = max(SAMPLES_PER_INTERVAL, -(-samples // (n_phases * problem.intervals)))
    t, phase, parts, start = [], [], [], 0.0
    for k, p in enumerate(problem.phases):
        T = float(values[f"{p.name}_duration"])
        local = mesh_times(problem.fractions, T, per)[(1 if k else 0) :]
        parts.append({**_phase_samples(problem, values, p.name, local), "t": local})
        t.append(start + local)
        phase += [p.name] * len(local)
        start += T
    return np.concatenate(t), phase, parts


def collocation_gait(
    problem, solution: Solution, *, speed: float, c_P: float, mu: float,
    urdf_given: str | None = None,
) -> Gait:  # fmt: skip
    """The gait of a solved :class:`~.walking.WalkingCollocation` or
    :class:`~.running.RunningCollocation`."""
    robot, values, running = problem.robot, solution.values, problem.gait == "running"
    t_dense, _, parts = _step(problem, values, DENSE_SAMPLES)
    dense = {k: np.vstack([p[k] for p in parts]) for k in ("q", "v", "u", "u_rate")}
    stance = parts[0]
    q_end, v_end = dense["q"][-1], dense["v"][-1]
    step_length = float(robot.foot_position(q_end, 1)[0])  # foot 0 stood at the origin
    weight_length = robot.mass * robot.gravity_acceleration * step_length
    hits = (running_touchdown if running else walking_impact)(robot, q_end, v_end)
    reasons: list[str] = []
    if not hits.admissible:
        reasons.append("impact not admissible (Lambda_z <= 0 or the released foot stays down)")
    L_minus = robot.angular_momentum(stance["q"][-1], stance["v"][-1], np.zeros(2))
    metrics = energy_metrics(
        t_dense, dense["u"], dense["v"][:, 3:], c_P=c_P, weight_times_length=weight_length
    )
    metrics.update(torques(robot, dense["u"]))
    metrics.update(impact_metrics(robot, q_end, v_end, hits, weight_length, L_minus))
    T = float(t_dense[-1])
    T_s = float(values["stance_duration"])
    metrics.update(step_length=step_length, step_duration=T, step_frequency=1.0 / T,
                   stance_duration=T_s, flight_duration=T - T_s)  # fmt: skip
    theta = theta_of(robot, stance["q"])
    theta_dot = stance["v"][:, 2] + stance["v"][:, 3:] @ phase_weights(robot)
    stance["s"] = (theta - theta[0]) / (theta[-1] - theta[0])
    reasons += stance_checks(stance, robot, mu, lift_off=running)
    if running:
        flight = parts[1]
        flight["foot0"] = np.array([robot.foot_position(q, 0) for q in flight["q"]])
        reasons += flight_checks(flight, robot)
    if not problem.free_phase and theta_dot.min() < MIN_THETA_DOT * problem.units.rate * 0.99:
        reasons.append(f"dense check: theta_dot falls to {theta_dot.min():.3g} rad/s")
    t, phase, file_parts = _step(problem, values, FILE_SAMPLES)
    trajectory = trajectory_of(robot, t, phase, file_parts)
    out = problem.output_values(solution.x, speed, c_P, mu)
    fit = fit_virtual_constraints(theta, theta_dot, stance["q"][:, 3:], stance["v"][:, 3:])
    record = {
        "method": METHOD,
        **(fit or {"fit_error": None}),
        "L_minus": L_minus,
        "delta": metrics["delta"],
        "phase_variable": PHASE_VARIABLE,
        "theta_monotone": bool(theta_dot.min() > 0),
        "theta_dot_min": float(theta_dot.min()),
        "peak_torque_rate": float(np.abs(dense["u_rate"]).max()),
        "effort_limit_time": effort_time(robot, t_dense, dense["u"]),
        "max_defect": float(np.abs(out["defects"]).max()),
        "free_phase": problem.free_phase,
        "max_torque_rate": problem.max_torque_rate,
        "braking_cost": problem.options.braking_cost,
        "virtual_degree": problem.options.virtual_degree,
    }
    if running:
        record.update(_running_record(robot, stance, parts[1], theta_dot, metrics["delta"]))
    return assemble(
        problem.gait, problem, _Record(jsonable(record)), solution, speed=speed, c_P=c_P,
        mu=mu, urdf_given=urdf_given, reasons=reasons, metrics=metrics,
        trajectory=trajectory, cot_quadrature=float(out["cot"]),
    )  # fmt: skip


def _running_record(robot, stance: dict, flight: dict, theta_dot: np.ndarray,
                    delta: float) -> dict:  # fmt: skip
    """What a running collocation gait adds for the paper's controller and the orbit's
    record: the lift-off rate theta_dot_minus [rad/s], the flight's virtual constraints
    (:func:`~.fit.fit_flight_constraints`, from the lift-off state on), and the momenta
    [kg m^2/s] about the stance foot at lift-off (L_minus), about the new stance foot after
    touchdown (L_plus = delta L_minus) and about the centre of mass in flight (L_com)."""
    q_lift, v_lift = stance["q"][-1], stance["v"][-1]
    t = np.concatenate([[0.0], flight["t"]])
    joints = np.vstack([q_lift[3:], flight["q"][:, 3:]])
    rates = np.vstack([v_lift[3:], flight["v"][:, 3:]])
    L_minus = robot.angular_momentum(q_lift, v_lift, np.zeros(2))
    L_com = robot.angular_momentum(q_lift, v_lift, robot.com(q_lift))
    fit = fit_flight_constraints(t, joints, rates) or {"flight_fit_error": None}
    return {"theta_dot_minus": float(theta_dot[-1]), **fit, "L_minus": L_minus,
            "L_plus": delta * L_minus, "L_com": L_com}  # fmt: skip
