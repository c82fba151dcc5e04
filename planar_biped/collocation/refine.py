"""Mesh refinement where the local error is largest (Betts 2010, section 4.7).

Between its points a Hermite–Simpson solution is a cubic state and a quadratic torque; how
well they obey the URDF's dynamics there is the local error. Per interval k, on
:data:`PROBES` interior samples,

    e_k = max( int_k |dq_s/dt - v_s| dt  [rad],  int_k |dv_s/dt - a_s(q, v, u)| dt / rate ),

with a_s the Pinocchio stance dynamics at the interpolated (q, v, u) and rate = sqrt(g / l)
(the robot's unit of rad/s). An interval whose e_k exceeds ``tolerance``, or where a sample
between the points breaks the friction cone, F_z >= 0 or the swing clearance (the dense
checks), is cut in two (:func:`~.mesh.bisected`) and the NLP solved again from the
interpolants. Braking torque spikes, which eq. 6's max(., 0) makes cheap, are where it
refines: they narrow as the mesh does (issue 32).
"""

from __future__ import annotations

import numpy as np

from planar_biped.collocation import mesh
from planar_biped.collocation.reconstruct import flight_samples, stance_samples
from planar_biped.gaits.stance import FORCE_TOLERANCE, HEIGHT_TOLERANCE, clearance
from planar_biped.hzd.phase import phase_weights

PROBES = 8  # interior samples per interval
LOCAL_TOLERANCE = 1e-4  # [rad] default tolerance of e_k


def interval_errors(problem, values: dict, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """(e_k (N,), whether a dense check fails in interval k (N,)) of a solution (walking;
    running: the larger of its stance's and its flight's)."""
    robot, fractions = problem.robot, problem.fractions
    T = float(values["stance_duration"])
    knots = np.concatenate([[0.0], np.cumsum(fractions)])
    local = (np.arange(PROBES) + 0.5) / PROBES
    times = ((knots[:-1, None] + np.outer(fractions, local)) * T).ravel()
    d = stance_samples(robot, values, "stance", times, fractions)
    h = (fractions * T)[:, None]
    shape = (len(fractions), PROBES, 5)
    q_error = np.abs(d["dq_s"] - d["v_s"]).reshape(shape).max(2).mean(1) * h[:, 0]
    v_error = np.abs(d["dv_s"] - d["a"][:, 2:]).reshape(shape).max(2).mean(1) * h[:, 0]
    errors = np.maximum(q_error, v_error / problem.units.rate)
    weight = robot.mass * robot.gravity_acceleration
    F = d["F"] / weight
    cone = np.minimum(mu * F[:, 1] - np.abs(F[:, 0]), F[:, 1])
    theta = d["q"][:, 2] + d["q"][:, 3:] @ phase_weights(robot)
    th = values["stance_q"][0] + phase_weights(robot) @ values["stance_q"][1:]
    s = np.clip((theta - th[0]) / (th[-1] - th[0]), 0.0, 1.0)
    if problem.free_phase:
        s = times / T
    height = d["swing"][:, 1] - clearance(s, problem.swing_clearance)
    bad = (cone < -FORCE_TOLERANCE) | (height < -HEIGHT_TOLERANCE)
    bad = bad.reshape(len(fractions), PROBES).any(1)
    if len(problem.phases) > 1:  # running: the flight on the same mesh
        flight_errors, flight_bad = _flight_errors(problem, values, local)
        errors, bad = np.maximum(errors, flight_errors), bad | flight_bad
    return errors, bad


def _flight_errors(problem, values: dict, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """e_k and the feet-above-ground check of the flight of a running solution."""
    robot, fractions = problem.robot, problem.fractions
    T = float(values["flight_duration"])
    knots = np.concatenate([[0.0], np.cumsum(fractions)])
    times = ((knots[:-1, None] + np.outer(fractions, local)) * T).ravel()
    d = flight_samples(robot, values, "flight", times, fractions)
    h = fractions * T
    shape = (len(fractions), len(local), 7)
    q_error = np.abs(d["dq_s"] - d["v"]).reshape(shape).max(2).mean(1) * h
    v_error = np.abs(d["dv_s"] - d["a"]).reshape(shape).max(2).mean(1) * h
    feet = np.array([[robot.foot_position(q, leg)[1] for leg in (0, 1)] for q in d["q"]])
    bad = (feet.min(1) < -HEIGHT_TOLERANCE).reshape(len(fractions), len(local)).any(1)
    return np.maximum(q_error, v_error / problem.units.rate), bad


def refined_mesh(
    fractions: np.ndarray, errors: np.ndarray, bad: np.ndarray, tolerance: float,
    max_intervals: int,
) -> np.ndarray | None:  # fmt: skip
    """The mesh with the intervals over ``tolerance`` or with a failed check bisected (the
    worst first, within ``max_intervals``); None when none needs it or none fits."""
    selected = np.flatnonzero((errors > tolerance) | bad)
    room = max_intervals - len(fractions)
    if selected.size == 0 or room <= 0:
        return None
    order = selected[np.argsort(-(errors[selected] + 1e9 * bad[selected]))]
    return mesh.bisected(fractions, np.sort(order[:room]))
