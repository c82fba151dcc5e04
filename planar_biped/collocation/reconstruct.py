"""From a collocation solution to samples in time, and to a :class:`~planar_biped.gait.Gait`.

As Drake's ``ReconstructStateTrajectory`` / ``ReconstructInputTrajectory``: q and v are the
cubic Hermite interpolants of the mesh (:func:`~.mesh.cubic`), the torques the quadratics
through each interval's three points (:func:`~.mesh.quadratic`). The stance's minimal
coordinates are completed to the 7-DOF model with foot 0 pinned at the origin, and the
accelerations a and the ground force F [N] are those of the URDF's Pinocchio model at
(q, v, u) (:func:`~planar_biped.model.dynamics.stance_dynamics`), so every sample satisfies
M a + h = S u + J^T F exactly; how well a matches dv/dt is the transcription's error (tested).
Where a torque's quadratic overshoots its URDF effort limit between two points at the limit
(the optimum's hips sit there after the impact), the sample is the saturated torque.
The metrics (eqs. 6, 7) and the dense checks are the Bézier gaits' own functions
(:mod:`planar_biped.nlp.assemble`, :mod:`planar_biped.gaits.stance`).
"""

from __future__ import annotations

import numpy as np

from planar_biped.collocation import mesh
from planar_biped.model.dynamics import flight_dynamics, stance_dynamics
from planar_biped.model.robot import Robot

EFFORT_BAND = 1e-3  # a torque within this fraction of its effort limit is "at the limit"


def stance_samples(
    robot: Robot, values: dict, prefix: str, times: np.ndarray, fractions: np.ndarray
) -> dict:
    """q, v, a (n, 7), u (n, 4) [N m], F (n, 2) [N], the swing foot (n, 2) [m], du/dt
    (n, 4) [N m/s], and the interpolants' own dq_s/dt, v_s and dv_s/dt (n, 5) of a stance
    phase on the mesh
    ``fractions`` at times [s] from its start (foot 0 at the origin)."""
    T = float(values[f"{prefix}_duration"])
    tau = np.asarray(times, dtype=float) / T
    q_s, dq = mesh.cubic(values[f"{prefix}_q"], values[f"{prefix}_v"], T, tau, fractions)
    v_s, dv = mesh.cubic(values[f"{prefix}_v"], values[f"{prefix}_a"], T, tau, fractions)
    u, slope = mesh.quadratic(values[f"{prefix}_u"], T, tau, fractions)
    u = np.clip(u, -robot.effort_limits, robot.effort_limits)  # the actuator saturates
    n = len(tau)
    out = {k: np.zeros((n, w)) for k, w in (("q", 7), ("v", 7), ("a", 7), ("F", 2), ("swing", 2))}
    for k in range(n):
        q = np.concatenate([[0.0, 0.0], q_s[k]])
        q[:2] = -robot.foot_position(q, 0)
        J = robot.foot_jacobian(q, 0)
        v = np.concatenate([-J[:, 2:] @ v_s[k], v_s[k]])
        a, F = stance_dynamics(robot, q, v, u[k])
        out["q"][k], out["v"][k], out["a"][k], out["F"][k] = q, v, a, F
        out["swing"][k] = robot.foot_position(q, 1)
    out["u"] = u
    out["u_rate"] = slope
    out["dq_s"], out["v_s"], out["dv_s"] = dq, v_s, dv
    return out


def flight_samples(
    robot: Robot, values: dict, prefix: str, times: np.ndarray, fractions: np.ndarray
) -> dict:
    """The samples of :func:`stance_samples` for a flight phase (the free 7-DOF model, its
    q, v the interpolants, a = the URDF's free dynamics at (q, v, u), F = 0; ``swing`` is
    foot 1)."""
    T = float(values[f"{prefix}_duration"])
    tau = np.asarray(times, dtype=float) / T
    q, dq = mesh.cubic(values[f"{prefix}_q"], values[f"{prefix}_v"], T, tau, fractions)
    v, dv = mesh.cubic(values[f"{prefix}_v"], values[f"{prefix}_a"], T, tau, fractions)
    u, slope = mesh.quadratic(values[f"{prefix}_u"], T, tau, fractions)
    u = np.clip(u, -robot.effort_limits, robot.effort_limits)  # the actuator saturates
    a = np.array([flight_dynamics(robot, q[k], v[k], u[k]) for k in range(len(tau))])
    swing = np.array([robot.foot_position(qk, 1) for qk in q])
    return {"q": q, "v": v, "a": a, "F": np.zeros((len(tau), 2)), "swing": swing, "u": u,
            "u_rate": slope, "dq_s": dq, "v_s": v, "dv_s": dv}  # fmt: skip


def effort_time(robot: Robot, t: np.ndarray, u: np.ndarray) -> dict[str, float]:
    """Per joint, the time [s] its torque sits within :data:`EFFORT_BAND` of its effort limit
    (trapezoid on the samples)."""
    out = {}
    for k, name in enumerate(robot.joint_names):
        limit = robot.effort_limits[k]
        at = (np.abs(u[:, k]) >= (1 - EFFORT_BAND) * limit).astype(float)
        out[name] = float(np.trapezoid(at, t)) if np.isfinite(limit) else 0.0
    return out


def theta_of(robot: Robot, q: np.ndarray) -> np.ndarray:
    """The stance phase variable theta = pitch + c_b . q_b [rad] of samples q (n, 7)."""
    from planar_biped.hzd.phase import phase_weights

    return q[:, 2] + q[:, 3:] @ phase_weights(robot)
