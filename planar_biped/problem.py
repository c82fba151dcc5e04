"""What the walking and running NLPs share: solving at a speed and sampling the result.

A subclass builds ``self.nlp`` (:class:`~planar_biped.nlp.NLP`) and ``self.outputs`` (a
function of the variables and parameters whose outputs include every field of its orbit
dataclass, ``cot`` and the slack integrands), and provides ``guess(speed)`` and the
``sample(problem, orbit, solution, ...)`` that turns an orbit into a gait.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from planar_biped.gait import Gait
from planar_biped.nlp import NLP, Solution
from planar_biped.quadrature import gauss_legendre
from planar_biped.robot import Robot
from planar_biped.zero_dynamics import RobotFunctions, StanceZeroDynamics


class GaitProblem:
    """Base of :class:`~planar_biped.walking.WalkingProblem` and the running one."""

    orbit_type: ClassVar[type]
    sample: ClassVar[Callable[..., Gait]]
    nlp: NLP

    def __init__(
        self, robot: Robot, *, degree: int, nodes: int, functions: RobotFunctions | None
    ) -> None:
        """The stance-phase parts both gaits share: the zero dynamics and the quadrature."""
        self.robot = robot
        self.degree = degree
        self.functions = functions or RobotFunctions(robot)
        self.zd = StanceZeroDynamics(self.functions, degree)
        self.quadrature = gauss_legendre(nodes)

    def guess(self, speed: float) -> np.ndarray:
        raise NotImplementedError

    def output_values(
        self, x: np.ndarray, speed: float, c_P: float = 0.0, mu: float = 0.8
    ) -> dict[str, Any]:
        """The named outputs at a variable vector (scalars as float, the rest as arrays)."""
        values = self.outputs(x, [speed, c_P, mu])
        out = {}
        for name, value in zip(self.outputs.name_out(), values, strict=True):
            array = np.asarray(value)
            out[name] = float(array.ravel()[0]) if array.size == 1 else array
        return out

    def solve(
        self,
        speed: float,
        *,
        c_P: float,
        mu: float = 0.8,
        guess: np.ndarray | None = None,
        multipliers: dict | None = None,
    ) -> tuple[Solution, Any]:
        """Run IPOPT at one speed [m/s]; returns the raw solution and its orbit parameters."""
        x0 = self.guess(speed) if guess is None else guess
        solution = self.nlp.solve(x0, {"speed": speed, "c_P": c_P, "mu": mu}, multipliers)
        out = self.output_values(solution.x, speed, c_P, mu)
        fields = dataclasses.fields(self.orbit_type)
        return solution, self.orbit_type(**{f.name: out[f.name] for f in fields})

    def optimize(
        self,
        speed: float,
        *,
        c_P: float,
        mu: float = 0.8,
        guess: np.ndarray | None = None,
        multipliers: dict | None = None,
        urdf_given: str | None = None,
    ) -> Gait:
        """Solve and sample: the gait with its metrics and honest ``converged`` flag."""
        solution, orbit = self.solve(speed, c_P=c_P, mu=mu, guess=guess, multipliers=multipliers)
        return type(self).sample(self, orbit, solution, speed=speed, c_P=c_P, mu=mu,
                                 urdf_given=urdf_given)  # fmt: skip
