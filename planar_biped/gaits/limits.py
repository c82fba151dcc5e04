"""The joint limits of the gait NLPs: the design box of the Bézier points, the URDF's position
and effort limits (set aside or imposed), and their dense check.

Joint angles in rad in the URDF's joint order (``q[3:]``), torques in N m. The gait NLPs are
solved with the URDF's limits first set aside (:class:`LimitRows`) and again with them as
constraints (:class:`ImposedLimits`) when the relaxed optimum breaks one
(:meth:`~planar_biped.gaits.problem.GaitProblem.solve`). By the convex-hull property of
Bézier curves, control points within a box keep the joint within it over the whole phase.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planar_biped.errors import RobotModelError
from planar_biped.model.robot import Robot
from planar_biped.nlp.program import NLP

LIMIT_TOLERANCE = 1e-6  # [rad], [effort]: dense check of the URDF's position and effort limits
HIP_RANGE = 1.6  # [rad] design box of the hips about the standing pose: within +-HIP_RANGE
KNEE_RANGE = 2.5  # [rad] of the knees: sign * (q - standing) in [0, KNEE_RANGE]
RATE_TOLERANCE = 1e-3  # relative: dense check of the torque rate bound (finite differences)
FINITE = 1e20  # an infinite URDF limit, as a finite bound of a constraint row


def knee_bounds(robot: Robot, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of Bézier points (4 x columns) [rad]: the design box about the standing pose
    (``robot.standing``: hips within +-HIP_RANGE, knees not hyperextended, sign * q in
    [0, KNEE_RANGE]) within the URDF's joint position limits.

    Raises:
        RobotModelError: a joint's URDF limits leave no room in the design box.
    """
    lower = np.full(4, -HIP_RANGE)
    upper = np.full(4, HIP_RANGE)
    for leg in robot.legs:
        row = leg.knee_index - 3
        if leg.knee_sign > 0:
            lower[row], upper[row] = 0.0, KNEE_RANGE
        else:
            lower[row], upper[row] = -KNEE_RANGE, 0.0
    lower, upper = lower + robot.standing[3:], upper + robot.standing[3:]  # about standing
    lower = np.maximum(lower, robot.position_limits[:, 0])
    upper = np.minimum(upper, robot.position_limits[:, 1])
    for k in np.flatnonzero(lower > upper):
        raise RobotModelError(
            f"{robot.urdf_path.name}: the limits of joint {robot.joint_names[k]!r} "
            f"{robot.position_limits[k].tolist()} rad leave it no motion in the gait design "
            f"range (hips within +-{HIP_RANGE} rad, knees flexed: sign * q in "
            f"[0, {KNEE_RANGE}] rad)"
        )
    return np.tile(lower[:, None], (1, columns)), np.tile(upper[:, None], (1, columns))


class LimitRows:
    """The URDF-limit constraints of a gait NLP kept aside instead of constrained.

    The NLP of a robot whose limits never bind is then exactly the unlimited one; a relaxed
    optimum that keeps the limits is an optimum of the limited problem too. ``constrain`` has
    NLP's signature.
    """

    effort_share = 1.0  # the effort limits at full value

    def __init__(self) -> None:
        self._rows: list[ca.SX] = []

    def constrain(self, _name: str, expr: ca.SX, lower=0.0, upper=np.inf) -> None:
        """Record lower <= expr <= upper as the margins expr - lower and upper - expr."""
        expr = ca.vec(expr)
        if np.isfinite(lower):
            self._rows.append(expr - lower)
        if np.isfinite(upper):
            self._rows.append(upper - expr)

    def function(self, nlp: NLP) -> ca.Function:
        """(x, p) -> the smallest margin of every limit row (negative: a limit is broken)."""
        rows = ca.vertcat(*self._rows) if self._rows else ca.SX(1, 1) + np.inf
        return nlp.function("limit_margin", {"margin": ca.mmin(rows)})


class ImposedLimits:
    """The URDF-limit constraints imposed in ``nlp``; the effort limits at the quadrature
    nodes scaled by the parameter ``effort_share`` (<= 1: tightened so that the torque between
    the nodes stays within the limit too, :meth:`GaitProblem.optimize`)."""

    def __init__(self, nlp: NLP) -> None:
        self.nlp = nlp
        self.effort_share = nlp.parameter("effort_share")

    def constrain(self, name: str, expr: ca.SX, lower=0.0, upper=np.inf) -> None:
        self.nlp.constrain(name, expr, lower, upper)


Limits = ImposedLimits | LimitRows


def constrain_efforts(limits: Limits, robot: Robot, u: ca.SX) -> None:
    """|u_i| <= effort_share x effort limit of joint i (4,) [N m], for the joints the URDF
    limits."""
    for k in np.flatnonzero(np.isfinite(robot.effort_limits)):
        effort = float(robot.effort_limits[k]) * limits.effort_share
        limits.constrain(f"effort limit of {robot.joint_names[k]}", u[k] / effort, -1.0, 1.0)


def constrain_torque_rates(limits: Limits, torques: list, steps: list, rate: float) -> None:
    """|u_(k+1) - u_k| <= effort_share x ``rate`` x dt_k [N m] for the torques (4,) [N m] at
    consecutive points of a phase, ``steps`` dt_k [s] apart: the torque rate bound [N m/s]
    of an actuator, as a limit (set aside, then imposed and tightened as the efforts are)."""
    for k, dt in enumerate(steps):
        bound = rate * limits.effort_share * dt
        limits.constrain("torque rate limit", (torques[k + 1] - torques[k]) / bound, -1.0, 1.0)


def rate_checks(parts: list[tuple[np.ndarray, dict]], rate: float | None) -> tuple[float, list]:
    """(largest |du/dt| [N m/s] within the phases ``parts`` ((t [s], samples with u) each),
    the dense check's reasons against ``rate`` [N m/s], None: no bound)."""
    peak = max(
        float(np.abs(np.diff(p["u"], axis=0) / np.diff(t)[:, None]).max()) if len(t) > 1 else 0.0
        for t, p in parts
    )
    if rate is None or peak <= rate * (1 + RATE_TOLERANCE):
        return peak, []
    return peak, [f"dense check: torque rate {peak:.4g} N m/s beyond the bound {rate:g} N m/s"]


def constrain_knees(nlp: NLP, robot: Robot, points: ca.SX, limits: Limits | None = None) -> None:
    """Knees not hyperextended, and the URDF's position limits [rad] (into ``limits``; None:
    not imposed, only checked densely), at Bézier points that are expressions (alpha_0,
    alpha_1, the first flight points), not bounded variables."""
    for leg in robot.legs:
        flexion = points[leg.knee_index - 3] - robot.standing[leg.knee_index]
        nlp.constrain("knee not hyperextended", leg.knee_sign * flexion)
    for k, (lower, upper) in enumerate(robot.position_limits):
        if limits is not None and (np.isfinite(lower) or np.isfinite(upper)):
            name = f"position limit of {robot.joint_names[k]}"
            limits.constrain(name, points[k], max(lower, -FINITE), min(upper, FINITE))


def constrain_relabelled(nlp: NLP, robot: Robot, points: ca.SX, limits: Limits) -> None:
    """The limits at the relabelled points alpha_0 = R alpha_M, needed only when the two legs'
    URDF limits differ (otherwise R maps the bounds of alpha_M onto themselves)."""
    lower, upper = robot.position_limits.T
    swap = robot.swap_matrix[3:, 3:]
    flipped = np.sort(np.stack([swap @ np.nan_to_num(lower), swap @ np.nan_to_num(upper)]), 0)
    same = np.allclose(flipped, np.stack([np.nan_to_num(lower), np.nan_to_num(upper)]))
    if not same:
        constrain_knees(nlp, robot, points, limits)


def limit_checks(robot: Robot, q: np.ndarray, u: np.ndarray) -> list[str]:
    """The dense check of the URDF's joint position [rad] and effort [N m] limits on samples
    q (n, 7) and u (n, 4)."""
    reasons = []
    joints = q[:, 3:]
    for k, name in enumerate(robot.joint_names):
        lower, upper = robot.position_limits[k]
        beyond = max(lower - joints[:, k].min(), joints[:, k].max() - upper)
        if beyond > LIMIT_TOLERANCE:
            reasons.append(
                f"dense check: joint {name} beyond its position limit by {beyond:.3g} rad"
            )
        effort = robot.effort_limits[k]
        worst = float(np.abs(u[:, k]).max()) if len(u) else 0.0
        if worst > effort * (1 + LIMIT_TOLERANCE):
            reasons.append(
                f"dense check: joint {name} needs {worst:.4g} N m, beyond its effort limit "
                f"{effort:g} N m"
            )
    return reasons
