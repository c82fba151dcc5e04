"""Which finished gait files a sweep started again over its folder reuses.

A gait file is reused only when it is a converged gait of the same robot (URDF sha256), gait,
speed [m/s], c_P [W/(N m)^2], mu and NLP settings (:func:`nlp_fields`), and it is consistent
with itself:

- its metrics agree with its own samples (:func:`verify_gait`: step duration and length,
  cot, w_stat, peak torque), so an edited number is caught;
- its parameters rebuild its samples (:class:`~planar_biped.study.orbit_check.OrbitCheck`:
  the orbit resampled at the file's times), so an edited, shifted or malformed orbit is
  caught.

Any other file at a task's name is recomputed, with the reason in one line.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from planar_biped.defaults import DEFAULT_SETTINGS, ProblemSettings
from planar_biped.errors import GaitFileError
from planar_biped.gait import Gait, load_gait
from planar_biped.metrics import energy_metrics
from planar_biped.model.robot import Robot
from planar_biped.study.executor import Task
from planar_biped.study.orbit_check import OrbitCheck

RECHECK_TOLERANCE = 5e-3  # relative: a file's metrics against its own samples (301 vs 4001)


def nlp_fields(gait: str | None) -> list[str]:
    """The :class:`ProblemSettings` fields that make a gait's NLP: walking has no flight, so
    its files record no shortest flight nor flight degree, and every ``min_flight`` and
    ``flight_degree`` gives the same walking gait."""
    names = [f.name for f in dataclasses.fields(ProblemSettings)]
    flight = ("min_flight", "flight_degree")
    return [k for k in names if not (gait == "walking" and k in flight)]


def settings_of(gait: Gait) -> ProblemSettings:
    """The NLP settings a gait file records (older files: the defaults of their day).

    Raises ValueError, TypeError or OverflowError for a setting that is not a number."""
    p = gait.parameters
    return ProblemSettings(
        int(p.get("degree", DEFAULT_SETTINGS.degree)),
        int(p.get("nodes", DEFAULT_SETTINGS.nodes)),
        float(p.get("clearance", -1.0)),  # files before the zero-slope clearance: recompute
        float(p.get("min_flight", DEFAULT_SETTINGS.min_flight)),
        int(p.get("flight_degree", DEFAULT_SETTINGS.flight_degree)),
        None if p.get("max_torque_rate") is None else float(p["max_torque_rate"]),
        float(p.get("braking_cost", 0.0)),
        None if p.get("max_eigenvalue") is None else float(p["max_eigenvalue"]),
    )


def peak_torque(t: np.ndarray, u: np.ndarray, phase: Sequence[str]) -> float:
    """The largest |u| [N m] of sampled torques, a phase's start included.

    A file samples a phase that follows another from its second instant on (running's flight
    after lift-off: the lift-off instant is the stance's last sample). The torque jumps
    there, and the flight's torque at that instant is often the step's peak (the legs
    accelerate hardest), so it is extrapolated linearly from the phase's first two samples
    (running at 1.5 m/s: 534.76 N m, as the optimizer's dense samples; the file's alone: 524.56).
    """
    peak = float(abs(u).max())
    for i in range(1, len(t) - 1):
        if phase[i] != phase[i - 1]:
            back = (t[i] - t[i - 1]) / (t[i + 1] - t[i])
            peak = max(peak, float(abs(u[i] + back * (u[i] - u[i + 1])).max()))
    return peak


def verify_gait(gait: Gait, robot: Robot) -> str:
    """Why a gait file's metrics disagree with its own samples ("" when they agree).

    Recomputed from the trajectory: the step duration [s] and length [m] (the swing foot at
    the end from the stance foot at the start), the cost of transport and w_stat (eq. 6, 7)
    by :func:`~planar_biped.metrics.energy_metrics`, and the largest torque [N m]. The file's
    301 samples against the optimizer's 4001 agree to about 1e-4; an edited number does not.
    """
    traj = gait.trajectory
    t, q, v, u = traj.t, traj.q, traj.v, traj.u
    m = gait.metrics
    try:
        length = float(robot.foot_position(q[-1], 1)[0] - robot.foot_position(q[0], 0)[0])
        weight = robot.mass * robot.gravity_acceleration
        energy = energy_metrics(t, u, v[:, 3:], c_P=gait.c_P, weight_times_length=weight * length)
        found = {
            "step_duration": float(t[-1] - t[0]),
            "step_length": length,
            "cot": energy["cot"],
            "w_stat": energy["w_stat"],
            "u_max": peak_torque(t, u, traj.phase),
        }
    except (ValueError, IndexError, FloatingPointError) as exc:
        return f"its samples cannot be evaluated ({exc})"
    for key, value in found.items():
        stated = float(m[key])
        scale = max(abs(value), abs(m["cot"]) if key == "w_stat" else 0.0, 1e-12)
        if not abs(stated - value) <= RECHECK_TOLERANCE * scale:
            return f"its {key} {stated:.6g} does not match its samples ({value:.6g})"
    return ""


def _same_task(gait: Gait, settings: ProblemSettings, task: Task, robot: Robot) -> bool:
    """The file (its NLP ``settings``) is a converged gait of this task's robot, gait, speed,
    c_P, mu and NLP."""
    return (
        gait.converged
        and gait.gait == task.gait
        and gait.robot["urdf_sha256"] == robot.urdf_sha256
        and math.isclose(gait.speed, task.speed, rel_tol=1e-9)
        and math.isclose(gait.c_P, task.c_P, rel_tol=1e-12, abs_tol=0.0)
        and math.isclose(gait.mu, task.mu)
        and all(getattr(settings, k) == getattr(task.settings, k) for k in nlp_fields(gait.gait))
    )


def reusable(path: Path, task: Task, robot: Robot, orbits: OrbitCheck) -> tuple[Gait | None, str]:
    """The finished gait of a task in the folder, if it is one of this robot and options and
    consistent with itself (see the module docstring); else None and why a file there is not
    reused ("" for no file, or a file of other options)."""
    if not path.is_file():
        return None, ""
    try:
        gait = load_gait(path)
    except GaitFileError as exc:
        return None, f"unreadable ({exc})"
    try:
        settings = settings_of(gait)
    except (ValueError, TypeError, OverflowError) as exc:
        return None, f"its NLP settings are malformed ({exc})"
    if not _same_task(gait, settings, task, robot):
        return None, ""
    mismatch = verify_gait(gait, robot) or orbits.mismatch(gait)
    return (None, mismatch) if mismatch else (gait, "")
