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
import numpy as np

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
def _mapped(function: ca.Function, n: int) -> ca.Function:
    """``function.map(n)``, built once per function and n: building a map takes 3-5 ms, and
    every gait sampled maps the same functions to the same sample counts."""
    return function.map(n)


def at_samples(function: ca.Function, n: int, *args: Any) -> dict[str, np.ndarray]:
    """The outputs by name of a numeric function at n samples (its ``map``), as float arrays
    of ``(rows, n * columns)``.

    An argument is the input's ``(rows, n * columns)`` stacked over the samples, or one value
    for all of them: a number, or ``(rows, columns)``, repeated. NumPy arrays go in and come
    out through CasADi's ``FunctionBuffer``, not as DM: the stance's 4001 dense samples take
    6 ms instead of 28, of which 22 were the DM conversions.
    """
    mapped = _mapped(function, n)
    if not all(mapped.sparsity_in(i).is_dense() for i in range(mapped.n_in())) or not all(
        mapped.sparsity_out(i).is_dense() for i in range(mapped.n_out())
    ):
        return {k: np.asarray(v) for k, v in named(mapped, *args).items()}
    buffer, evaluate = mapped.buffer()
    kept = []  # the arrays the buffer points into, alive until the evaluation
    for i, arg in enumerate(args):
        value = _repeated(np.asarray(arg, dtype=float), mapped.size_in(i))
        column_major = np.ascontiguousarray(value.T)
        buffer.set_arg(i, memoryview(column_major))
        kept.append(column_major)
    results = {}
    for i, name in enumerate(mapped.name_out()):
        rows, cols = mapped.size_out(i)
        results[name] = np.empty((cols, rows))  # column-major (rows, cols)
        buffer.set_res(i, memoryview(results[name]))
    evaluate()
    # row-major, as a DM converts: the same sums in the same order downstream
    return {name: np.ascontiguousarray(result.T) for name, result in results.items()}


def _repeated(value: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """``value`` as an input of ``shape``: itself, or a number or a block repeated (as a
    CasADi call repeats it); ValueError for any other shape."""
    if value.shape == shape:
        return value
    if value.size == 1:
        return np.full(shape, float(value.ravel()[0]))
    block = value.reshape(-1, 1) if value.ndim == 1 else value
    if block.ndim == 2 and block.shape[0] == shape[0] and shape[1] % block.shape[1] == 0:
        return np.tile(block, (1, shape[1] // block.shape[1]))
    raise ValueError(f"an argument of shape {value.shape} for an input of shape {shape}")
