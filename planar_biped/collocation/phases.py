"""One mode of the hybrid trajectory on its Hermite–Simpson mesh (the base of every mode).

As in Drake's ``MultipleShooting`` / ``HybridMultibodyCollocation`` (``AddMode``), a mode owns
its duration, its state, input and contact-force variables and its dynamics: the walking NLP
is the sequence [stance + impact], running [stance, flight + impact]. A :class:`Phase` adds to
an :class:`~planar_biped.nlp.program.NLP`, for its 2 N + 1 points (:mod:`.mesh`):

- variables ``{name}_q``, ``_v``, ``_a`` (coordinates, rates [rad/s, m/s], accelerations),
  ``_u`` torques [N m] within the URDF's effort limits, ``_F`` ground force (F_x, F_z) [N]
  with F_z >= 0 (stance), ``_slack`` sigma >= max(c_P u^2 + u qdot, 0) [W] (eq. 6 exact:
  sigma >= 0 by its bound, sigma >= the electric power by a row) and ``_duration`` [s];
- the joints within the URDF's position limits and the gait design box
  (:func:`~planar_biped.gaits.stance.knee_bounds`: hips within +-1.6 rad of standing, knees
  not hyperextended) as bounds;
- one kernel call per point (:mod:`.kernels`: the equations of motion), the defects HS-1 and
  HS-2, the friction cone |F_x| <= mu F_z, and optionally |du/dt| <= ``max_torque_rate``.

Coordinates: stance q = (pitch, q_b) with foot 0 pinned at the origin; flight the free
model's (x, z, pitch, q_b) (DESIGN.md, coordinates).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planar_biped.collocation import mesh
from planar_biped.collocation.kernels import FLIGHT_TERMS, STANCE_TERMS

try:  # the gait NLPs' limits module (being split out of gaits.stance)
    from planar_biped.gaits.limits import knee_bounds
except ImportError:  # pragma: no cover
    from planar_biped.gaits.stance import knee_bounds
from planar_biped.model.robot import Robot
from planar_biped.model.scales import Scales
from planar_biped.nlp.kernel_form import NodeKernel, split_terms
from planar_biped.nlp.program import NLP

PITCH_RANGE = 1.5  # [rad] design bound of the trunk pitch about standing
BASE_RANGE = 10.0  # [m] design bound of the base position in flight (generous)


class Phase:
    """One mode (``kind`` "stance" or "flight") on a Hermite–Simpson mesh of ``fractions``
    (:mod:`.mesh`: the intervals' shares of the mode's duration)."""

    def __init__(
        self,
        nlp: NLP,
        robot: Robot,
        kernel: NodeKernel,
        *,
        name: str,
        kind: str,
        fractions: np.ndarray,
        duration: tuple[float, float],
    ) -> None:
        self.nlp, self.robot, self.name, self.kind = nlp, robot, name, kind
        self.fractions = np.asarray(fractions, dtype=float) / np.sum(fractions)
        self.intervals = intervals = len(self.fractions)
        self.units = units = Scales.of(robot)
        n = mesh.points(intervals)
        self.n_points = n
        self.stance = kind == "stance"
        nq = 5 if self.stance else 7
        self.joint_rows = slice(1, 5) if self.stance else slice(3, 7)
        lower, upper = self._coordinate_bounds(nq)
        rate, energy = units.rate, units.energy
        weight = robot.mass * robot.gravity_acceleration
        self.q = nlp.variable(f"{name}_q", nq, n, np.tile(lower, (n, 1)).T,
                              np.tile(upper, (n, 1)).T)  # fmt: skip
        self.v = nlp.variable(f"{name}_v", nq, n, scale=rate)
        self.a = nlp.variable(f"{name}_a", nq, n, scale=rate**2)
        effort = np.where(np.isfinite(robot.effort_limits), robot.effort_limits, 1e20)
        effort_n = np.tile(effort, (n, 1)).T
        self.u = nlp.variable(f"{name}_u", 4, n, -effort_n, effort_n, scale=energy)
        self.F = None
        if self.stance:
            low = np.tile([-np.inf, 0.0], (n, 1)).T
            self.F = nlp.variable(f"{name}_F", 2, n, low, np.inf, scale=weight)
        self.power_unit = energy * rate
        self.sigma = nlp.variable(f"{name}_slack", 4, n, 0.0, np.inf, scale=self.power_unit)
        lo, hi = duration
        self.T = nlp.variable(f"{name}_duration", 1, 1, lo, hi, scale=units.time)
        self.h = self.T * ca.DM(self.fractions).T  # (1, N) interval lengths [s]
        self.terms = [self._call(kernel, k) for k in range(n)]

    def _coordinate_bounds(self, nq: int) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of one point's coordinates [m, rad]: the joints' design box within the
        URDF's limits, the pitch within :data:`PITCH_RANGE` of standing."""
        robot = self.robot
        low_b, high_b = knee_bounds(robot, 1)
        pitch = robot.standing[2]
        lower = [pitch - PITCH_RANGE, *low_b[:, 0]]
        upper = [pitch + PITCH_RANGE, *high_b[:, 0]]
        if nq == 7:
            lower = [-BASE_RANGE, -BASE_RANGE, *lower]
            upper = [BASE_RANGE, BASE_RANGE, *upper]
        return np.array(lower), np.array(upper)

    def _call(self, kernel: NodeKernel, k: int) -> dict[str, ca.SX]:
        """The kernel at point k: its equations of motion, and its terms by name."""
        parts = [self.q[:, k], self.v[:, k], self.a[:, k], self.u[:, k]]
        if self.stance:
            parts.append(self.F[:, k])
        terms = self.nlp.node(kernel, ca.vertcat(*parts), ca.DM([0.0]))
        return split_terms(terms, STANCE_TERMS if self.stance else FLIGHT_TERMS)

    def term(self, name: str) -> ca.SX:
        """A kernel term at every point, (size, 2 N + 1)."""
        return ca.horzcat(*[t[name] for t in self.terms])

    @property
    def joint_rates(self) -> ca.SX:
        """qdot_b (4, 2 N + 1) [rad/s]."""
        return self.v[self.joint_rows, :]

    def constrain_dynamics(self) -> None:
        """HS-1 and HS-2 of q (rates v) and v (rates a), in the robot's units."""
        rate = self.units.rate
        for x, f, scale, what in ((self.q, self.v, 1.0, "q"), (self.v, self.a, rate, "v")):
            integral, hermite = mesh.defects(x, f, self.h)
            self.nlp.constrain(f"{self.name} defect {what} (Simpson)", integral, 0, 0, scale)
            self.nlp.constrain(f"{self.name} defect {what} (Hermite)", hermite, 0, 0, scale)

    def constrain_energy(self, c_P: ca.SX, braking_cost: float = 0.0) -> ca.SX:
        """sigma >= c_P u^2 + u qdot = P (eq. 6 exact through the slacks); returns the
        phase's mean cost power [W] by Simpson's rule (its energy is T times it): of
        max(P, 0) + k max(-P, 0) = (1 + k) sigma - k P at the optimum (sigma = max(P, 0)
        there), k = ``braking_cost`` (ProblemSettings; 0 is eq. 6, linear in the slacks)."""
        power = c_P * self.u**2 + self.u * self.joint_rates
        self.nlp.constrain(f"{self.name} slack >= electric power", self.sigma - power,
                           scale=self.power_unit)  # fmt: skip
        integrand = self.sigma if braking_cost == 0 else (1 + braking_cost) * self.sigma
        if braking_cost:
            integrand = integrand - braking_cost * power
        return ca.sum1(mesh.simpson(integrand, ca.DM(self.fractions).T))

    def constrain_friction(self, mu: ca.SX) -> None:
        """mu F_z - |F_x| >= 0 at every point (stance)."""
        weight = self.robot.mass * self.robot.gravity_acceleration
        F = self.F
        name = "friction mu F_z - |F_x| >= 0"
        self.nlp.constrain(name, (mu * F[1, :] - F[0, :]) / weight)
        self.nlp.constrain(name, (mu * F[1, :] + F[0, :]) / weight)

    def constrain_torque_rate(self, max_rate: float) -> None:
        """|du/dt| <= max_rate [N m/s] of the quadratic torques (their derivative is linear
        in each interval: its ends bound it)."""
        start, end = mesh.rate_at_knots(self.u)
        bound = ca.repmat(max_rate * self.h, 4, 1)
        unit = self.units.energy
        for d in (start, end):
            self.nlp.constrain("torque rate", (bound - d) / unit)
            self.nlp.constrain("torque rate", (bound + d) / unit)
