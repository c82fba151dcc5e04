"""Initial points of the collocation NLPs: a sampled gait (a Bézier optimum at the same speed,
or a coarser collocation gait) read at the mesh's points.

A gait file's trajectory (t, q, v, a, u, grf) is interpolated linearly onto the points' times
(the stance's duration is the gait's step time); the slacks start at the electric power
there, max(c_P u^2 + u qdot, 0) (eq. 6), plus a small margin.
"""

from __future__ import annotations

import numpy as np

from planar_biped.collocation import mesh
from planar_biped.gait import Gait
from planar_biped.hzd.bezier import fit_bezier


def _at(t: np.ndarray, y: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Columns of y (samples x n) at times, linearly: (n, len(times))."""
    return np.stack([np.interp(times, t, y[:, k]) for k in range(y.shape[1])])


def stance_values(problem, gait: Gait, c_P: float) -> dict[str, np.ndarray]:
    """The walking stance's variables from a walking gait's samples (named as the NLP's)."""
    traj = gait.trajectory
    phase = problem.phases[0]
    duration = float(traj.t[-1] - traj.t[0])
    times = traj.t[0] + mesh.phase_of_points(phase.fractions) * duration
    q, v, a = (_at(traj.t, x, times)[2:] for x in (traj.q, traj.v, traj.a))
    u = _at(traj.t, traj.u, times)
    F = _at(traj.t, traj.grf, times)
    power = np.maximum(c_P * u**2 + u * v[1:], 0.0)
    margin = 1e-3 * phase.power_unit
    return {
        "stance_q": q,
        "stance_v": v,
        "stance_a": a,
        "stance_u": u,
        "stance_F": F,
        "stance_slack": power + margin,
        "stance_duration": duration,
    }


def virtual_alpha(gait: Gait, degree: int, c_b: np.ndarray) -> np.ndarray:
    """Bézier coefficients (4 x (degree + 1)) [rad] of a walking gait's joints in
    s = (theta - theta+) / (theta- - theta+), theta = pitch + c_b . q_b: its own when of
    that degree, else fitted."""
    alpha = np.asarray(gait.parameters.get("alpha", []), dtype=float)
    if alpha.shape == (4, degree + 1):
        return alpha
    q = gait.trajectory.q
    theta = q[:, 2] + q[:, 3:] @ c_b
    s = (theta - theta[0]) / (theta[-1] - theta[0])
    return fit_bezier(q[:, 3:].T, s, degree)


def guess_from_gait(problem, gait: Gait, c_P: float) -> np.ndarray:
    """The NLP's variable vector from a sampled gait of the same kind."""
    values = stance_values(problem, gait, c_P)
    if problem.options.virtual_degree is not None:
        values["virtual_alpha"] = virtual_alpha(gait, problem.options.virtual_degree, problem.c_b)
    return problem.nlp.pack(values)
