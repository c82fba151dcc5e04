"""What a gait file claims against what its samples, its URDF and the closed loop reproduce.

``simulate`` runs the file's controller (its ``parameters``) on its URDF; that alone says
nothing about the file's other fields. Here each claim is set beside a reproduction of it,
with a stated tolerance, and named by its field:

- ``speed`` [m/s] against the samples' step length / step duration;
- ``metrics.step_duration`` [s] and ``metrics.step_length`` [m] against the samples (the
  last sample's time; the swing foot at the last sample minus the stance foot at the first)
  and against the closed loop's last simulated step (``parameters`` rebuilt on the URDF);
- ``robot.mass`` [kg] against the URDF's total mass;
- ``mu``: the largest |F_x| / F_z of the samples' stance (F_z above 1 % of the weight) and
  of the simulated steps must stay within it;
- ``parameters``: the samples must lie on the virtual constraints the parameters define,
  y = q_b - h_d(alpha, s) = 0 and y_dot = 0 (paper eq. 1; stance in s, flight in time since
  lift-off), largest |y| [rad] and |y_dot| [rad/s];
- ``trajectory``: the samples against the URDF's equations of motion,
  M(q) a + h(q, v) = S u + J_c(q)^T F (paper eq. 1; F zero in flight), the largest residual
  relative to the sample's largest |h| or |S u|.

An intact file reproduces to rounding (1e-15 relative on the samples, 1e-8 in the closed
loop); the tolerances leave room for a perturbed start and for other transcriptions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planar_biped.gait import Gait
from planar_biped.model.robot import Robot
from planar_biped.sim.closed_loop import GaitSimulator

SAMPLE_TOLERANCE = 1e-6  # [relative] speed, step duration and length against the samples
MASS_TOLERANCE = 1e-9  # [relative] robot.mass against the URDF
CLOSED_LOOP_TOLERANCE = 0.01  # [relative] step duration and length, last simulated step
DYNAMICS_TOLERANCE = 1e-4  # [relative] equations-of-motion residual of the samples
OUTPUT_TOLERANCE = (1e-6, 1e-5)  # [rad], [rad/s] the samples' |y| and |y_dot|
FIT_MARGIN = 1.05  # a collocation file's |y| may exceed its stated fit_error by 5 %
LOADED = 0.01  # [weight] friction is judged where F_z exceeds this
ACTUATION = np.vstack([np.zeros((3, 4)), np.eye(4)])  # S (7x4)


@dataclass(frozen=True)
class Claim:
    """One field of the file (``field``) beside its reproduction (``source``): the values,
    the error (relative, or for ``mu`` the reproduced ratio minus mu) and its tolerance."""

    field: str
    source: str
    claimed: float
    reproduced: float
    error: float
    tolerance: float

    @property
    def holds(self) -> bool:
        return bool(abs(self.error) <= self.tolerance)  # False for NaN

    def line(self) -> str:
        mark = "ok  " if self.holds else "FAIL"
        if self.field in ("trajectory", "parameters"):
            return (
                f"{mark} {self.field}: {self.source}, largest "
                f"{'relative residual ' if self.field == 'trajectory' else ''}"
                f"{self.reproduced:.2e} (tolerance {self.tolerance:g})"
            )
        if self.field == "mu":
            return (
                f"{mark} mu {self.claimed:g}: largest |F_x|/F_z {self.reproduced:.4f} "
                f"({self.source})"
            )
        return (
            f"{mark} {self.field} {self.claimed:.6g}: {self.source} {self.reproduced:.6g} "
            f"({100 * self.error:+.3g} %, tolerance {100 * self.tolerance:g} %)"
        )


def _relative(field: str, source: str, claimed: float, reproduced: float, tol: float) -> Claim:
    error = (reproduced - claimed) / claimed if claimed else math.inf
    return Claim(field, source, float(claimed), float(reproduced), float(error), tol)


def _friction(field_source: str, mu: float, ratio: float) -> Claim:
    """The ratio may not exceed mu: error = max(ratio - mu, 0), tolerance 0."""
    excess = max(ratio - mu, 0.0) if math.isfinite(ratio) else math.nan
    return Claim("mu", field_source, float(mu), float(ratio), excess, 0.0)


def dynamics_residual(gait: Gait, robot: Robot) -> float:
    """Largest relative residual of M a + h - S u - J_c^T F over the samples (stance foot
    of ``trajectory.stance_leg``; the grf is zero in flight)."""
    tr = gait.trajectory
    worst = 0.0
    for q, v, a, u, F in zip(tr.q, tr.v, tr.a, tr.u, tr.grf, strict=True):
        h = robot.nonlinear_effects(q, v)
        Su = ACTUATION @ u
        r = robot.mass_matrix(q) @ a + h - Su - robot.foot_jacobian(q, tr.stance_leg).T @ F
        scale = max(float(np.abs(h).max()), float(np.abs(Su).max()), 1e-12)
        worst = max(worst, float(np.abs(r).max()) / scale)
    return worst


def constraint_errors(gait: Gait, robot: Robot) -> tuple[float, float]:
    """Largest |y| [rad] and |y_dot| [rad/s] of the virtual constraints of ``parameters``
    over the samples (flight: t since the last stance sample, the lift-off)."""
    sim = GaitSimulator(robot, gait)
    tr = gait.trajectory
    stance = tr.stance
    lift_off = float(tr.t[stance][-1])
    y_max = y_dot_max = 0.0
    for q, v, t, on_ground in zip(tr.q, tr.v, tr.t, stance, strict=True):
        if on_ground:
            y, y_dot, *_ = sim.constraints.output_terms(q, v)
        elif sim.flight is not None:
            y, y_dot, *_ = sim.flight.output_terms(q, v, t - lift_off)
        else:  # a flight sample in a walking file: no constraint to hold it
            return math.inf, math.inf
        y_max = max(y_max, float(np.abs(y).max()))
        y_dot_max = max(y_dot_max, float(np.abs(y_dot).max()))
    return y_max, y_dot_max


def sample_claims(gait: Gait, robot: Robot) -> list[Claim]:
    """The claims checked against the samples and the URDF alone."""
    tr, m = gait.trajectory, gait.metrics
    stance = tr.stance_leg
    length = float(robot.foot_position(tr.q[-1], 1 - stance)[0])
    length -= float(robot.foot_position(tr.q[0], stance)[0])
    duration = tr.t[-1] - tr.t[0]
    fz = tr.grf[:, 1]
    loaded = tr.stance & (fz > LOADED * robot.mass * robot.gravity_acceleration)
    ratio = float(np.max(np.abs(tr.grf[loaded, 0]) / fz[loaded])) if loaded.any() else 0.0
    residual = dynamics_residual(gait, robot)
    tol = SAMPLE_TOLERANCE
    claims = [
        _relative("speed", "samples", gait.speed, length / duration, tol),
        _relative("metrics.step_duration", "samples", m["step_duration"], duration, tol),
        _relative("metrics.step_length", "samples", m["step_length"], length, tol),
        _friction("samples' stance", gait.mu, ratio),
        Claim("trajectory", "URDF's equations of motion", 0.0, residual, residual,
              DYNAMICS_TOLERANCE),
    ]  # fmt: skip
    claims += _constraint_claims(gait, robot)
    mass = gait.robot.get("mass")
    if isinstance(mass, int | float):
        claims.append(_relative("robot.mass", "URDF", mass, robot.mass, MASS_TOLERANCE))
    return claims


def _constraint_claims(gait: Gait, robot: Robot) -> list[Claim]:
    """The samples on the file's virtual constraints: exactly for a Bézier optimum (its
    samples are the orbit of those constraints), within the stated ``fit_error`` [rad] for a
    collocation gait (its constraints are fitted through free-torque samples; the file
    states no velocity fit, so |y_dot| is not a claim of it)."""
    y, y_dot = constraint_errors(gait, robot)
    where = "virtual constraints at the samples"
    fit = gait.parameters.get("fit_error")
    if gait.parameters.get("method") == "collocation" and isinstance(fit, int | float):
        tol = FIT_MARGIN * fit + OUTPUT_TOLERANCE[0]
        return [Claim("parameters", f"{where} fitted to {fit:.2g} rad, |y| [rad]", fit, y, y, tol)]
    return [
        Claim("parameters", f"{where}, |y| [rad]", 0.0, y, y, OUTPUT_TOLERANCE[0]),
        Claim("parameters", f"{where}, |y_dot| [rad/s]", 0.0, y_dot, y_dot, OUTPUT_TOLERANCE[1]),
    ]


def closed_loop_claims(gait: Gait, steps: list) -> list[Claim]:
    """The claims checked against the closed loop's steps (:class:`~planar_biped.sim.
    closed_loop.StepRecord`, the last one for duration and length, all for friction)."""
    if not steps:
        return []
    last, m = steps[-1], gait.metrics
    ratio = max(s.max_friction_ratio for s in steps)
    return [
        _relative(
            "metrics.step_duration", "closed loop", m["step_duration"], last.duration,
            CLOSED_LOOP_TOLERANCE,
        ),
        _relative(
            "metrics.step_length", "closed loop", m["step_length"], last.length,
            CLOSED_LOOP_TOLERANCE,
        ),
        _friction("closed loop's stance", gait.mu, ratio),
    ]  # fmt: skip


def check_file(gait: Gait, robot: Robot, steps: list) -> list[Claim]:
    """Every claim of ``gait`` beside its reproduction (see the module docstring)."""
    return sample_claims(gait, robot) + closed_loop_claims(gait, steps)
