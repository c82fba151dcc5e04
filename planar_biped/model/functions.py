"""The CasADi functions of the 7-DOF model that the gait NLPs are built from.

Built from the CasADi mirror of Pinocchio (:mod:`planar_biped.model.symbolic`), so IPOPT gets
exact derivatives; every output is tested against Pinocchio at random states
(``tests/model/test_functions.py``).
"""

from __future__ import annotations

import functools
from collections.abc import Iterable
from typing import Any

import casadi as ca

from planar_biped.model.robot import Robot
from planar_biped.model.symbolic import SymbolicModel


class RobotFunctions:
    """CasADi functions of the 7-DOF model: kinematics, dynamics, momentum, impact.

    ``kinematics(q) -> (foot0 (2), foot1 (2), com (2))`` world x-z [m];
    ``dynamics(q, v) -> (M, h, J0, J1, J0dot v, J1dot v)``; ``momentum(q, v, point) -> L``
    [kg m^2/s] about a world (x, z) point; ``impact(q, v-) -> (v+, Lambda (2) [N s], foot0
    velocity after)`` for foot 1 touching down (rigid, inelastic; Westervelt et al. 2007,
    section 3.4.2). ``centroidal(q, v) -> (com velocity (2), L about the COM)``.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        sym = SymbolicModel(robot.model)
        q, v = sym.q, ca.SX.sym("v", 7)
        point = ca.SX.sym("point", 2)
        feet = [sym.frame_position(leg.foot_frame_id)[[0, 2]] for leg in robot.legs]
        com = sym.com()[[0, 2]]
        self.kinematics = ca.Function(
            "kinematics", [q], merged([feet[0], feet[1], com]), ["q"], ["foot0", "foot1", "com"]
        )
        J = [ca.jacobian(f, q) for f in feet]
        drift = [ca.jtimes(Jk @ v, q, v) for Jk in J]
        M, h = sym.mass_matrix(), sym.nonlinear_effects(v)
        self.dynamics = ca.Function(
            "dynamics",
            [q, v],
            merged([M, h, J[0], J[1], drift[0], drift[1]]),
            ["q", "v"],
            ["M", "h", "J0", "J1", "drift0", "drift1"],
        )
        self.momentum = ca.Function(
            "momentum",
            [q, v, point],
            merged([sym.angular_momentum_y(v, point)]),
            ["q", "v", "point"],
            ["L"],
        )
        com_velocity = ca.jacobian(com, q) @ v
        self.centroidal = ca.Function(
            "centroidal",
            [q, v],
            merged([com_velocity, sym.angular_momentum_y(v, com)]),
            ["q", "v"],
            ["com_velocity", "L_com"],
        )
        # impact of foot 1: Lambda = -(J1 M^-1 J1^T)^-1 J1 v-, v+ = v- + M^-1 J1^T Lambda
        MinvJt = ca.solve(M, J[1].T)
        impulse = -ca.solve(J[1] @ MinvJt, J[1] @ v)
        v_plus = v + MinvJt @ impulse
        self.impact = ca.Function(
            "impact",
            [q, v],
            merged([v_plus, impulse, J[0] @ v_plus]),
            ["q", "v_minus"],
            ["v_plus", "impulse", "foot0_velocity"],
        )


def merged(outputs: Iterable[ca.SX]) -> list[ca.SX]:
    """The expressions with their common subexpressions merged (``ca.cse``): the mirror's
    kinematics and dynamics repeat sines, cosines and inertia products, and a function of the
    merged expressions has 10-30 % fewer instructions to evaluate, differentiate and compile
    (its derivatives 20-25 % fewer)."""
    return list(ca.cse(list(outputs)))


def named(function: ca.Function, *args: Any) -> dict[str, Any]:
    """The outputs of a CasADi function by name (symbolic or numeric arguments)."""
    return dict(zip(function.name_out(), function(*args), strict=True))


@functools.lru_cache(maxsize=64)
def mapped(function: ca.Function, n: int) -> ca.Function:
    """``function.map(n)`` (its evaluation at n points, serially), built once per function
    and n: building a map takes 3-5 ms, and every gait sampled maps the same functions to the
    same sample counts (10-15 % of a sampling)."""
    return function.map(n)
