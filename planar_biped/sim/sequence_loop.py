"""Full-order closed loop of a gait sequence: source gait, transition steps, target gait.

The 7-DOF Pinocchio model runs under the input-output linearizing + PD controller of
:mod:`planar_biped.sim.controller`, one :class:`~planar_biped.sim.closed_loop.GaitSimulator`
per step (``steps_before`` steps of the source gait, the transition steps, ``steps_after``
steps of the target gait), so the virtual constraints switch at the touchdown impacts (and, inside a
running step, at lift-off: stance then flight constraints). Nothing of the zero-dynamics
reduction is used. After every impact the relabelled post-impact state, in the reduced
stance coordinates z = (pitch, q_b, pitch_dot, qb_dot) of :class:`GaitSimulator`, is
compared with the nominal start of the step that follows (the source orbit's, the next
transition step's, or the target orbit's post-impact state): its Euclidean distance
[rad, rad/s] measures how far the hybrid closed loop is from the planned motion.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from planar_biped.errors import BadInput
from planar_biped.gait import robot_of
from planar_biped.model.robot import Robot
from planar_biped.sequence import Sequence
from planar_biped.sim.closed_loop import GaitSimulator, StepRecord
from planar_biped.sim.controller import PDGains

MATCH_TOLERANCE = 5e-3  # relative duration and speed error of the target gait's steps (0.5 %)
# [m g] a normal force this small below zero counts as zero: the optimal gaits start (walking)
# or end (running) their stance at F_z = 0, met by the optimizer to its tolerance
FORCE_TOLERANCE = 1e-4


@dataclass(frozen=True)
class SequenceStepRecord:
    """One simulated step of a sequence: which ``gait`` ("walking", "running", or
    "transition k (<kind>)"), its :class:`StepRecord` and the distance of the post-impact
    state after it from the nominal start of the next step [rad, rad/s]."""

    gait: str
    record: StepRecord
    post_impact_distance: float


@dataclass(frozen=True)
class SequenceSimulation:
    """The simulated steps, the target orbit's step duration [s] and speed [m/s]."""

    direction: str
    steps: list[SequenceStepRecord]
    target_gait: str
    target_duration: float
    target_speed: float
    failure: str = ""
    mu: float = 0.8
    weight: float = 1.0  # [N] m g of the robot

    def target_errors(self) -> list[tuple[float, float]]:
        """Relative (duration, speed) errors of the target gait's steps, in order."""
        return [
            (s.record.duration / self.target_duration - 1, s.record.speed / self.target_speed - 1)
            for s in self.steps
            if s.gait == self.target_gait
        ]

    def matches_target(self, from_step: int = 2) -> bool:
        """Target steps from the ``from_step``-th on within 0.5 % in duration and speed."""
        errors = self.target_errors()[from_step - 1 :]
        return bool(errors) and all(max(map(abs, e)) <= MATCH_TOLERANCE for e in errors)

    def friction_held(self) -> bool:
        """F_z >= 0 (to 1e-4 m g) and |F_x| <= mu F_z (where F_z > 1 % m g) in every stance."""
        return all(
            s.record.min_normal_force >= -FORCE_TOLERANCE * self.weight
            and s.record.max_friction_ratio <= self.mu
            for s in self.steps
        )

    def report(self) -> str:
        """One line per step, then the target orbit and whether its steps were reached."""
        lines = [
            f"{self.direction}: {len(self.steps)} steps simulated; target {self.target_gait} "
            f"orbit: step {self.target_duration:.5f} s, speed {self.target_speed:.5f} m/s"
        ]
        for k, s in enumerate(self.steps, 1):
            r = s.record
            lines.append(
                f"step {k:2d} {s.gait:22s} duration {r.duration:.5f} s, speed {r.speed:.5f} "
                f"m/s, min F_z {r.min_normal_force:7.1f} N, max |F_x|/F_z "
                f"{r.max_friction_ratio:.3f}, max |y| {r.max_output_error:.1e} rad, "
                f"post-impact distance {s.post_impact_distance:.2e}"
            )
        errors = self.target_errors()
        if errors:
            d, v = errors[-1]
            lines.append(
                f"last {self.target_gait} step vs its orbit: duration {100 * d:+.3f} %, speed "
                f"{100 * v:+.3f} %; from the 2nd {self.target_gait} step on within 0.5 %: "
                f"{'yes' if self.matches_target() else 'no'}"
            )
        lines.append(
            f"F_z >= 0 and friction cone (mu {self.mu}) held: "
            f"{'yes' if self.friction_held() else 'no'}"
        )
        if self.failure:
            lines.append(f"simulation stopped: {self.failure}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """The report as JSON-ready data (``simulate --report``)."""
        return {
            "direction": self.direction,
            "target": {
                "gait": self.target_gait,
                "step_duration": self.target_duration,
                "speed": self.target_speed,
            },
            "steps": [
                {"gait": s.gait, **asdict(s.record), "post_impact_distance": s.post_impact_distance}
                for s in self.steps
            ],
            "target_errors": [{"duration": d, "speed": v} for d, v in self.target_errors()],
            "matches_target": self.matches_target(),
            "friction_held": self.friction_held(),
            "failure": self.failure,
        }


def simulate_sequence(
    sequence: Sequence,
    robot: Robot | None = None,
    *,
    steps_before: int = 3,
    steps_after: int = 5,
    perturbation: float = 0.0,
    seed: int = 0,
    gains: PDGains | None = None,
    progress=None,
) -> SequenceSimulation:
    """Simulate the sequence from the source gait's post-impact state (optionally perturbed
    by a random reduced-state offset of norm ``perturbation``, as :func:`simulate`)."""
    for name, n in (("--steps-before", steps_before), ("--steps-after", steps_after)):
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise BadInput(f"{name} must be a whole number >= 0, got {n!r}")
    robot = robot or robot_of(sequence.source)
    source, target = sequence.source, sequence.target
    schedule = [(source.gait, source)] * steps_before
    schedule += [
        (f"transition {k} ({s.kind})", s.as_gait(sequence)) for k, s in enumerate(sequence.steps, 1)
    ]
    schedule += [(target.gait, target)] * steps_after
    simulators = {id(g): GaitSimulator(robot, g, gains) for _, g in schedule}
    nominal = [
        GaitSimulator.reduced_state(g.trajectory.q[0], g.trajectory.v[0]) for _, g in schedule
    ]
    nominal.append(GaitSimulator.reduced_state(target.trajectory.q[0], target.trajectory.v[0]))
    z = nominal[0]
    if perturbation:
        d = np.random.default_rng(seed).normal(size=z.size)
        z = z + perturbation * d / np.linalg.norm(d)
    q, v = simulators[id(schedule[0][1])].full_state(z)
    records, failure = [], ""
    for i, (label, gait) in enumerate(schedule):
        sim = simulators[id(gait)]
        out, failure = sim.step(q, v)
        if out is None:
            failure = f"step {i + 1} ({label}): {failure}"
            break
        q_pre, v_pre, record = out
        hit = sim.touchdown(q_pre, v_pre)
        if not hit.admissible:
            failure = f"step {i + 1} ({label}): impact not admissible (impulse {hit.impulse})"
            break
        q, v = robot.swap_legs(q_pre), robot.swap_legs(hit.v_plus)
        q[:2] -= robot.foot_position(q, 0)  # the new stance foot at the origin
        distance = float(np.linalg.norm(GaitSimulator.reduced_state(q, v) - nominal[i + 1]))
        records.append(SequenceStepRecord(label, record, distance))
        if progress:
            progress(i + 1, len(schedule), label)
    return SequenceSimulation(
        direction=sequence.direction,
        steps=records,
        target_gait=target.gait,
        target_duration=float(target.metrics["step_duration"]),
        target_speed=float(target.metrics["step_length"] / target.metrics["step_duration"]),
        failure=failure,
        mu=sequence.mu,
        weight=robot.mass * robot.gravity_acceleration,
    )
