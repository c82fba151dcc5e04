"""A replay's frames: a gait's one step tiled into consecutive steps at a fixed frame rate.

Frames and units: world x forward, z up; positions [m], times [s], forces [N]. Step k is the
stored step with the legs' roles swapped when k is odd, shifted by k step lengths in x and k
step durations in time; :func:`frame_status` is what the replay page shows per frame.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from planar_biped.errors import BadInput

if TYPE_CHECKING:
    from planar_biped.gait import Gait
    from planar_biped.model.robot import Robot


class Frames(NamedTuple):
    """A replay resampled at a fixed frame rate; unpacks as ``t, q, stance_foot, grf``.

    ``t`` (n,) gait time [s] of each frame; ``q`` (n, 7) configurations ``[x, z, pitch,
    joints]`` ([m], [rad]); ``stance_foot`` (n, 2) world (x, z) of the stance foot [m], NaN in
    flight; ``grf`` (n, 2) ground reaction force (F_x, F_z) on the stance foot [N], world
    frame, zero in flight.
    """

    t: np.ndarray
    q: np.ndarray
    stance_foot: np.ndarray
    grf: np.ndarray


def steps_of(
    gait: Gait,
    steps: int,
    *,
    fps: float = 30.0,
    slowdown: float = 1.0,
    robot: Robot | None = None,
) -> Frames:
    """Tile the gait's one step into ``steps`` consecutive steps, resampled at ``fps``.

    Step k (k = 0 .. steps-1) is the stored step with the legs' roles swapped when k is odd
    (``robot.swap_legs`` on q: hips and knees exchanged), shifted by ``k * step_length`` in x
    and by ``k * step_duration`` in time (``gait.metrics``, [m] and [s]). Frame i shows the gait
    at time ``t_i = i / (fps * slowdown)`` [s], so played at ``fps`` frames per second the
    replay runs ``slowdown`` times slower than real time (1: real time). The frames cover
    ``[0, steps * step_duration]`` with both ends: ``round(steps * step_duration * fps *
    slowdown) + 1`` frames. q and the force are interpolated linearly between the samples.

    The stance leg of step k is ``(trajectory.stance_leg + k) % 2``; its foot position comes
    from the forward kinematics of the tiled q.
    """
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 1:
        raise BadInput(f"steps must be a whole number >= 1, got {steps!r}")
    for name, value in (("fps", fps), ("slowdown", slowdown)):
        if not np.isfinite(value) or value <= 0.0:
            raise BadInput(f"{name} must be a positive number, got {value!r}")
    step_length = float(gait.metrics["step_length"])
    step_duration = float(gait.metrics["step_duration"])
    if not np.isfinite(step_length) or not np.isfinite(step_duration) or step_duration <= 0.0:
        raise BadInput(
            f"gait metrics step_length={step_length!r} m, step_duration={step_duration!r} s "
            "cannot be replayed (need finite values and a positive duration)"
        )
    if robot is None:
        from planar_biped.gait import robot_of

        robot = robot_of(gait)
    traj = gait.trajectory
    t_sample = traj.t - traj.t[0]
    stance_sample = traj.stance.astype(float)

    n = int(np.rint(steps * step_duration * fps * slowdown)) + 1
    t = np.arange(n) / (fps * slowdown)
    k = np.minimum((t / step_duration + 1e-9).astype(int), steps - 1)
    tau = t - k * step_duration  # time within the step [s]

    q_one = np.column_stack([np.interp(tau, t_sample, traj.q[:, j]) for j in range(7)])
    grf = np.column_stack([np.interp(tau, t_sample, traj.grf[:, j]) for j in range(2)])
    in_stance = np.interp(tau, t_sample, stance_sample) >= 0.5

    q = q_one.copy()
    odd = k % 2 == 1
    if np.any(odd):
        q[odd] = (robot.swap_matrix @ q_one[odd].T).T
    q[:, 0] += k * step_length

    stance_foot = np.full((n, 2), np.nan)
    for i in range(n):
        if in_stance[i]:
            stance_foot[i] = robot.foot_position(q[i], (traj.stance_leg + int(k[i])) % 2)
    grf[~in_stance] = 0.0
    return Frames(t=t, q=q, stance_foot=stance_foot, grf=grf)


def frame_status(
    gait: Gait, frames: Frames, steps: int, fps: float, slowdown: float
) -> dict[str, Any]:
    """What the replay page shows per frame of :func:`steps_of`: time t [s], step, phase, speed.

    ``step`` counts from 1 to ``steps``; ``phase`` is "stance leg 0" / "stance leg 1" or
    "flight"; ``vx`` is the base's forward speed [m/s] (finite differences of the frames' x).
    """
    duration = float(gait.metrics["step_duration"])
    k = np.minimum((frames.t / duration + 1e-9).astype(int), steps - 1)
    leg = (gait.trajectory.stance_leg + k) % 2
    flying = ~np.all(np.isfinite(frames.stance_foot), axis=1)
    phase = ["flight" if f else f"stance leg {int(g)}" for f, g in zip(flying, leg, strict=True)]
    vx = np.gradient(frames.q[:, 0], frames.t) if len(frames.t) > 1 else np.zeros(1)
    return {
        "fps": fps,
        "t": np.round(frames.t, 4).tolist(),
        "step": (k + 1).tolist(),
        "steps": steps,
        "phase": phase,
        "vx": np.round(vx, 3).tolist(),
        "speed": float(gait.speed),
        "slowdown": slowdown,
    }
