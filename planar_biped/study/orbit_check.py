"""A gait file's ``parameters`` against its own samples: the orbit rebuilt and resampled.

A gait file holds its orbit twice: the ``parameters`` that define it (Bézier points, theta+,
theta-, the momenta; :mod:`planar_biped.hzd.orbits`) and the ``trajectory`` sampled from them.
:class:`OrbitCheck` rebuilds the orbit from the parameters the way the optimizer sampled it
(the stance zero dynamics followed in time from L+ to theta-, :func:`~planar_biped.gaits.
stance.stance_in_time`; running's flight from lift-off, :func:`~planar_biped.gaits.flight.
flight_samples`), samples it at the file's own times and compares: the stance and flight
durations [s], then q [m, rad] and v [m/s, rad/s] at every sample (world frame, stance foot
of leg 0 at the origin, ``coordinates`` order), then the parameters that the sampling does not
use (L-, and for running theta_dot-, L_com and delta) against the samples. Parameters that
were edited, shifted, nested, non-finite or of the wrong shape give a one-line reason, never
an exception: a sweep recomputes such a file instead of reusing it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planar_biped.gait import Gait
from planar_biped.gaits.flight import flight_samples
from planar_biped.gaits.stance import stance_in_time, stance_samples
from planar_biped.hzd.orbits import RunningOrbit, orbit_from_parameters
from planar_biped.hzd.phase import phase_weights
from planar_biped.hzd.zero_dynamics import FlightZeroDynamics, StanceZeroDynamics
from planar_biped.model.functions import RobotFunctions
from planar_biped.model.robot import Robot
from planar_biped.study.executor import interrupt_in

# The file's samples are the same formulas at the same times, so an intact file agrees to
# rounding (about 1e-13 in q and v); a time integration of older code would differ by its
# quadrature error (about 1e-7). An edited parameter moves the samples by its own size
# (alpha shifted by 0.05 rad: 0.05 rad).
Q_TOLERANCE = 1e-5  # [m, rad] rebuilt q against the file's
V_TOLERANCE = 1e-4  # [relative to the largest |v| of the file] rebuilt v against the file's
TIME_TOLERANCE = 1e-6  # [relative] rebuilt stance and flight durations against the file's
DERIVED_TOLERANCE = 1e-6  # [relative] L-, theta_dot-, L_com, delta against the samples (1e-11)


class OrbitCheck:
    """Rebuilds the orbit of a robot's gait files from their parameters (see the module
    docstring); the zero dynamics of each Bézier degree are built once."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._functions: RobotFunctions | None = None
        self._stance: dict[int, StanceZeroDynamics] = {}
        self._flight: dict[int, FlightZeroDynamics] = {}

    def _zero_dynamics(self, kind: type, cache: dict, degree: int):
        if degree not in cache:
            if self._functions is None:
                self._functions = RobotFunctions(self.robot)
            cache[degree] = kind(self._functions, degree)
        return cache[degree]

    def mismatch(self, gait: Gait) -> str:
        """Why the gait's parameters do not rebuild its samples ("" when they do)."""
        try:
            return self._mismatch(gait)
        except Exception as exc:  # whatever a corrupt orbit makes fail: recompute it
            stop = interrupt_in(exc)
            if stop is not None:
                raise stop from None
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            return f"its parameters do not rebuild an orbit ({type(exc).__name__}: {first})"

    def _mismatch(self, gait: Gait) -> str:
        orbit = orbit_from_parameters(gait.gait, gait.parameters)
        why = _malformed(orbit, gait.parameters)
        if why:
            return f"its parameters are malformed: {why}"
        traj = gait.trajectory
        t = np.asarray(traj.t, dtype=float)
        stance = np.array([p == "stance" for p in traj.phase])
        zd = self._zero_dynamics(StanceZeroDynamics, self._stance, orbit.alpha.shape[1] - 1)
        args = (zd, orbit.alpha, orbit.theta_plus, orbit.theta_minus)
        running = isinstance(orbit, RunningOrbit)
        L_plus = orbit.L_plus if running else orbit.delta * orbit.L_minus
        T_s, clock = stance_in_time(*args, L_plus)
        if T_s is None:
            return "the stance of its parameters does not reach theta- (theta_dot vanishes)"
        stated = float(t[stance][-1]) if stance.any() else 0.0
        if not math.isclose(stated, T_s, rel_tol=TIME_TOLERANCE):
            return f"its stance lasts {stated:.6g} s, its parameters give {T_s:.6g} s"
        parts = [stance_samples(*args, clock, t[stance])]
        if running:
            T_f = orbit.flight_duration
            if not math.isclose(float(t[-1]) - T_s, T_f, rel_tol=TIME_TOLERANCE):
                return f"its flight lasts {float(t[-1]) - T_s:.6g} s, its parameters {T_f:.6g} s"
            fz = self._zero_dynamics(
                FlightZeroDynamics, self._flight, orbit.alpha_flight.shape[1] - 1
            )
            q_lo, v_lo = parts[0]["q"][-1], parts[0]["v"][-1]
            com0, vcom0 = self.robot.com(q_lo), self.robot.com_velocity(q_lo, v_lo)
            parts.append(flight_samples(fz, orbit, q_lo, com0, vcom0, (t[~stance] - T_s) / T_f))
        return _sample_mismatch(traj.q, traj.v, parts) or self._derived(orbit, parts)

    def _derived(self, orbit: Any, parts: list[dict]) -> str:
        """Why a parameter that the sampling does not use disagrees with the rebuilt samples
        ("" when none does): L- [kg m^2/s] about the stance foot at the stance's end, and for
        running theta_dot- [rad/s] there, L_com [kg m^2/s] about the centre of mass in
        flight, and delta = L+ / L-."""
        robot = self.robot
        q, v = parts[0]["q"][-1], parts[0]["v"][-1]
        found = {"L_minus": robot.angular_momentum(q, v, robot.foot_position(q, 0))}
        if isinstance(orbit, RunningOrbit):
            found["theta_dot_minus"] = float(v[2] + phase_weights(robot) @ v[3:])
            found["L_com"] = robot.angular_momentum(q, v, robot.com(q))
            found["delta"] = orbit.L_plus / found["L_minus"]
        for name, value in found.items():
            stated = float(getattr(orbit, name))
            if not math.isclose(stated, value, rel_tol=DERIVED_TOLERANCE, abs_tol=1e-12):
                return f"its {name} {stated:.6g} does not match its samples ({value:.6g})"
        return ""


def _malformed(orbit: Any, parameters: dict) -> str:
    """What makes an orbit unusable before any evaluation ("" when nothing does): Bézier
    points not 4 x (degree + 1) for the degree the file records, a number that is not finite,
    a flight that does not last."""
    degree = int(parameters.get("degree", orbit.alpha.shape[-1] - 1))
    expected = {"alpha": (4, degree + 1)}
    if isinstance(orbit, RunningOrbit):
        flight_degree = int(parameters.get("flight_degree", orbit.alpha_flight.shape[-1] - 1))
        expected["alpha_flight"] = (4, flight_degree + 1)
    for name, shape in expected.items():
        value = getattr(orbit, name)
        if value.shape != shape:
            return f"{name} has shape {list(value.shape)}, not {list(shape)}"
    for name, value in orbit.to_dict().items():
        if name != "phase_variable" and not np.all(np.isfinite(np.asarray(value, dtype=float))):
            return f"{name} is not finite"
    if isinstance(orbit, RunningOrbit) and not orbit.flight_duration > 0:
        return f"flight_duration {orbit.flight_duration:g} s is not positive"
    return ""


def _sample_mismatch(q: np.ndarray, v: np.ndarray, parts: list[dict]) -> str:
    """Why the rebuilt samples (the phases' dicts, in order) differ from the file's q and v."""
    q_rebuilt = np.vstack([p["q"] for p in parts])
    v_rebuilt = np.vstack([p["v"] for p in parts])
    if q_rebuilt.shape != np.shape(q) or v_rebuilt.shape != np.shape(v):
        return "its samples do not match the phases of its parameters"
    dq = float(np.abs(q_rebuilt - q).max())
    scale = max(float(np.abs(v).max()), 1.0)
    dv = float(np.abs(v_rebuilt - v).max()) / scale
    if not dq <= Q_TOLERANCE:
        return f"its samples are {dq:.3g} (m, rad) from the orbit of its parameters"
    if not dv <= V_TOLERANCE:
        return f"its velocities are {dv:.3g} (relative) from the orbit of its parameters"
    return ""
