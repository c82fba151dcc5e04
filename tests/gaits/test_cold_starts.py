"""Starts from the default guess: a user's single ``optimize`` converges without a fallback.

IPOPT's adaptive barrier switched to its monotone mode on the way from the default running
guess and then wandered for 1000 iterations at 2 of the 11 speeds (human at 2.1 and 2.4 m/s,
RABBIT at 2.2 and 2.5 m/s Froude-scaled on an AMD EPYC; other CPUs fail at other speeds):
:data:`~planar_biped.nlp.program.GUESS` keeps the adaptive mode.
"""

from __future__ import annotations

import numpy as np
import pytest

from planar_biped.defaults import DEFAULT_C_P
from planar_biped.gaits.optimize import problem_for

SPEEDS = np.round(np.arange(1.5, 2.51, 0.1), 2)  # [m/s] for the human, Froude-scaled for others
# a solve that wanders runs out IPOPT's 1000 iterations; the slowest that converge take 266
# (the human at 2.5 m/s, since the session of 2026-12-22 and at its start alike): the bound
# tells the two apart with room for another CPU's rounding
MAX_ITERATIONS = 400


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["human_five_link", "rabbit"])
def test_running_converges_from_the_default_guess_at_every_sweep_speed(robot: str) -> None:
    problem = problem_for(robot, "running")
    failed = []
    for v in SPEEDS:
        solution, _ = problem.solve(float(v) * problem.units.speed, c_P=DEFAULT_C_P)
        if not (solution.converged and solution.iterations <= MAX_ITERATIONS):
            failed.append((float(v), solution.status, solution.iterations))
    assert failed == []
