"""How much a gait brakes, measured on its file's samples (the convergence study's question:
how much of a lower cot is bought with braking, which eq. 6's max(P, 0) leaves free).

P_i = c_P u_i^2 + u_i qdot_i [W] is joint i's electric power (eq. 6's integrand before the
max); braking is P_i < 0, power the motor would return and eq. 6 does not pay back.
"""

from __future__ import annotations

import numpy as np

HARD_BRAKING = 0.5  # "hard": |u_i| at least this share of the gait's peak torque
GRAVITY = 9.81  # [m/s^2] the models' gravity


def phases(gait) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(t [s], u [N m], qdot [rad/s]) of each phase of a gait file's samples, in order.

    A file samples a phase that follows another from its second instant on (running's
    flight after lift-off), so each later phase gets its start back: a sample at the
    previous phase's last time, extrapolated linearly from the phase's first two samples
    (the torque jumps at lift-off, so the previous phase's value is not the one to take)."""
    tr = gait.trajectory
    t, u, qdot = np.asarray(tr.t), np.asarray(tr.u), np.asarray(tr.v)[:, 3:]
    phase = np.asarray(tr.phase)
    out = []
    for k, name in enumerate(dict.fromkeys(tr.phase)):
        rows = np.flatnonzero(phase == name)
        ts, us, qs = t[rows], u[rows], qdot[rows]
        if k > 0 and len(rows) > 1:
            t0 = t[rows[0] - 1]
            back = (ts[0] - t0) / (ts[1] - ts[0])
            ts = np.concatenate([[t0], ts])
            us = np.vstack([us[0] + back * (us[0] - us[1]), us])
            qs = np.vstack([qs[0] + back * (qs[0] - qs[1]), qs])
        out.append((ts, us, qs))
    return out


def braking_of(gait) -> dict[str, float]:
    """On a gait file's samples (per phase, :func:`phases`, trapezoid rule): w_brake (the
    energy braking returns, per m g l_step), the share of the step spent braking hard (some
    joint at P_i < 0 with |u_i| >= :data:`HARD_BRAKING` x the peak torque), and the largest
    torque rate within a phase [N m/s]."""
    parts = phases(gait)
    peak = max(float(np.abs(u).max()) for _, u, _ in parts)
    weight_length = gait.robot["mass"] * GRAVITY * gait.metrics["step_length"]
    brake = share = rate = 0.0
    for ts, us, qs in parts:
        P = gait.c_P * us**2 + us * qs
        hard = ((P < 0) & (np.abs(us) >= HARD_BRAKING * peak)).any(axis=1)
        brake += float(np.trapezoid(np.maximum(-P, 0).sum(axis=1), ts))
        share += float(np.trapezoid(hard.astype(float), ts))
        if len(ts) > 1:
            rate = max(rate, float(np.abs(np.diff(us, axis=0) / np.diff(ts)[:, None]).max()))
    duration = float(parts[-1][0][-1] - parts[0][0][0])
    return {"w_brake": brake / weight_length, "hard_braking_share": share / duration,
            "torque_rate_max": rate}  # fmt: skip


__all__ = ["HARD_BRAKING", "braking_of", "phases"]
