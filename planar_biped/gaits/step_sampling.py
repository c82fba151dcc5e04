"""One sampled step of a periodic gait or of a transition: the stance in time, the flight after
it, the metrics of the step and its file samples.

Shared by :mod:`~planar_biped.gaits.walking`, :mod:`~planar_biped.gaits.running` and
:mod:`~planar_biped.gaits.transition_sampling`. Stance leg 0, its foot at the origin (world
frame: x forward, z up, m); time t [s] from the step's start (just after the touchdown that
began it); the metrics are eq. (6) and (7) of the paper on dense samples
(:func:`~planar_biped.metrics.energy_metrics`), w_imp and delta from the touchdown impact
computed by Pinocchio (:mod:`planar_biped.model.impact`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from planar_biped.gaits.flight import flight_samples
from planar_biped.gaits.stance import FORCE_TOLERANCE, stance_samples
from planar_biped.metrics import energy_metrics
from planar_biped.nlp.assemble import (
    DENSE_SAMPLES,
    FILE_SAMPLES,
    MIN_FLIGHT_SAMPLES,
    impact_metrics,
    torques,
    trajectory_of,
)

if TYPE_CHECKING:
    from planar_biped.gait import Trajectory
    from planar_biped.hzd.clock import PhaseClock
    from planar_biped.hzd.zero_dynamics import FlightZeroDynamics
    from planar_biped.model.impact import Impact
    from planar_biped.model.robot import Robot

FLIGHT_SHARE_UNKNOWN = 0.5  # the flight's share of a failed point's file samples (T_f / T NaN)


def lift_off(stance: dict) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) at the last sample of a sampled stance: the state at lift-off (or impact)."""
    return stance["q"][-1], stance["v"][-1]


def flight_after(fz: FlightZeroDynamics, arc, state: tuple, s_f: np.ndarray) -> dict:
    """The flight of ``arc`` (``alpha_flight``, ``flight_duration``, ``L_com``) from the
    lift-off ``state`` (q, v), at flight phases ``s_f`` in [0, 1]."""
    robot = fz.robot
    q_lo, v_lo = state
    com0, vcom0 = robot.com(q_lo), robot.com_velocity(q_lo, v_lo)
    return flight_samples(fz, arc, q_lo, com0, vcom0, s_f)


def dense_flight(fz: FlightZeroDynamics, arc, stance: dict) -> tuple[np.ndarray, dict]:
    """(s_f, samples) of the flight after ``stance`` on DENSE_SAMPLES // 2 phases s_f."""
    s_f = np.linspace(0.0, 1.0, DENSE_SAMPLES // 2)
    return s_f, flight_after(fz, arc, lift_off(stance), s_f)


def lift_off_check(stance: dict, robot: Robot) -> list[str]:
    """The dense check that the normal force vanishes at lift-off (the stance's last sample)."""
    F_z = stance["F"][-1, 1]
    if abs(F_z) > FORCE_TOLERANCE * robot.mass * robot.gravity_acceleration:
        return [f"dense check: F_z = {F_z:.3g} N at lift-off, not 0"]
    return []


def step_metrics(
    robot: Robot,
    parts: list[tuple[np.ndarray, dict]],
    c_P: float,
    touchdown: tuple[np.ndarray, np.ndarray, Impact],
    step_length: float,
    durations: tuple[float, float],
) -> dict:
    """The metrics of one step: cot, w_stat, ... (eqs. 6, 7) over its phases ``parts`` ((t,
    samples) in order), u_max, w_imp and delta of the ``touchdown`` (q-, v-, its impact) that
    ends it, with L- about the stance foot at the stance's end (the first part's last
    sample), the step length [m] and (stance, flight) durations [s]."""
    weight_length = robot.mass * robot.gravity_acceleration * step_length
    energy = [
        energy_metrics(t, p["u"], p["v"][:, 3:], c_P=c_P, weight_times_length=weight_length)
        for t, p in parts
    ]
    metrics = {key: sum(e[key] for e in energy) for key in energy[0]}
    metrics.update(torques(robot, np.vstack([p["u"] for _, p in parts])))
    q_lo, v_lo = lift_off(parts[0][1])
    L_minus = robot.angular_momentum(q_lo, v_lo, robot.foot_position(q_lo, 0))
    metrics.update(impact_metrics(robot, *touchdown, weight_length, L_minus))
    T_s, T_f = durations
    duration = T_s + T_f
    metrics.update(
        step_length=step_length,
        step_duration=duration,
        step_frequency=1.0 / duration,
        stance_duration=T_s,
        flight_duration=T_f,
    )
    return metrics


def file_trajectory(
    robot: Robot, args: tuple, clock: PhaseClock, T_s: float, flight=None
) -> Trajectory:
    """FILE_SAMPLES samples of the step, each phase uniform in time: the stance (``args`` =
    (zero dynamics, alpha, theta+, theta-), its ``clock`` and duration T_s [s]) up to
    lift-off, then with ``flight`` = (zero dynamics, arc, lift-off state (q, v)) at least
    MIN_FLIGHT_SAMPLES after it (a short flight still resolves its derivatives)."""
    if flight is None:
        t = np.linspace(0.0, T_s, FILE_SAMPLES)
        return trajectory_of(robot, t, ["stance"] * FILE_SAMPLES, [stance_samples(*args, clock, t)])
    fz, arc, state = flight
    T_f = arc.flight_duration
    share = T_f / (T_s + T_f)
    share = share if np.isfinite(share) else FLIGHT_SHARE_UNKNOWN
    n_flight = max(MIN_FLIGHT_SAMPLES, round(FILE_SAMPLES * share))
    n_flight = min(n_flight, FILE_SAMPLES - MIN_FLIGHT_SAMPLES)  # the stance keeps samples
    t_stance = np.linspace(0.0, T_s, FILE_SAMPLES - n_flight)
    s_flight = np.linspace(0.0, 1.0, n_flight + 1)[1:]
    parts = [stance_samples(*args, clock, t_stance), flight_after(fz, arc, state, s_flight)]
    t = np.concatenate([t_stance, T_s + T_f * s_flight])
    phase = ["stance"] * len(t_stance) + ["flight"] * n_flight
    return trajectory_of(robot, t, phase, parts)
