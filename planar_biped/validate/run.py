"""The closed loop in MuJoCo: plant stepped by MuJoCo, torques from the nominal controller.

Events, judged on the measured state each time step (timestep dt [s]):

- touchdown: the swing foot's point reaches z = 0 (walking: once past mid-stance, s > 0.5;
  running: in flight); its time and foot position are interpolated linearly inside the
  time step. The step ends there and the legs exchange roles (no relabelling of MuJoCo's
  state: the controller relabels). MuJoCo's soft contact does the impact.
- running lift-off: the normal force the controller predicts (pinned-foot KKT) reaches zero
  once past mid-stance; the flight controller runs on from there, t since lift-off
  interpolated like a touchdown.

Perturbations of the plant only (the controller keeps the nominal model): a torque delay
(the plant gets the torque computed ``delay`` [s] before), optionally compensated
(the torque computed at the nominal model's prediction one delay ahead), a push (a horizontal force
impulse [N s] on the trunk's centre of mass, spread over ``duration`` [s], from mid-stance
s = 0.5 of a given step), and mass errors (a :class:`MujocoBiped` built with ``mass_scale``);
and sensor noise on the state the controller sees (its phase and the lift-off it predicts
use that measured state; touchdown, the feet and the step's figures the true one).
Contact forces are MuJoCo's (``mj_contactForce``), in the world frame, averaged over 1 ms
(MuJoCo's stiff contact chatters at the micrometre level) before anything is judged.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from planar_biped.validate.control import NominalController
from planar_biped.validate.engine import require_mujoco
from planar_biped.validate.model import MujocoBiped

AVERAGE = 1e-3  # [s] window of the contact-force average
SETTLE = 2e-3  # [s] at least; 3 contact time constants (solref): stance is judged after ...
LOADED = 0.01  # [weight] ... and friction where the averaged F_z exceeds this
MIN_COM_HEIGHT = 0.4  # [leg length] the centre of mass below this: a fall
LONGEST_STEP = 3.0  # [nominal step durations] a step not ended by then: a fall
MAX_TORQUE = 100.0  # [URDF effort limits] a torque beyond: the controller diverged


@dataclass(frozen=True)
class Push:
    """A horizontal impulse [N s] (+x forward) on the trunk's centre of mass at mid-stance
    (s = 0.5) of step ``step`` (1-based), spread over ``duration`` [s]."""

    impulse: float
    step: int = 5
    duration: float = 0.01


@dataclass(frozen=True)
class StepResult:
    """One step in MuJoCo: duration [s], length [m] and speed [m/s] between touchdowns,
    cot of the applied torques (eq. 6), max |u| [N m]; on the stance foot, from max(2 ms, 3 solref)
    after touchdown to the end of stance (1 ms averages): the largest |F_x| / F_z, the smallest
    normal force [N] and the slip [m]; in the touchdown impact (before that): the
    largest |F_x| / F_z and the slip [m] of the touching foot; flight time [s] and the
    largest virtual-constraint error [rad]."""

    duration: float
    length: float
    speed: float
    cot: float
    u_max: float
    friction_ratio: float
    min_normal_force: float
    slip: float
    impact_friction_ratio: float
    impact_slip: float
    flight_duration: float
    max_output_error: float


@dataclass
class _Accumulator:
    """What one step collects while it runs."""

    t_start: float
    x_start: float
    energy: float = 0.0  # [J] of the electric power's positive part
    u_max: float = 0.0
    y_max: float = 0.0
    lift_off: float | None = None
    t: list = field(default_factory=list)
    force: list = field(default_factory=list)  # (F_x, F_z) of each foot, averaged [N]
    foot_x: list = field(default_factory=list)  # stance foot x [m]


@dataclass
class Trace:
    """Samples for a figure: time [s], q (n x 7), applied u (n x 4), stance foot (n,) and
    averaged foot forces (n x 2 x 2: foot, (F_x, F_z)) [N]."""

    t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    u: list = field(default_factory=list)
    leg: list = field(default_factory=list)
    force: list = field(default_factory=list)


def foot_forces(plant: MujocoBiped) -> np.ndarray:
    """World (F_x, F_z) [N] of the ground on each foot (2x2), from MuJoCo's contacts."""
    mujoco = require_mujoco()
    m, d = plant.model, plant.data
    out = np.zeros((2, 2))
    f6 = np.zeros(6)
    for i in range(d.ncon):
        contact = d.contact[i]
        for leg in range(2):
            geom = plant.foot_geom[leg]
            if geom in (contact.geom[0], contact.geom[1]):
                mujoco.mj_contactForce(m, d, i, f6)
                sign = 1.0 if contact.geom[1] == geom else -1.0
                world = sign * contact.frame.reshape(3, 3).T @ f6[:3]
                out[leg] += world[[0, 2]]
    return out


class MujocoLoop:
    """The hybrid closed loop of one gait in MuJoCo (plant) with a nominal controller."""

    def __init__(
        self,
        plant: MujocoBiped,
        controller: NominalController,
        *,
        running: bool,
        nominal_duration: float,
        c_P: float,
        delay: float = 0.0,
        push: Push | None = None,
        noise: tuple[float, float] = (0.0, 0.0),
        seed: int = 0,
        compensate: bool = False,
        trace_every: int = 0,
    ) -> None:
        self.plant, self.ctrl, self.running = plant, controller, running
        self.dt = float(plant.model.opt.timestep)
        self.nominal_duration, self.c_P, self.push = nominal_duration, c_P, push
        robot = plant.robot
        self.weight = robot.mass * robot.gravity_acceleration
        self.effort = float(np.max(robot.effort_limits))  # [N m]
        self.leg_length = float(sum(robot.segment_lengths()[0]))
        self.delay_steps = round(delay / self.dt)
        self.compensate = compensate and self.delay_steps > 0
        self.buffer: deque = deque(maxlen=self.delay_steps + 1)  # torques sent, oldest first
        self.noise = (float(noise[0]), float(noise[1]))
        self.rng = np.random.default_rng(seed)
        self.n_average = max(1, round(AVERAGE / self.dt))
        self.trace = Trace() if trace_every else None
        self.trace_every = trace_every
        model = plant.model
        self.root = int(model.body_rootid[plant.foot_body[0]])  # the planar root body
        self.trunk = int(np.flatnonzero(model.body_parentid == self.root)[0])  # URDF root link

    # ---- commands ----------------------------------------------------------------------
    def _command(self, q, v, leg, flight_t):
        """(u, F or None, max |y|) for the current phase; F the stance foot's force [N] the
        nominal model predicts now. With delay compensation u is computed at the state one
        delay ahead (:meth:`NominalController.predict`)."""
        if self.compensate and self.buffer:
            q, v, ahead, flight_ahead, F = self.ctrl.predict(
                q, v, leg, flight_t, self._queued(), self.dt, running=self.running
            )
            if flight_ahead is None:
                u, _, y = self.ctrl.stance(q, v, ahead)
                return u, (F if flight_t is None else None), y
            u, y = self.ctrl.flight(q, v, ahead, flight_ahead)
            return u, (F if flight_t is None else None), y
        if flight_t is None:
            return self.ctrl.stance(q, v, leg)
        u, y = self.ctrl.flight(q, v, leg, flight_t)
        return u, None, y

    def _queued(self) -> np.ndarray:
        """The torques (delay_steps x 4) the plant gets from now on, before one sent now
        (at the start, the first torque sent, held until the buffer fills)."""
        b = list(self.buffer)
        return np.array([b[0]] * (self.delay_steps + 1 - len(b)) + b[1:])

    def _push_force(self, t: float, push_start: float | None) -> float:
        if push_start is None or not push_start <= t < push_start + self.push.duration:
            return 0.0
        return self.push.impulse / self.push.duration

    # ---- one step's figures --------------------------------------------------------------
    def _close(self, acc: _Accumulator, t_end: float, x_end: float, leg: int) -> StepResult:
        t = np.array(acc.t)
        force = np.array(acc.force).reshape(-1, 2, 2)
        stance_end = acc.lift_off if acc.lift_off is not None else t_end
        settle = max(SETTLE, 3.0 * self.plant.contact.solref)  # the impact's transient [s]
        interior = (t >= acc.t_start + settle) & (t <= stance_end - SETTLE)
        impact = t < acc.t_start + settle
        fz = force[interior, leg, 1]
        ratio = self._ratio(force[interior, leg])
        foot_x = np.array(acc.foot_x)
        duration = t_end - acc.t_start
        length = x_end - acc.x_start
        robot = self.plant.robot
        return StepResult(
            duration=duration,
            length=length,
            speed=length / duration,
            cot=acc.energy / (robot.mass * robot.gravity_acceleration * length),
            u_max=acc.u_max,
            friction_ratio=ratio,
            min_normal_force=float(fz.min()) if fz.size else math.nan,
            slip=float(np.ptp(foot_x[interior])) if interior.any() else 0.0,
            impact_friction_ratio=self._ratio(force[impact, leg]),
            impact_slip=float(np.ptp(foot_x[impact])) if impact.any() else 0.0,
            flight_duration=0.0 if acc.lift_off is None else t_end - acc.lift_off,
            max_output_error=acc.y_max,
        )

    def _ratio(self, force: np.ndarray) -> float:
        """The largest |F_x| / F_z of (F_x, F_z) rows (n x 2) where F_z is loaded."""
        loaded = force[:, 1] > LOADED * self.weight
        if not loaded.any():
            return math.nan
        return float((np.abs(force[loaded, 0]) / force[loaded, 1]).max())

    def _failure(self, q: np.ndarray, v: np.ndarray, t: float, acc: _Accumulator) -> str:
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return "the state is not finite (the closed loop diverged)"
        com_z = float(self.ctrl.nominal.data.subtree_com[self.root][2])
        if com_z < MIN_COM_HEIGHT * self.leg_length:
            return f"the robot fell (centre of mass {com_z:.3f} m above the ground)"
        if t - acc.t_start > LONGEST_STEP * self.nominal_duration:
            return f"no touchdown within {LONGEST_STEP:g} nominal step durations (stopped or fell)"
        return ""

    def run(self, q0: np.ndarray, v0: np.ndarray, steps: int) -> tuple[list[StepResult], str]:
        """Simulate from (q0, v0) (leg 0 on the ground, t = 0 just after touchdown) until
        ``steps`` touchdowns or a fall: (the steps, the failure or "")."""
        try:
            return self._run(q0, v0, steps)
        except np.linalg.LinAlgError:
            return self._steps, "the controller became singular (the robot fell)"

    def _run(self, q0, v0, steps):
        mujoco = require_mujoco()
        plant, ctrl, dt = self.plant, self.ctrl, self.dt
        plant.set_state(q0, v0)
        mujoco.mj_forward(plant.model, plant.data)
        leg, flight_t0, push_start = 0, None, None
        self._steps: list[StepResult] = []
        ring: deque = deque(maxlen=self.n_average)  # foot forces of the last 1 ms
        ring_sum = np.zeros((2, 2))
        buffer = self.buffer
        buffer.clear()
        acc = None
        prev = None  # (t, swing foot (x, z), predicted F_z) at the previous time step
        while len(self._steps) < steps:
            t = float(plant.data.time)
            q_true, v_true = plant.state()
            mujoco.mj_kinematics(plant.model, plant.data)  # the true feet at t
            q, v = self._measured(q_true, v_true)
            flight_t = None if flight_t0 is None else t - flight_t0
            u, F, y = self._command(q, v, leg, flight_t)
            swing = plant.foot_position(1 - leg)
            if acc is None:
                acc = _Accumulator(t_start=t, x_start=float(plant.foot_position(leg)[0]))
            failure = self._failure(q, v, t, acc)
            if failure:
                return self._steps, f"step {len(self._steps) + 1}: {failure}"
            s = ctrl.phase(q, leg) if flight_t is None else 1.0
            if self.running and flight_t is None and s > 0.5 and F[1] <= 0.0 and prev:
                w = prev[2] / (prev[2] - F[1]) if prev[2] > F[1] else 1.0
                flight_t0 = acc.lift_off = prev[0] + w * dt
                u, F, y = self._command(q, v, leg, t - flight_t0)
            elif (
                swing[1] <= 0.0
                and prev
                and (flight_t is not None or (s > 0.5 and not self.running))
            ):
                h0 = prev[1][1]
                w = h0 / (h0 - swing[1]) if h0 > swing[1] else 1.0
                t_td = prev[0] + w * dt
                x_td = float(prev[1][0] + w * (swing[0] - prev[1][0]))
                self._steps.append(self._close(acc, t_td, x_td, leg))
                leg, flight_t0 = 1 - leg, None
                acc = _Accumulator(t_start=t_td, x_start=x_td)
                u, F, y = self._command(q, v, leg, None)
                swing = plant.foot_position(1 - leg)
                if len(self._steps) >= steps:
                    break
            if self.push and push_start is None and len(self._steps) + 1 == self.push.step:
                push_start = t if (flight_t0 is None and s >= 0.5) else None
            if not np.all(np.abs(u) < MAX_TORQUE * self.effort):  # also False for NaN
                return self._steps, f"step {len(self._steps) + 1}: the torques diverged"
            buffer.append(u)
            u_applied = buffer[0]
            plant.set_torques(u_applied)
            plant.data.xfrc_applied[self.trunk, 0] = self._push_force(t, push_start)
            stance_x = float(plant.foot_position(leg)[0])
            mujoco.mj_step(plant.model, plant.data)
            if plant.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
                return self._steps, f"step {len(self._steps) + 1}: MuJoCo's integration diverged"
            forces = foot_forces(plant)
            if len(ring) == ring.maxlen:
                ring_sum -= ring[0]
            ring.append(forces)
            ring_sum += forces
            self._account(acc, t, u_applied, v_true, y, ring_sum / len(ring), stance_x)
            prev = (t, swing, F[1] if F is not None else 0.0)
            if self.trace is not None and round(t / dt) % self.trace_every == 0:
                self._record(t, q_true, u_applied, leg, acc.force[-1])
        return self._steps, ""

    def _measured(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The state the controller sees: (q, v) plus Gaussian sensor noise of standard
        deviations ``noise`` ([m, rad], [m/s, rad/s]) in every coordinate."""
        if self.noise == (0.0, 0.0):
            return q, v
        return q + self.rng.normal(0, self.noise[0], 7), v + self.rng.normal(0, self.noise[1], 7)

    def _account(self, acc, t, u, v, y, force, stance_x) -> None:
        """Add the time step [t, t + dt] to the step's sums (power at its start)."""
        power = np.maximum(self.c_P * u**2 + u * v[3:], 0.0)
        acc.energy += float(power.sum()) * self.dt
        acc.u_max = max(acc.u_max, float(np.abs(u).max()))
        acc.y_max = max(acc.y_max, y)
        acc.t.append(t)
        acc.force.append(force)
        acc.foot_x.append(stance_x)

    def _record(self, t, q, u, leg, force) -> None:
        tr = self.trace
        tr.t.append(t)
        tr.q.append(q)
        tr.u.append(u.copy())
        tr.leg.append(leg)
        tr.force.append(force)
