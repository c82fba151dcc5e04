"""Full-order closed-loop simulation of a gait on the 7-DOF Pinocchio model.

Stance: the 7-DOF model with the stance foot's constraint (``pin.forwardDynamics`` KKT form
via :func:`planar_biped.dynamics.stance_affine`) and the input-output linearizing controller;
touchdown is the event "swing foot height crosses zero downward"; then the rigid impact
(``pin.impulseDynamics``) and the leg swap. Nothing of the zero-dynamics reduction is used,
so reproducing the HZD orbit here is an independent check of it.

The Poincaré map P acts on the post-impact state in stance coordinates
z = (pitch, q_b, pitch_dot, qb_dot) (10,), the base following from the pinned foot. Its
Jacobian is taken by central differences; with exact tracking of the virtual constraints
one of its eigenvalues is the restricted (zero-dynamics) map's delta^2 (Westervelt et al.
2007, Thm. 5.5) and the others are set by the PD gains (one is 0: the impact maps onto a
9-dimensional surface).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from planar_biped.errors import BadInput, ComputationFailed, GaitFileError
from planar_biped.gait import Gait, robot_of
from planar_biped.hzd.orbits import RunningOrbit, orbit_from_parameters
from planar_biped.hzd.phase import phase_weights
from planar_biped.model.impact import running_touchdown, walking_impact
from planar_biped.model.robot import Robot
from planar_biped.sim.controller import (
    FlightConstraints,
    PDGains,
    StanceConstraints,
    flight_control,
    stance_control,
)

PULL_TOLERANCE = 1e-6  # [weight] a normal force below -this x m g is a pull (stance lifts off)
MIN_COM_HEIGHT = 0.4  # [leg length] the centre of mass below this: the robot fell
MAX_RATE = 30.0  # [sqrt(g / leg)] a joint [rad/s] or base [leg/s] speed beyond: divergence
MAX_EVALUATIONS = 100_000  # right-hand sides per phase (a few seconds): beyond, it diverged


class _Diverged(Exception):
    """The closed loop left the region where its integration means anything."""


@dataclass(frozen=True)
class StepRecord:
    """One step: duration [s], length [m], average speed [m/s], the smallest normal ground
    force [N] of the stance (running: before lift-off, where it is 0), the largest
    virtual-constraint error [rad] and the largest |F_x| / F_z where F_z exceeds 1 % of the
    weight (the cone closes at a running lift-off) during it."""

    duration: float
    length: float
    speed: float
    min_normal_force: float
    max_output_error: float
    max_friction_ratio: float = 0.0


@dataclass(frozen=True)
class SimulationResult:
    steps: list[StepRecord]
    expected_duration: float
    expected_speed: float
    delta_squared: float
    eigenvalues: np.ndarray | None = None
    final_state: tuple[np.ndarray, np.ndarray] | None = None
    failure: str = ""
    post_impact_states: list[np.ndarray] = field(default_factory=list)
    gait: str = "walking"
    pull: float = math.inf  # [N] the pull tolerance of the steps' normal force (PULL_TOLERANCE)

    def report(self) -> str:
        """Per step duration and speed, then the Poincaré eigenvalues and delta^2."""
        lines = [
            f"orbit (zero dynamics): step duration {self.expected_duration:.5f} s, "
            f"speed {self.expected_speed:.5f} m/s"
        ]
        for k, s in enumerate(self.steps, 1):
            duration = _rel(s.duration, self.expected_duration)
            lines.append(
                f"step {k:3d}: duration {s.duration:.5f} s ({duration}), "
                f"speed {s.speed:.5f} m/s ({_rel(s.speed, self.expected_speed)}), "
                f"min F_z {s.min_normal_force:.1f} N, max |y| {s.max_output_error:.2e} rad"
            )
        pulling = [k for k, s in enumerate(self.steps, 1) if s.min_normal_force < -self.pull]
        if pulling:
            lines.append(
                f"warning: the stance foot would need a pulling ground force "
                f"(F_z < 0) in steps {pulling}: a unilateral contact would lift off"
            )
        if self.failure:
            lines.append(f"simulation stopped: {self.failure}")
            lines.append("verdict: FAILED (the gait does not hold up in closed loop)")
        if self.eigenvalues is not None:
            mags = ", ".join(f"{abs(e):.4g}" for e in self.eigenvalues)
            lines.append(f"Poincaré map eigenvalue magnitudes: {mags}")
            lines.append(
                f"largest |eigenvalue| {np.abs(self.eigenvalues).max():.6f} "
                f"({'stable' if np.abs(self.eigenvalues).max() < 1 else 'unstable'})"
            )
        if self.gait == "walking":
            lines.append(
                f"restricted Poincaré map (zero dynamics): delta^2 = {self.delta_squared:.6f}"
            )
        return "\n".join(lines)


def _rel(x: float, ref: float) -> str:
    return f"{100 * (x - ref) / ref:+.3f} %"


class GaitSimulator:
    """The closed-loop hybrid system of a walking or running gait."""

    def __init__(self, robot: Robot, gait: Gait, gains: PDGains | None = None) -> None:
        self.robot = robot
        self.gait = gait
        self.running = gait.gait == "running"
        c = np.zeros(7)
        c[2] = 1.0
        c[3:] = phase_weights(robot)
        try:
            orbit = orbit_from_parameters(gait.gait, gait.parameters)
        except GaitFileError as exc:
            raise BadInput(f"gait parameters incomplete for simulation: {exc}") from None
        self.constraints = StanceConstraints(
            alpha=orbit.alpha, theta_plus=orbit.theta_plus, theta_minus=orbit.theta_minus, c=c
        )
        self.flight = None
        if isinstance(orbit, RunningOrbit):
            self.flight = FlightConstraints(orbit.alpha_flight, orbit.flight_duration)
        self.gains = gains or PDGains.critically_damped()
        self.nominal_duration = float(gait.metrics["step_duration"])
        self._fall_height = 0.3 * robot.segment_lengths()[0][0]
        leg = sum(robot.segment_lengths()[0])
        weight = robot.mass * robot.gravity_acceleration
        self.pull = PULL_TOLERANCE * weight  # [N]
        self._min_com_height = MIN_COM_HEIGHT * leg  # [m]
        rate = MAX_RATE * math.sqrt(robot.gravity_acceleration / leg)  # [rad/s]
        self._max_speed = np.array([rate * leg, rate * leg, *[rate] * 5])  # [m/s, rad/s]

    # ---- state <-> stance coordinates --------------------------------------------------
    def full_state(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) with the stance foot at the origin from z = (pitch, q_b, rates) (10,)."""
        robot = self.robot
        q = np.concatenate([[0.0, 0.0], z[:5]])
        q[:2] = -robot.foot_position(q, 0)
        J = robot.foot_jacobian(q, 0)
        v = np.concatenate([[0.0, 0.0], z[5:]])
        v[:2] = -J[:, 2:] @ z[5:]
        return q, v

    @staticmethod
    def reduced_state(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.concatenate([q[2:], v[2:]])

    # ---- phases ----------------------------------------------------------------------------
    def _bounds_failure(self, q: np.ndarray, v: np.ndarray) -> str:
        """Why a state is a fall or a divergence ("" when it is neither)."""
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return "the state is not finite (the closed loop diverged)"
        height = float(self.robot.com(q)[1])
        if height < self._min_com_height:
            return f"the robot fell (centre of mass {height:.3f} m above the ground)"
        fast = np.abs(v) > self._max_speed
        if fast.any():
            k = int(np.argmax(np.abs(v) / self._max_speed))
            name = self.robot.coordinates[k]
            bound = self._max_speed[k]
            return f"the closed loop diverged ({name} speed {v[k]:.3g}, bound {bound:.3g})"
        return ""

    def _integrate(self, rhs, x0, events, t_max):
        """solve_ivp bounded in time, work and state: (solution, "") or (None, the reason)."""
        failure = self._bounds_failure(x0[:7], x0[7:])
        if failure:
            return None, failure
        count = [0]

        def bounded(t, x):
            count[0] += 1
            if count[0] > MAX_EVALUATIONS:
                raise _Diverged(f"the integration needed over {MAX_EVALUATIONS} evaluations")
            reason = self._bounds_failure(x[:7], x[7:])
            if reason:
                raise _Diverged(reason)
            return rhs(t, x)

        for e in events:
            e.terminal = True
        try:
            sol = solve_ivp(
                bounded,
                (0.0, t_max),
                x0,
                method="DOP853",
                rtol=1e-10,
                atol=1e-10,
                events=events,
                dense_output=True,
            )
        except _Diverged as exc:
            return None, str(exc)
        except np.linalg.LinAlgError:
            return None, "the closed loop became singular (the robot fell)"
        return sol, ""

    def _stance(self, q0, v0, unilateral: bool = True):
        robot, cons, gains = self.robot, self.constraints, self.gains

        def rhs(_t, x):
            _, a, _ = stance_control(robot, cons, x[:7], x[7:], gains)
            return np.concatenate([x[7:], a])

        def touchdown(_t, x):  # walking: the swing foot reaches the ground
            return robot.foot_position(x[:7], 1)[1]

        def lift_off(_t, x):  # running: the normal force reaches zero
            return stance_control(robot, cons, x[:7], x[7:], gains)[2][1]

        def pulled(_t, x):  # walking: the ground would have to pull the stance foot down
            return stance_control(robot, cons, x[:7], x[7:], gains)[2][1] + self.pull

        def fell(_t, x):
            return x[1] - self._fall_height

        for event in (touchdown, lift_off, fell, pulled):  # solve_ivp's event protocol
            event.direction = -1  # type: ignore[attr-defined]
        ending = lift_off if self.running else touchdown
        events = [ending, fell] + ([touchdown] if self.running else [])
        if unilateral and not self.running:
            events.append(pulled)
        sol, failure = self._integrate(
            rhs, np.concatenate([q0, v0]), events, 4 * self.nominal_duration
        )
        if sol is None:
            return None, f"the stance phase did not end normally: {failure}"
        if not self.running and unilateral and len(sol.t_events[2]) > 0:
            x = sol.y_events[2][0]
            F = stance_control(robot, cons, x[:7], x[7:], gains)[2]
            return None, (
                f"the stance foot would need a pulling ground force (F_z {F[1]:.3g} N at "
                f"t = {sol.t_events[2][0]:.3f} s): a unilateral contact lifts off"
            )
        if sol.status != 1 or len(sol.t_events[0]) == 0:
            scuffed = self.running and len(sol.t_events[2]) > 0
            what = "swing foot hit the ground" if scuffed else "robot fell or stopped"
            return None, f"the stance phase did not end normally (the {what})"
        t_end = float(sol.t_events[0][0])
        min_fz, max_y, max_ratio = np.inf, 0.0, 0.0
        loaded = 0.01 * robot.mass * robot.gravity_acceleration
        for t in np.linspace(0.0, t_end, 40, endpoint=not self.running):  # F_z(lift-off) = 0
            x = sol.sol(t)
            _, _, F = stance_control(robot, cons, x[:7], x[7:], gains)
            y, *_ = cons.output_terms(x[:7], x[7:])
            min_fz, max_y = min(min_fz, float(F[1])), max(max_y, float(np.abs(y).max()))
            if F[1] > loaded:
                max_ratio = max(max_ratio, float(abs(F[0]) / F[1]))
        return (sol.y_events[0][0], t_end, min_fz, max_y, max_ratio), ""

    def _flight_phase(self, q0, v0):
        robot, cons, gains = self.robot, self.flight, self.gains

        def rhs(t, x):
            _, a = flight_control(robot, cons, x[:7], x[7:], t, gains)
            return np.concatenate([x[7:], a])

        def touchdown(_t, x):
            return robot.foot_position(x[:7], 1)[1]

        def scuff(t, x):  # the rear foot must stay up (after the first instants)
            return robot.foot_position(x[:7], 0)[1] + (1e-3 if t < 0.2 * cons.duration else 0.0)

        touchdown.direction = scuff.direction = -1
        sol, failure = self._integrate(
            rhs, np.concatenate([q0, v0]), [touchdown, scuff], 5 * cons.duration + 0.2
        )
        if sol is None:
            return None, f"the flight phase did not end normally: {failure}"
        if sol.status != 1 or len(sol.t_events[0]) == 0:
            return None, "the flight phase did not end with a touchdown of the front foot"
        max_y = 0.0
        t_end = float(sol.t_events[0][0])
        for t in np.linspace(0.0, t_end, 20):
            x = sol.sol(t)
            y, *_ = cons.output_terms(x[:7], x[7:], t)
            max_y = max(max_y, float(np.abs(y).max()))
        return (sol.y_events[0][0], t_end, max_y), ""

    # ---- one step ------------------------------------------------------------------------
    def step(self, q0: np.ndarray, v0: np.ndarray, *, unilateral: bool = True):
        """One step to the next touchdown: ((q-, v-, record), "") or (None, failure).

        ``unilateral``: a pulling ground force ends a walking step as a failure (False for
        the Poincaré map, a property of the bilateral closed loop near the orbit).
        """
        robot = self.robot
        stance_x = float(robot.foot_position(q0, 0)[0])
        out, failure = self._stance(q0, v0, unilateral)
        if out is None:
            return None, failure
        x, duration, min_fz, max_y, ratio = out
        if self.running:
            flight, failure = self._flight_phase(x[:7], x[7:])
            if flight is None:
                return None, failure
            x, t_flight, max_y_flight = flight
            duration += t_flight
            max_y = max(max_y, max_y_flight)
        q, v = x[:7], x[7:]
        length = float(robot.foot_position(q, 1)[0] - stance_x)
        record = StepRecord(duration, length, length / duration, min_fz, max_y, ratio)
        return (q, v, record), ""

    def touchdown(self, q: np.ndarray, v: np.ndarray):
        """The impact map of the gait, legs not relabelled."""
        return (running_touchdown if self.running else walking_impact)(self.robot, q, v)

    def poincare(self, z: np.ndarray) -> np.ndarray:
        """P(z): the next post-impact reduced state."""
        q, v = self.full_state(z)
        out, failure = self.step(q, v, unilateral=False)
        if out is None:
            raise ComputationFailed(f"Poincaré map: {failure}")
        q, v, _ = out
        hit = self.touchdown(q, v)
        return self.reduced_state(self.robot.swap_legs(q), self.robot.swap_legs(hit.v_plus))

    def poincare_jacobian(self, z: np.ndarray, eps: float = 1e-6) -> np.ndarray:
        """Central-difference Jacobian of P at z (10 x 10)."""
        J = np.zeros((z.size, z.size))
        for i in range(z.size):
            dz = np.zeros_like(z)
            dz[i] = eps
            J[:, i] = (self.poincare(z + dz) - self.poincare(z - dz)) / (2 * eps)
        return J


def simulate(
    gait: Gait,
    robot: Robot | None = None,
    *,
    steps: int = 10,
    perturbation: float = 0.0,
    seed: int = 0,
    gains: PDGains | None = None,
    eigenvalues: bool = True,
    progress=None,
) -> SimulationResult:
    """Simulate ``steps`` steps from the gait's post-impact state (optionally perturbed by a
    random reduced-state offset of norm ``perturbation``); then the Poincaré eigenvalues."""
    if steps < 1:
        raise BadInput(f"--steps must be at least 1, got {steps}")
    robot = robot or robot_of(gait)
    sim = GaitSimulator(robot, gait, gains)
    traj = gait.trajectory
    z0 = GaitSimulator.reduced_state(traj.q[0], traj.v[0])
    if perturbation:
        d = np.random.default_rng(seed).normal(size=z0.size)
        z0 = z0 + perturbation * d / np.linalg.norm(d)
    q, v = sim.full_state(z0)
    records, states, failure = [], [z0], ""
    for k in range(steps):
        out, failure = sim.step(q, v)
        if out is None:
            failure = f"step {k + 1}: {failure}"
            break
        q_pre, v_pre, record = out
        records.append(record)
        hit = sim.touchdown(q_pre, v_pre)
        if not hit.admissible:
            failure = f"step {k + 1}: impact not admissible (impulse {hit.impulse})"
            break
        q, v = robot.swap_legs(q_pre), robot.swap_legs(hit.v_plus)
        q[:2] -= robot.foot_position(q, 0)  # put the new stance foot at the origin
        states.append(GaitSimulator.reduced_state(q, v))
        if progress:
            progress(k + 1, steps, record)
    eig = None
    if eigenvalues and not failure:
        z_star = GaitSimulator.reduced_state(traj.q[0], traj.v[0])
        eig = np.linalg.eigvals(sim.poincare_jacobian(z_star))
        eig = eig[np.argsort(-np.abs(eig))]
    return SimulationResult(
        steps=records,
        expected_duration=float(gait.metrics["step_duration"]),
        expected_speed=float(gait.metrics["step_length"] / gait.metrics["step_duration"]),
        delta_squared=float(gait.metrics["delta"]) ** 2,
        eigenvalues=eig,
        final_state=(q, v),
        failure=failure,
        post_impact_states=states,
        gait=gait.gait,
        pull=sim.pull,
    )
