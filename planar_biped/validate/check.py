"""The MuJoCo model checked against Pinocchio before anything runs on it.

Two engines, two parsers of the same URDF: total mass, mass matrix M(q), bias forces
C(q, v) v + g(q), foot points, foot Jacobians and J-dot v must agree to ``tolerance``
(relative; 1e-9 by default, they agree to about 1e-16) at the gait's samples (each leg on
the ground in turn) and at random states. A model that differs is refused: whatever it
simulated would not be the gait's robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planar_biped.gait import Gait
from planar_biped.model.robot import Robot
from planar_biped.validate.engine import ModelMismatch, require_mujoco
from planar_biped.validate.model import MujocoBiped

TOLERANCE = 1e-9  # [relative]
SAMPLES = 12  # gait samples checked (evenly spaced), each with either leg on the ground
RANDOM_STATES = 12


@dataclass(frozen=True)
class ModelCheck:
    """Largest relative differences MuJoCo vs Pinocchio, and the number of states compared."""

    mass: float
    mass_matrix: float
    bias: float
    feet: float
    jacobian: float
    drift: float
    states: int

    def worst(self) -> tuple[str, float]:
        """(name, value) of the largest difference."""
        items = {k: v for k, v in self.to_dict().items() if k != "states"}
        name = max(items, key=items.get)
        return name, items[name]

    def to_dict(self) -> dict[str, float]:
        return {
            "mass": self.mass,
            "mass_matrix": self.mass_matrix,
            "bias": self.bias,
            "feet": self.feet,
            "jacobian": self.jacobian,
            "drift": self.drift,
            "states": self.states,
        }


def _rel(a: np.ndarray, b: np.ndarray, scale: float) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / scale)


def check_states(gait: Gait, robot: Robot, *, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """(q, v) pairs: gait samples with either leg on the ground, then random states
    (samples offset by N(0, 0.3 rad) in every coordinate, rates N(0, 2 rad/s))."""
    traj = gait.trajectory
    picks = np.linspace(0, len(traj.t) - 1, SAMPLES).astype(int)
    states = [(traj.q[i], traj.v[i]) for i in picks]
    states += [(robot.swap_legs(q), robot.swap_legs(v)) for q, v in list(states)]
    rng = np.random.default_rng(seed)
    for i in rng.choice(len(traj.t), RANDOM_STATES):
        states.append((traj.q[i] + rng.normal(0, 0.3, 7), rng.normal(0, 2.0, 7)))
    return states


def compare(biped: MujocoBiped, robot: Robot, states: list) -> ModelCheck:
    """The differences MuJoCo vs Pinocchio over ``states`` (relative to each quantity's
    largest entry; feet relative to the leg length)."""
    mujoco = require_mujoco()
    leg_length = float(sum(robot.segment_lengths()[0]))
    mass = abs(mujoco.mj_getTotalmass(biped.model) - robot.mass) / robot.mass
    err = dict(mass_matrix=0.0, bias=0.0, feet=0.0, jacobian=0.0, drift=0.0)
    for q, v in states:
        q, v = np.asarray(q, float), np.asarray(v, float)
        biped.update(q, v)
        M = robot.mass_matrix(q)
        h = robot.nonlinear_effects(q, v)
        err["mass_matrix"] = max(err["mass_matrix"], _rel(biped.mass_matrix(), M, abs(M).max()))
        err["bias"] = max(err["bias"], _rel(biped.bias(), h, abs(h).max()))
        for leg in range(2):
            p = robot.foot_position(q, leg)
            J = robot.foot_jacobian(q, leg)
            dv = robot.foot_drift(q, v, leg)
            err["feet"] = max(err["feet"], _rel(biped.foot_position(leg), p, leg_length))
            err["jacobian"] = max(err["jacobian"], _rel(biped.foot_jacobian(leg), J, leg_length))
            scale = max(abs(dv).max(), robot.gravity_acceleration)
            err["drift"] = max(err["drift"], _rel(biped.foot_drift(leg), dv, scale))
    return ModelCheck(mass=mass, states=len(states), **err)


def check_model(
    biped: MujocoBiped, robot: Robot, gait: Gait, *, tolerance: float = TOLERANCE, seed: int = 0
) -> ModelCheck:
    """Compare, and raise :class:`ModelMismatch` (one line) when any difference exceeds
    ``tolerance``; returns the differences otherwise."""
    result = compare(biped, robot, check_states(gait, robot, seed=seed))
    name, value = result.worst()
    if not value <= tolerance:
        raise ModelMismatch(
            f"the MuJoCo model of {robot.name} differs from Pinocchio's ({name} off by "
            f"{value:.3g} relative, tolerance {tolerance:g}): MuJoCo reads this URDF "
            "differently, so it cannot validate the gait"
        )
    return result
