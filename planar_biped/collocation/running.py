"""Running by direct collocation: the mode sequence [stance, flight + touchdown], torques free.

The same hybrid model, objective and constraints as the Bézier running NLP
(:mod:`planar_biped.gaits.running`), without the virtual constraints:

- stance on foot 0, pinned at the origin (:class:`~.phases.Phase`, minimal coordinates),
  F_z >= 0 and the friction cone, ending at lift-off where F_z = 0 (the stance's last point);
  theta_dot >= MIN_THETA_DOT unless ``free_phase``; the swing foot above the clearance profile
  of the stance's phase s (as walking, :func:`~planar_biped.gaits.stance.clearance`);
- flight: the free 7-DOF model from the lift-off state (q and v continuous), free torques,
  both feet above the ground, its duration within [min_flight, LONGEST_FLIGHT];
- touchdown of foot 1 at the flight's last point (height zero), the rigid impact there
  (:func:`~.kernels.touchdown_kernel`) with Lambda_z > 0 in the friction cone and L+ > 0 about
  the new stance foot (:data:`~planar_biped.defaults.MIN_MOMENTUM_PLUS`);
- periodicity with the legs relabelled: the post-impact state, legs swapped, is the stance's
  first point; speed = step length / (T_stance + T_flight), the step at least MIN_STEP;
- cost: eq. 6 over stance and flight, exact through the slacks (Simpson's rule per phase).

Both phases share one mesh of fractions (a refinement cuts an interval in both).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planar_biped.collocation import mesh
from planar_biped.collocation.kernels import (
    IMPACT_TERMS,
    flight_point_kernel,
    stance_point_kernel,
    touchdown_kernel,
)
from planar_biped.collocation.phases import Phase
from planar_biped.collocation.walking import STEP_TIME, TRANSCRIPTION, WalkingCollocation
from planar_biped.defaults import (
    LONGEST_FLIGHT,
    MIN_IMPULSE,
    MIN_MOMENTUM_PLUS,
    MIN_STEP,
    MIN_THETA_DOT,
)
from planar_biped.errors import BadInput
from planar_biped.gaits.stance import clearance
from planar_biped.model.robot import Robot
from planar_biped.nlp.compiled import load_kernels
from planar_biped.nlp.kernel_form import split_terms
from planar_biped.nlp.program import NLP


class RunningCollocation(WalkingCollocation):
    """The running collocation NLP of a robot on a mesh (``fractions``); ``nlp``, ``outputs``."""

    gait = "running"

    def __init__(self, robot: Robot, *, fractions: np.ndarray, options, functions=None) -> None:
        if options.virtual_degree is not None:
            raise BadInput("virtual_degree is for walking only (the Bézier validation)")
        super().__init__(robot, fractions=fractions, options=options, functions=functions)

    def _build(self) -> None:
        robot, units, fn = self.robot, self.units, self.functions
        nlp = NLP()
        nlp.kernel_loader = load_kernels
        speed, c_P, mu = nlp.parameter("speed"), nlp.parameter("c_P"), nlp.parameter("mu")
        stance = Phase(nlp, robot, stance_point_kernel(fn), name="stance", kind="stance",
                       fractions=self.fractions,
                       duration=tuple(t * units.time for t in STEP_TIME))  # fmt: skip
        longest = max(LONGEST_FLIGHT * units.time, 2 * self.options.min_flight)
        flight = Phase(nlp, robot, flight_point_kernel(fn), name="flight", kind="flight",
                       fractions=self.fractions,
                       duration=(self.options.min_flight, longest))  # fmt: skip
        self.phases = [stance, flight]
        energy = []
        for phase in self.phases:
            phase.constrain_dynamics()
            energy.append(phase.T * phase.constrain_energy(c_P, self.options.braking_cost))
            if self.max_torque_rate is not None:
                phase.constrain_torque_rate(self.max_torque_rate)
        stance.constrain_friction(mu)
        weight = robot.mass * robot.gravity_acceleration
        nlp.constrain("lift-off F_z = 0", stance.F[1, -1] / weight, 0, 0)
        theta = stance.q[0, :] + ca.DM(self.c_b).T @ stance.q[1:, :]
        theta_dot = stance.v[0, :] + ca.DM(self.c_b).T @ stance.v[1:, :]
        if self.free_phase:
            s = ca.DM(mesh.phase_of_points(stance.fractions)).T
        else:
            nlp.constrain("theta_dot > 0", theta_dot, MIN_THETA_DOT * units.rate, scale=units.rate)
            theta_plus = nlp.lift("theta_plus", theta[0])
            span = nlp.lift("theta_span", theta[-1] - theta[0], lower=1e-3)
            s = (theta - theta_plus) / span
        height = stance.term("foot1")[1, :] - clearance(s, self.swing_clearance)
        nlp.constrain("swing foot above ground", height, scale=units.length)
        self._lift_off(nlp, stance, flight)
        impact = self._touchdown(nlp, stance, flight, mu)
        step_length = impact["foot1"][0]
        step_time = stance.T + flight.T
        nlp.constrain("step length > 0", step_length, MIN_STEP * units.length, scale=units.length)
        nlp.constrain("average speed", step_length - speed * step_time, 0, 0, scale=units.length)
        nlp.objective = (energy[0] + energy[1]) / (weight * speed * step_time)  # eq. 6
        defects = ca.vertcat(self._largest_defect(stance), self._largest_defect(flight))
        self.outputs = nlp.function("collocation_outputs", {
            "cot": nlp.objective, "step_length": step_length, "theta": theta,
            "defects": defects, **{k: impact[k] for k in IMPACT_TERMS}})  # fmt: skip
        nlp.build()
        self.nlp = nlp

    def _lift_off(self, nlp: NLP, stance: Phase, flight: Phase) -> None:
        """The flight starts at the lift-off state (7-DOF q, v continuous); both feet above
        the ground in flight (foot 0 from its second point, foot 1 until its last)."""
        units = self.units
        last = stance.n_points - 1
        q_lo = ca.vertcat(stance.term("base")[:, last], stance.q[:, last])
        v_lo = ca.vertcat(stance.term("base_velocity")[:, last], stance.v[:, last])
        nlp.constrain("flight starts at lift-off (q)", flight.q[:, 0] - q_lo, 0, 0)
        nlp.constrain("flight starts at lift-off (v)", flight.v[:, 0] - v_lo, 0, 0,
                      scale=units.rate)  # fmt: skip
        feet0, feet1 = flight.term("foot0"), flight.term("foot1")
        nlp.constrain("feet above ground in flight", feet0[1, 1:], scale=units.length)
        nlp.constrain("feet above ground in flight", feet1[1, :-1], scale=units.length)
        nlp.constrain("foot 1 touches down", feet1[1, -1], 0, 0, scale=units.length)

    def _touchdown(self, nlp: NLP, stance: Phase, flight: Phase, mu) -> dict[str, ca.SX]:
        """The touchdown impact at the flight's last point, its admissibility, periodicity."""
        robot, units = self.robot, self.units
        last = flight.n_points - 1
        u = ca.vertcat(flight.q[:, last], flight.v[:, last])
        impact = split_terms(nlp.node(touchdown_kernel(self.functions), u, ca.DM([0.0])),
                             IMPACT_TERMS)  # fmt: skip
        impulse = impact["impulse"] / robot.mass  # [m/s]
        nlp.constrain("touchdown impulse Lambda_z > 0", impulse[1], MIN_IMPULSE * units.speed,
                      scale=units.speed)  # fmt: skip
        nlp.constrain("impulse friction", mu * impulse[1] - impulse[0], scale=units.speed)
        nlp.constrain("impulse friction", mu * impulse[1] + impulse[0], scale=units.speed)
        per_mass = units.unit(2, 0, -1)  # [m^2/s]
        nlp.constrain("L+ > 0", impact["L_plus"] / robot.mass, MIN_MOMENTUM_PLUS * per_mass,
                      scale=per_mass)  # fmt: skip
        swap = ca.DM(robot.swap_matrix)
        q_next = (swap @ flight.q[:, last])[2:]
        v_next = (swap @ impact["v_plus"])[2:]
        nlp.constrain("periodic q (legs relabelled)", stance.q[:, 0] - q_next, 0, 0)
        nlp.constrain("periodic v (legs relabelled)", stance.v[:, 0] - v_next, 0, 0,
                      scale=units.rate)  # fmt: skip
        return impact

    def discretization(self) -> dict:
        """What a gait file records of the transcription (both phases on one mesh)."""
        return {"transcription": TRANSCRIPTION, "intervals": self.intervals,
                "points": 2 * (2 * self.intervals + 1), "mesh": self.fractions.tolist(),
                "clearance": self.swing_clearance}  # fmt: skip
