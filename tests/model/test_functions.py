"""The CasADi functions IPOPT is built from (RobotFunctions), output by output against Pinocchio.

At seeded random states of the 80 kg human model: kinematics, M, h, foot Jacobians and drifts,
angular momentum, centroidal quantities and the impact of foot 1 (pin.impulseDynamics through
planar_biped.model.impact). Both sides are exact formulas in double precision: 1e-9 relative.
"""

from __future__ import annotations

import numpy as np
import pytest
from support.states import random_q, random_v

from planar_biped.model.functions import RobotFunctions, at_samples, named
from planar_biped.model.impact import walking_impact

TOLERANCE = 1e-9


@pytest.fixture(scope="module")
def functions(robot) -> RobotFunctions:
    return RobotFunctions(robot)


@pytest.fixture(scope="module")
def states() -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(20261215)
    return [(random_q(rng), random_v(rng)) for _ in range(5)]


def _close(a, b) -> None:
    a, b = np.asarray(a, dtype=float).squeeze(), np.asarray(b, dtype=float).squeeze()
    assert np.allclose(a, b, rtol=TOLERANCE, atol=TOLERANCE * max(1.0, np.abs(b).max()))


def test_kinematics_equal_pinocchio(functions, robot, states) -> None:
    """Both feet and the centre of mass, world (x, z) [m]."""
    for q, _ in states:
        o = named(functions.kinematics, q)
        _close(o["foot0"], robot.foot_position(q, 0))
        _close(o["foot1"], robot.foot_position(q, 1))
        _close(o["com"], robot.com(q))


def test_dynamics_equal_pinocchio(functions, robot, states) -> None:
    """M (CRBA), h (RNEA with a = 0), the foot Jacobians and J-dot v of both feet."""
    for q, v in states:
        o = named(functions.dynamics, q, v)
        _close(o["M"], robot.mass_matrix(q))
        _close(o["h"], robot.nonlinear_effects(q, v))
        for leg in (0, 1):
            _close(o[f"J{leg}"], robot.foot_jacobian(q, leg))
            _close(o[f"drift{leg}"], robot.foot_drift(q, v, leg))


def test_momenta_equal_pinocchio(functions, robot, states) -> None:
    """L about a world point, the COM velocity and L about the COM [kg m^2/s]."""
    point = np.array([0.3, -0.1])
    for q, v in states:
        _close(functions.momentum(q, v, point), robot.angular_momentum(q, v, point))
        o = named(functions.centroidal, q, v)
        _close(o["com_velocity"], robot.com_velocity(q, v))
        _close(o["L_com"], robot.angular_momentum(q, v, robot.com(q)))


def test_impact_equals_pinocchio_impulse_dynamics(functions, robot, states) -> None:
    """v+, the impulse on foot 1 and the released foot's velocity after a touchdown of foot 1."""
    for q, v in states:
        expected = walking_impact(robot, q, v)
        o = named(functions.impact, q, v)
        _close(o["v_plus"], expected.v_plus)
        _close(o["impulse"], expected.impulse)
        _close(o["foot0_velocity"], expected.other_foot_velocity)


def test_merged_expressions_are_the_same_numbers_in_fewer_instructions(robot, states) -> None:
    """merged() only shares repeated subexpressions: M, h and the feet's Jacobians of the
    mirror, unmerged and merged, agree to rounding at random states; merged they take at least
    10 % fewer instructions (681 -> 588: the mirror repeats sines, cosines and products)."""
    import casadi as ca

    from planar_biped.model.functions import merged
    from planar_biped.model.symbolic import SymbolicModel

    sym = SymbolicModel(robot.model)
    v = ca.SX.sym("v", robot.model.nv)
    feet = [sym.frame_position(leg.foot_frame_id)[[0, 2]] for leg in robot.legs]
    jacobians = [ca.jacobian(foot, sym.q) for foot in feet]
    outputs = [sym.mass_matrix(), sym.nonlinear_effects(v), *jacobians]
    plain = ca.Function("plain", [sym.q, v], outputs)
    shared = ca.Function("shared", [sym.q, v], merged(outputs))
    assert shared.n_instructions() <= 0.9 * plain.n_instructions()
    for q, qdot in states:
        for a, b in zip(plain(q, qdot), shared(q, qdot), strict=True):
            assert np.allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-10)


def test_samples_through_buffers_equal_casadi_calls() -> None:
    """``at_samples`` (NumPy in and out through CasADi's FunctionBuffer) against the same map
    called with DM arguments, bit for bit, for the three argument forms: stacked per sample,
    one number for all, one block repeated; a wrong shape is a ValueError naming both."""
    import casadi as ca

    s, a, c = ca.SX.sym("s", 1, 1), ca.SX.sym("a", 2, 3), ca.SX.sym("c")
    f = ca.Function("f", [s, a, c], [ca.sin(s) * a @ ca.DM([1.0, 2.0, 3.0]) + c, s * c],
                    ["s", "a", "c"], ["y", "z"])  # fmt: skip
    n = 7
    rng = np.random.default_rng(3)
    args = [rng.normal(size=(1, n)), rng.normal(size=(2, 3)), 0.25]
    got = at_samples(f, n, *args)
    expected = f.map(n)(args[0], np.tile(args[1], (1, n)), args[2])
    for name, value in zip(("y", "z"), expected, strict=True):
        assert got[name].shape == value.shape
        assert np.array_equal(got[name], np.asarray(value))
        assert got[name].flags.c_contiguous  # as a converted DM: the same sums downstream
    with pytest.raises(ValueError, match=r"shape \(3, 2\) for an input of shape \(2, 21\)"):
        at_samples(f, n, args[0], np.zeros((3, 2)), 0.0)
