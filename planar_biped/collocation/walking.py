"""Walking by direct collocation: the mode sequence [stance + impact], torques free in time.

The same hybrid model, objective and constraints as the Bézier walking NLP
(:mod:`planar_biped.gaits.walking`), without the virtual constraints:

- stance on foot 0, pinned at the origin (:class:`~.phases.Phase`, minimal coordinates);
- touchdown of foot 1 at the last point (its height zero), the rigid impact there
  (:func:`~.kernels.walking_impact_kernel`) with Lambda_z > 0 and the impulse in the friction
  cone, the released foot 0 lifting off at MIN_LIFTOFF_SPEED or faster;
- periodicity with the legs relabelled: the post-impact state, legs swapped (R q-, R v+),
  is the stance's first point (x and z follow from the pinned foot);
- average speed = step length / step time, the step at least MIN_STEP;
- the swing foot above :func:`~planar_biped.gaits.stance.clearance` at every point, at the
  phase s = (theta - theta+) / (theta- - theta+) of the stance variable theta (the Bézier
  problem's profile; with ``free_phase``, at the time fraction t / T);
- theta_dot >= MIN_THETA_DOT at every point unless ``free_phase``;
- cost: eq. 6, sum_i int max(c_P u_i^2 + u_i qdot_i, 0) dt / (m g l_step), exact through
  the slacks, by Simpson's rule; with l_step = speed x T (a constraint) the objective is
  the mean electric power over m g speed, linear in the slacks.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planar_biped.collocation import mesh
from planar_biped.collocation.kernels import (
    IMPACT_TERMS,
    stance_point_kernel,
    walking_impact_kernel,
)
from planar_biped.collocation.phases import Phase
from planar_biped.collocation.sampling import collocation_gait
from planar_biped.defaults import MIN_IMPULSE, MIN_LIFTOFF_SPEED, MIN_STEP, MIN_THETA_DOT
from planar_biped.errors import BadInput
from planar_biped.gaits.stance import clearance
from planar_biped.hzd.bezier import bezier
from planar_biped.hzd.phase import phase_weights
from planar_biped.model.functions import RobotFunctions
from planar_biped.model.robot import Robot
from planar_biped.model.scales import Scales
from planar_biped.nlp.compiled import load_kernels
from planar_biped.nlp.kernel_form import split_terms
from planar_biped.nlp.program import NLP, named_values

TRANSCRIPTION = "hermite-simpson"
STEP_TIME = (0.1, 1.5)  # [s] design range of the step time (human; Froude-scaled)


class WalkingCollocation:
    """The walking collocation NLP of a robot on a mesh (``fractions``); ``nlp`` and ``outputs``."""

    gait = "walking"

    def __init__(
        self,
        robot: Robot,
        *,
        fractions: np.ndarray,
        options,
        functions: RobotFunctions | None = None,
    ) -> None:
        """``options``: :class:`~.optimize.Options` (clearance [m], torque rate bound
        [N m/s], braking cost, ``free_phase``, ``virtual_degree``)."""
        self.robot = robot
        self.fractions = np.asarray(fractions, dtype=float)
        self.intervals = len(self.fractions)
        self.options = options
        self.swing_clearance = options.clearance
        self.free_phase = options.free_phase
        self.max_torque_rate = options.max_torque_rate
        if options.free_phase and options.virtual_degree is not None:
            raise BadInput("virtual constraints need the phase theta monotone: no free_phase")
        self.functions = functions or RobotFunctions(robot)
        self.units = Scales.of(robot)
        self.c_b = phase_weights(robot)
        self.phases: list[Phase] = []
        self._build()

    def _build(self) -> None:
        robot, units = self.robot, self.units
        nlp = NLP()
        nlp.kernel_loader = load_kernels
        speed, c_P, mu = nlp.parameter("speed"), nlp.parameter("c_P"), nlp.parameter("mu")
        duration = tuple(t * units.time for t in STEP_TIME)
        stance = Phase(nlp, robot, stance_point_kernel(self.functions), name="stance",
                       kind="stance", fractions=self.fractions, duration=duration)  # fmt: skip
        self.phases = [stance]
        stance.constrain_dynamics()
        stance.constrain_friction(mu)
        mean_power = stance.constrain_energy(c_P, self.options.braking_cost)  # [W]
        if self.max_torque_rate is not None:
            stance.constrain_torque_rate(self.max_torque_rate)
        theta = stance.q[0, :] + ca.DM(self.c_b).T @ stance.q[1:, :]
        theta_dot = stance.v[0, :] + ca.DM(self.c_b).T @ stance.v[1:, :]
        if self.free_phase:
            s = ca.DM(mesh.phase_of_points(stance.fractions)).T
        else:  # theta+ and the span lifted: s couples every point with two scalars only
            nlp.constrain("theta_dot > 0", theta_dot, MIN_THETA_DOT * units.rate, scale=units.rate)
            theta_plus = nlp.lift("theta_plus", theta[0])
            span = nlp.lift("theta_span", theta[-1] - theta[0], lower=1e-3)
            s = (theta - theta_plus) / span
        self._constrain_swing(nlp, stance, s)
        if self.options.virtual_degree is not None:
            self._constrain_virtual(nlp, stance, s, theta_dot, span,
                                    self.options.virtual_degree)  # fmt: skip
        impact = self._impact(nlp, stance, mu)
        step_length = impact["foot1"][0]
        nlp.constrain("step length > 0", step_length, MIN_STEP * units.length, scale=units.length)
        nlp.constrain("average speed", step_length - speed * stance.T, 0, 0, scale=units.length)
        weight = robot.mass * robot.gravity_acceleration
        # eq. 6: E / (m g l_step) with l_step = speed T (a constraint): linear in the slacks
        nlp.objective = mean_power / (weight * speed)
        self.outputs = nlp.function(
            "collocation_outputs",
            {
                "cot": nlp.objective,
                "step_length": step_length,
                "theta": theta,
                "base": stance.term("base"),
                "base_velocity": stance.term("base_velocity"),
                "swing_foot": stance.term("foot1"),
                "defects": self._largest_defect(stance),
                **{k: impact[k] for k in IMPACT_TERMS},
            },
        )
        nlp.build()
        self.nlp = nlp

    def _constrain_swing(self, nlp: NLP, stance: Phase, s: ca.SX) -> None:
        """The swing foot above the clearance profile at the interior points, on the ground
        at the last (touchdown), at the phase s (1, 2 N + 1) of each point."""
        height = stance.term("foot1")[1, :]
        above = height[1:-1] - clearance(s[1:-1], self.swing_clearance)
        nlp.constrain("swing foot above ground", above, scale=self.units.length)
        nlp.constrain("swing foot touches down", height[-1], 0, 0, scale=self.units.length)

    @staticmethod
    def _constrain_virtual(nlp: NLP, stance: Phase, s, theta_dot, span, degree: int) -> None:
        """q_b = h_d(alpha, s) and qdot_b = dh_d/ds sdot (paper eq. 2) at the knots, alpha
        (4 x (degree + 1)) [rad] free: the Bézier problem of that degree transcribed in
        time. The torques are then fixed by the dynamics, and IPOPT reaches the Bézier
        optimum's cost without meeting its tolerance (at the midpoints too, the joints
        would be over-determined)."""
        alpha = nlp.variable("virtual_alpha", 4, degree + 1, -np.pi, np.pi)
        rate = stance.units.rate
        for k in range(0, stance.n_points, 2):
            h, dh, _ = bezier(alpha, s[k])
            nlp.constrain("virtual constraints q_b = h_d(s)", stance.q[1:, k] - h, 0, 0)
            nlp.constrain("virtual constraints qdot_b = dh_d/ds sdot",
                          stance.v[1:, k] - dh * theta_dot[k] / span, 0, 0, scale=rate)  # fmt: skip

    def _impact(self, nlp: NLP, stance: Phase, mu: ca.SX) -> dict[str, ca.SX]:
        """The impact of foot 1 at the last point, its admissibility and periodicity."""
        robot, units = self.robot, self.units
        last = stance.n_points - 1
        kernel = walking_impact_kernel(self.functions)
        u = ca.vertcat(stance.q[:, last], stance.v[:, last])
        impact = split_terms(nlp.node(kernel, u, ca.DM([0.0])), IMPACT_TERMS)
        impulse = impact["impulse"] / robot.mass  # [m/s]
        nlp.constrain("touchdown impulse Lambda_z > 0", impulse[1], MIN_IMPULSE * units.speed,
                      scale=units.speed)  # fmt: skip
        nlp.constrain("impulse friction", mu * impulse[1] - impulse[0], scale=units.speed)
        nlp.constrain("impulse friction", mu * impulse[1] + impulse[0], scale=units.speed)
        lift = impact["released_foot_velocity"][1]
        nlp.constrain("released foot lifts off [m/s]", lift, MIN_LIFTOFF_SPEED * units.speed,
                      scale=units.speed)  # fmt: skip
        swap = ca.DM(robot.swap_matrix)
        q_minus = ca.vertcat(0, 0, stance.q[:, last])
        q_next = (swap @ q_minus)[2:]
        v_next = (swap @ impact["v_plus"])[2:]
        nlp.constrain("periodic q (legs relabelled)", stance.q[:, 0] - q_next, 0, 0)
        nlp.constrain("periodic v (legs relabelled)", stance.v[:, 0] - v_next, 0, 0,
                      scale=units.rate)  # fmt: skip
        return impact

    def gait_of(self, solution, **sample):
        """The Gait of a solution (:func:`.sampling.collocation_gait`)."""
        return collocation_gait(self, solution, **sample)

    def output_values(self, x: np.ndarray, speed: float, c_P: float, mu: float) -> dict:
        """The named outputs at a variable vector (scalars as float, the rest as arrays)."""
        return named_values(self.outputs, x, [speed, c_P, mu])

    def discretization(self) -> dict:
        """What a gait file records of the transcription."""
        return {
            "transcription": TRANSCRIPTION,
            "intervals": self.intervals,
            "points": 2 * self.intervals + 1,
            "mesh": self.fractions.tolist(),
            "clearance": self.swing_clearance,
        }

    @staticmethod
    def _largest_defect(phase: Phase) -> ca.SX:
        """The defects HS-1, HS-2 of q [rad] and v [rad/s] stacked (to report the largest)."""
        parts = []
        for x, f in ((phase.q, phase.v), (phase.v, phase.a)):
            parts += [ca.vec(d) for d in mesh.defects(x, f, phase.h)]
        return ca.vertcat(*parts)
