"""A solve's summary counts every IPOPT run behind it: a re-solve from the last solve's point at
the same parameters adds its iterations and time, and counts itself (issue 35)."""

from __future__ import annotations

import numpy as np

from planar_biped.nlp.program import NLP


def _problem(upper: float = np.inf) -> NLP:
    """min (x - a)^2 + (y - 2)^2 subject to x + y <= upper, a a parameter."""
    nlp = NLP()
    x = nlp.variable("x", 2)
    a = nlp.parameter("a")
    nlp.objective = (x[0] - a) ** 2 + (x[1] - 2.0) ** 2
    nlp.constrain("sum", x[0] + x[1], -np.inf, upper)
    nlp.build()
    return nlp


def test_a_re_solve_from_the_last_point_adds_its_iterations_and_time() -> None:
    relaxed, limited = _problem(), _problem(upper=1.0)
    first = relaxed.solve(np.zeros(2), {"a": 3.0})
    again = limited.solve(first.x, {"a": 3.0})  # the limits imposed: a second run
    assert first.solves == 1 and first.total_iterations == first.iterations > 0
    assert again.solves == 2
    assert again.total_iterations == first.iterations + again.iterations
    assert again.total_wall_time == first.wall_time + again.wall_time
    third = limited.solve(again.x, {"a": 3.0})
    assert third.solves == 3
    assert third.total_iterations == first.iterations + again.iterations + third.iterations
    np.testing.assert_allclose(again.x, [1.0, 0.0], atol=1e-6)  # x + y = 1, the closest


def test_a_solve_from_elsewhere_or_at_other_parameters_starts_its_own_count() -> None:
    nlp = _problem()
    first = nlp.solve(np.zeros(2), {"a": 3.0})
    neighbour = nlp.solve(first.x, {"a": 3.5})  # a continuation to another parameter
    copied = nlp.solve(first.x.copy(), {"a": 3.0})  # the same numbers, another start
    assert neighbour.solves == 1 and neighbour.total_iterations == neighbour.iterations
    assert copied.solves == 1 and copied.total_iterations == copied.iterations
