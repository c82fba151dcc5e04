"""The Hermite–Simpson transcription's algebra, the mesh refinement rule, the fitted virtual
constraints and the collocation's input checks (fast: no solve).

Hermite–Simpson is exact for cubic states (Betts 2010, section 4.6): its defects vanish on any
cubic and Simpson's rule integrates cubics exactly; a quartic leaves a defect of order h^4.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from planar_biped.collocation import mesh
from planar_biped.collocation.fit import fit_virtual_constraints
from planar_biped.collocation.optimize import optimize_collocation
from planar_biped.collocation.refine import refined_mesh
from planar_biped.errors import BadInput
from planar_biped.hzd.bezier import bezier


def _on_mesh(fractions: np.ndarray, duration: float, x, dx):
    """x(t), dx/dt at the mesh's points (1, 2 N + 1) and the interval lengths (1, N)."""
    t = mesh.phase_of_points(fractions) * duration
    h = np.asarray(fractions) / np.sum(fractions) * duration
    return ca.DM(x(t)).T, ca.DM(dx(t)).T, ca.DM(h).T


@pytest.mark.parametrize("fractions", [mesh.uniform(5), np.array([0.1, 0.4, 0.05, 0.3, 0.15])])
def test_hermite_simpson_defects_vanish_on_a_cubic(fractions):
    """HS-1 and HS-2 are exact on a cubic state (uniform and non-uniform mesh)."""
    x, dx, h = _on_mesh(fractions, 0.7, lambda t: 2 - t + 3 * t**2 - 5 * t**3,
                        lambda t: -1 + 6 * t - 15 * t**2)  # fmt: skip
    integral, hermite = mesh.defects(x, dx, h)
    assert np.abs(np.asarray(integral)).max() < 1e-13
    assert np.abs(np.asarray(hermite)).max() < 1e-13


def test_hermite_defect_of_a_quartic_is_its_interpolation_error():
    """A quartic is not a cubic: HS-2 leaves the cubic Hermite interpolant's error at the
    midpoint, x^(4) h^4 / 384 = h^4 / 16 for x = t^4, in every interval (order h^4)."""
    for n in (4, 8):
        x, dx, h = _on_mesh(mesh.uniform(n), 1.0, lambda t: t**4, lambda t: 4 * t**3)
        hermite = np.abs(np.asarray(mesh.defects(x, dx, h)[1]))
        assert np.allclose(hermite, (1.0 / n) ** 4 / 16, rtol=1e-9)


def test_simpson_integrates_a_cubic_exactly_on_a_nonuniform_mesh():
    """int_0^T (1 + t^3) dt = T + T^4 / 4 by the per-interval Simpson rule."""
    fractions = np.array([0.3, 0.1, 0.6])
    T = 1.3
    y, _, h = _on_mesh(fractions, T, lambda t: 1 + t**3, lambda t: 3 * t**2)
    assert float(mesh.simpson(y, h)) == pytest.approx(T + T**4 / 4, rel=1e-14)


def test_cubic_and_quadratic_interpolants_reproduce_their_polynomials():
    """The reconstruction (mesh.cubic, mesh.quadratic) between the points is the transcription's
    own: exact for a cubic state and a quadratic control, with their time derivatives."""
    fractions = np.array([0.25, 0.15, 0.6])
    T = 0.9
    t = mesh.phase_of_points(fractions) * T
    x, dx = 1 + 2 * t - t**3, 2 - 3 * t**2
    tau = np.linspace(0, 1, 37)
    value, slope = mesh.cubic(x[None], dx[None], T, tau, fractions)
    s = tau * T
    assert np.allclose(value[:, 0], 1 + 2 * s - s**3, atol=1e-13)
    assert np.allclose(slope[:, 0], 2 - 3 * s**2, atol=1e-12)
    value, slope = mesh.quadratic((3 - t**2)[None], T, tau, fractions)
    assert np.allclose(value[:, 0], 3 - s**2, atol=1e-13)
    assert np.allclose(slope[:, 0], -2 * s, atol=1e-12)


def test_refinement_bisects_the_worst_intervals_within_the_budget():
    """Intervals over the tolerance (or failing a dense check) are halved, worst first, and
    the mesh keeps its total; none over it: no refinement."""
    fractions = mesh.uniform(4)
    errors = np.array([1e-6, 5e-3, 1e-6, 1e-2])
    bad = np.array([True, False, False, False])
    finer = refined_mesh(fractions, errors, bad, 1e-4, max_intervals=6)
    assert len(finer) == 6 and finer.sum() == pytest.approx(1.0)
    assert np.allclose(finer, [0.125, 0.125, 0.25, 0.25, 0.125, 0.125])  # 0 and 3 (the worst)
    assert refined_mesh(fractions, errors * 0, bad * False, 1e-4, 100) is None


def test_fitted_virtual_constraints_recover_a_degree_6_bezier():
    """Samples of a degree-6 Bézier in s are fitted by the degree-20 one to rounding (a
    Bézier's degree elevation is exact), its ends keeping the HZD invariance conditions."""
    rng = np.random.default_rng(3)
    alpha = rng.uniform(-1, 1, (4, 7))
    s = np.linspace(0, 1, 301)
    span, rate = 0.6, 2.5  # theta- - theta+ [rad], theta_dot [rad/s]
    theta = -0.3 + span * s
    h, dh, _ = bezier(alpha, s)
    fit = fit_virtual_constraints(theta, np.full_like(s, rate), h.T, (dh * rate / span).T)
    assert fit["fit_error"] < 1e-9 and fit["fit_slope_error"] < 1e-7
    assert fit["theta_plus"] == pytest.approx(-0.3) and fit["theta_minus"] == pytest.approx(0.3)
    assert np.allclose(bezier(fit["alpha"], s)[0], h, atol=1e-9)
    assert fit_virtual_constraints(theta[::-1], np.full_like(s, -rate), h.T, dh.T) is None


@pytest.mark.parametrize(
    "arguments, named",
    [
        ({"intervals": 3}, "intervals"),
        ({"intervals": 10.5}, "intervals"),
        ({"gait": "hopping"}, "hopping"),
        ({"virtual_degree": 2}, "virtual_degree"),
        ({"speed": -1.0}, "speed"),
    ],
)
def test_bad_input_is_one_line_naming_it(arguments, named):
    """Bad arguments raise BadInput naming the argument, before any solve."""
    with pytest.raises(BadInput, match=named) as raised:
        optimize_collocation(**arguments)
    assert "\n" not in str(raised.value)


def _transient(steepness: float):
    """theta, theta_dot and 4 joints with a tanh transient after the impact (s = 0)."""
    s = np.linspace(0, 1, 2001)
    theta, rate = -0.3 + 0.6 * s, np.full_like(s, 2.0)
    joint = 0.3 * np.tanh(steepness * s) + 0.1 * s  # [rad]
    rates = np.gradient(joint, theta) * rate
    return s, theta, rate, np.tile(joint, (4, 1)).T, np.tile(rates, (4, 1)).T


def test_the_fit_lowers_its_degree_until_its_points_stay_in_range():
    """A joint with a sharp transient after the impact (as the collocation's hips): degrees
    20-12 oscillate beyond pi, so degree 10 is taken, every point within pi, and its error is
    reported as it is (not zero); steeper still, no degree fits and there is no fit."""
    s, theta, rate, joints, rates = _transient(20.0)
    fit = fit_virtual_constraints(theta, rate, joints, rates)
    assert fit["fit_degree"] == 10
    assert np.abs(fit["alpha"]).max() <= np.pi
    h = bezier(fit["alpha"], s)[0]
    assert fit["fit_error"] == pytest.approx(np.abs(h - joints.T).max())
    assert fit["fit_error"] > 1e-3
    assert fit_virtual_constraints(*_transient(80.0)[1:]) is None
