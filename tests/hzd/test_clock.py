"""The stance clock (quadrature in the phase) against an independent time integration."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from support.gaits import optimal_gait

from planar_biped.gaits.optimize import problem_for
from planar_biped.gaits.stance import stance_in_time
from planar_biped.hzd.clock import cumulative_simpson, hermite
from planar_biped.model.functions import named


def test_cumulative_simpson_is_exact_for_cubics_and_converges_at_fourth_order() -> None:
    x = np.linspace(0.0, 2.0, 11)
    f = 1.0 - 3.0 * x + 0.5 * x**2 + 2.0 * x**3
    exact = x - 1.5 * x**2 + x**3 / 6.0 + 0.5 * x**4
    np.testing.assert_allclose(cumulative_simpson(f, x[1] - x[0]), exact, rtol=0, atol=1e-12)
    errors = []
    for n in (21, 41):
        x = np.linspace(0.0, 1.0, n)
        errors.append(abs(cumulative_simpson(np.exp(x), x[1] - x[0]) - (np.exp(x) - 1)).max())
    assert 12.0 < errors[0] / errors[1] < 20.0  # O(h^4): 16 for h / 2


def test_hermite_is_exact_for_cubics() -> None:
    x = np.array([0.0, 0.3, 1.0, 1.7])
    y, dy = x**3 - x, 3 * x**2 - 1
    at = np.linspace(0.0, 1.7, 23)
    np.testing.assert_allclose(hermite(x, y, dy, at), at**3 - at, atol=1e-13)


def _integrated(zd, alpha, th_p, th_m, L_plus, t_end):
    """theta_dot = kappa1 L, L_dot = kappa2 (eq. 4) by DOP853, stopping at theta- or L = 0."""

    def rhs(_t, y):
        out = named(zd.unit, (y[0] - th_p) / (th_m - th_p), alpha, th_p, th_m)
        return [float(out["kappa1"]) * y[1], float(out["kappa2"])]

    def reached(_t, y):
        return y[0] - th_m

    def stalled(_t, y):
        return y[1]

    reached.terminal, stalled.terminal, stalled.direction = True, True, -1
    return solve_ivp(rhs, (0, t_end), [th_p, L_plus], method="DOP853", rtol=1e-12, atol=1e-12,
                     events=[reached, stalled], dense_output=True)  # fmt: skip


@pytest.mark.parametrize("gait", ["walking", "running"])
def test_stance_clock_agrees_with_a_time_integration_of_the_zero_dynamics(gait: str) -> None:
    problem = problem_for("human_five_link", gait)
    p = optimal_gait(gait, 2.0).parameters
    alpha, th_p, th_m = np.asarray(p["alpha"]), p["theta_plus"], p["theta_minus"]
    L_plus = p["delta"] * p["L_minus"] if gait == "walking" else p["L_plus"]
    duration, clock = stance_in_time(problem.zd, alpha, th_p, th_m, L_plus)
    ode = _integrated(problem.zd, alpha, th_p, th_m, L_plus, 10.0)
    assert ode.status == 1 and len(ode.t_events[0]) == 1
    assert duration == pytest.approx(ode.t_events[0][0], rel=1e-10)
    times = np.linspace(0.0, duration, 57)
    s, L = clock.at(times)
    theta, L_ref = ode.sol(times)
    np.testing.assert_allclose(th_p + s * (th_m - th_p), theta, rtol=0, atol=1e-10)
    np.testing.assert_allclose(L, L_ref, rtol=1e-9)


def test_stance_clock_stops_where_theta_dot_vanishes_as_the_integration_does() -> None:
    """L+ too small to carry the robot over its foot (half the squared momentum gravity takes
    away before the top): L reaches 0 mid-stance, where and when the integration says."""
    problem = problem_for("human_five_link", "walking")
    p = optimal_gait("walking", 2.0).parameters
    alpha, th_p, th_m = np.asarray(p["alpha"]), p["theta_plus"], p["theta_minus"]
    s = np.linspace(0.0, 1.0, 2001)
    k1, k2 = (np.asarray(k).ravel() for k in problem.zd.kappas.map(len(s))(
        s[None, :], np.tile(alpha, (1, len(s))), th_p, th_m))  # fmt: skip
    lost = -2.0 * (th_m - th_p) * cumulative_simpson(k2 / k1, s[1] - s[0]).min()
    assert lost > 0  # gravity decelerates the first part of the stance
    L_plus = float(np.sqrt(0.5 * lost))
    duration, clock = stance_in_time(problem.zd, alpha, th_p, th_m, L_plus)
    ode = _integrated(problem.zd, alpha, th_p, th_m, L_plus, 10.0)
    assert duration is None and not clock.reached
    assert len(ode.t_events[1]) == 1  # the integration stalls too
    assert clock.L[-1] == 0.0
    assert clock.end == pytest.approx(ode.t_events[1][0], rel=1e-3)
    s_stall = (ode.y_events[1][0][0] - th_p) / (th_m - th_p)
    assert 0.05 < s_stall < 0.95
    assert clock.s[-1] == pytest.approx(s_stall, abs=1e-6)
    # to L = L+ / 5: closer to the stall 1 / theta_dot ~ 1 / sqrt(s* - s) and the clock is
    # rough (to 1e-2; it only samples a failed orbit there)
    times = np.linspace(0.0, clock.t[np.flatnonzero(clock.L < 0.2 * L_plus)[0]], 31)
    np.testing.assert_allclose(clock.at(times)[1], ode.sol(times)[1], rtol=1e-6)
