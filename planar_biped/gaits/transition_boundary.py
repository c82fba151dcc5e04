"""Where a walk-run transition starts and ends: the boundary states read from its two orbits.

Stance leg 0, its foot at the origin; angles in rad, the phase variable theta = pitch +
c_b . qb, joint directions dq_b/dtheta (per rad of theta) or joint rates dq_b/dt [rad/s],
angular momenta about the stance foot [kg m^2/s] (y component). The start is the source
orbit's post-impact state (Westervelt et al. 2007, Thm. 6.2: its configuration fixes alpha_0
and theta+, its velocity direction alpha_1); the end is the target orbit's pre-impact
(walking) or touchdown (running) state. Any Bézier degree of either orbit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planar_biped.gait import Gait


@dataclass(frozen=True)
class Boundary:
    """Where a transition starts (``start_*``) and ends (``end_*``), read from the two orbits.

    Start (post-impact state of the source orbit, stance leg 0, foot at the origin):
    ``alpha_0`` (4) joints [rad], ``theta_plus`` [rad], ``direction`` (4) dq_b/dtheta and
    ``L_plus`` [kg m^2/s] about the stance foot. End, walking target: its pre-impact joints
    ``alpha_end`` (4), ``theta_minus``, end direction dq_b/dtheta (4) and ``L_minus``;
    running target: its touchdown joints ``alpha_end`` (4), joint rates dq_b/dt (4) [rad/s]
    as ``direction``, pitch [rad] as ``theta_minus`` and (x_dot, z_dot, pitch_dot) as
    ``base_velocity`` [m/s, rad/s]; ``L_minus`` is unused (0).
    """

    alpha_0: np.ndarray
    theta_plus: float
    direction_0: np.ndarray
    L_plus: float
    alpha_end: np.ndarray
    theta_minus: float
    direction_end: np.ndarray
    L_minus: float
    base_velocity: np.ndarray

    @classmethod
    def between(cls, source: Gait, target: Gait) -> Boundary:
        s, t = source.parameters, target.parameters
        alpha = np.asarray(s["alpha"], dtype=float)
        M = alpha.shape[1] - 1
        span = float(s["theta_minus"]) - float(s["theta_plus"])
        L_plus = float(s["L_plus"]) if source.gait == "running" else s["delta"] * s["L_minus"]
        start = {
            "alpha_0": alpha[:, 0],
            "theta_plus": float(s["theta_plus"]),
            "direction_0": M * (alpha[:, 1] - alpha[:, 0]) / span,
            "L_plus": float(L_plus),
        }
        if target.gait == "walking":
            a = np.asarray(t["alpha"], dtype=float)
            M_t = a.shape[1] - 1
            span_t = float(t["theta_minus"]) - float(t["theta_plus"])
            end = {
                "alpha_end": a[:, -1],
                "theta_minus": float(t["theta_minus"]),
                "direction_end": M_t * (a[:, -1] - a[:, -2]) / span_t,
                "L_minus": float(t["L_minus"]),
                "base_velocity": np.zeros(3),
            }
        else:
            a = np.asarray(t["alpha_flight"], dtype=float)
            M_f, T_f = a.shape[1] - 1, float(t["flight_duration"])
            q_td, v_td = target.trajectory.q[-1], target.trajectory.v[-1]
            end = {
                "alpha_end": a[:, -1],
                "theta_minus": float(q_td[2]),
                "direction_end": M_f * (a[:, -1] - a[:, -2]) / T_f,
                "L_minus": 0.0,
                "base_velocity": np.asarray(v_td[:3], dtype=float),
            }
        return cls(**start, **end)

    def values(self) -> dict[str, float]:
        """The NLP parameters named as in :class:`TransitionProblem`."""
        out = {"theta_plus": self.theta_plus, "L_plus": self.L_plus}
        out.update(theta_minus=self.theta_minus, L_minus=self.L_minus)
        for name in ("alpha_0", "direction_0", "alpha_end", "direction_end", "base_velocity"):
            for i, x in enumerate(np.ravel(getattr(self, name))):
                out[f"{name}[{i}]"] = float(x)
        return out
