"""Initial points of the collocation NLPs: a sampled gait (a Bézier optimum at the same speed,
or a coarser collocation gait) read at the mesh's points.

A gait file's trajectory (t, q, v, a, u, grf) is interpolated linearly onto each phase's
points' times (a phase's duration is its samples' span); the slacks start at the electric
power there, max(c_P u^2 + u qdot, 0) (eq. 6), plus a small margin.
"""

from __future__ import annotations

import numpy as np

from planar_biped.collocation import mesh
from planar_biped.gait import Gait
from planar_biped.hzd.bezier import fit_bezier


def _at(t: np.ndarray, y: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Columns of y (samples x n) at times, linearly: (n, len(times))."""
    return np.stack([np.interp(times, t, y[:, k]) for k in range(y.shape[1])])


def phase_values(problem, gait: Gait, c_P: float) -> dict[str, np.ndarray]:
    """Every phase's variables from a gait's samples of the same kind (named as the NLP's):
    the stance from its "stance" samples (minimal coordinates), the flight from its "flight"
    samples, each phase's duration its samples' span."""
    traj = gait.trajectory
    labels = np.asarray(traj.phase)
    out: dict[str, np.ndarray] = {}
    for phase in problem.phases:
        rows = np.flatnonzero(labels == phase.kind)
        if phase.kind == "flight":  # from the lift-off (the last stance sample) on
            rows = np.concatenate([[rows[0] - 1], rows])
        t = traj.t[rows]
        duration = float(t[-1] - t[0])
        times = t[0] + mesh.phase_of_points(phase.fractions) * duration
        first = 2 if phase.stance else 0
        q, v, a = (_at(t, x[rows], times)[first:] for x in (traj.q, traj.v, traj.a))
        u = _at(t, traj.u[rows], times)
        p = phase.name
        out.update({f"{p}_q": q, f"{p}_v": v, f"{p}_a": a, f"{p}_u": u,
                    f"{p}_duration": duration})  # fmt: skip
        if phase.stance:
            out[f"{p}_F"] = _at(t, traj.grf[rows], times)
        power = np.maximum(c_P * u**2 + u * v[phase.joint_rows], 0.0)
        out[f"{p}_slack"] = power + 1e-3 * phase.power_unit
    return out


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
    values = phase_values(problem, gait, c_P)
    if problem.options.virtual_degree is not None:
        values["virtual_alpha"] = virtual_alpha(gait, problem.options.virtual_degree, problem.c_b)
    return problem.nlp.pack(values)
