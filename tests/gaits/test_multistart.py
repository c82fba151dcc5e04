"""Multi-start: reproducible, recorded honestly, and enough for the sweep's default.

That the sweep's default leaves nothing for more starts to find is tested with the sweep
(tests/study/test_sweep.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from planar_biped.defaults import DEFAULT_C_P, RANDOM_START_ITERATIONS
from planar_biped.errors import BadInput
from planar_biped.gaits.optimize import optimize_gait, problem_for


def test_multi_start_is_recorded_and_reproducible() -> None:
    """The gait records its starts; the same seed gives the same gait."""
    a = optimize_gait("walking", 1.8, starts=3, seed=5)
    b = optimize_gait("walking", 1.8, starts=3, seed=5)
    record = a.solver["multi_start"]
    assert record["starts"] == 3 and record["seed"] == 5
    assert 1 <= record["starts_at_best"] <= record["starts_converged"] <= 3
    assert min(record["start_cots"]) == pytest.approx(a.metrics["cot"], rel=1e-12)
    assert a.metrics == b.metrics


def test_a_points_starts_run_apart_give_the_multi_start_gait() -> None:
    """The sweep runs a point's starts as tasks of their own (study.executor.Task.part) and
    merges them: the same gait, record included, as the starts run one after the other."""
    from planar_biped.model.robot import RobotSpec
    from planar_biped.study.executor import Task, merge_starts, run_task

    task = Task("running", 1.7, RobotSpec.of("human_five_link"), DEFAULT_C_P, 1.0, starts=3)
    whole = run_task(task)
    merged = merge_starts(task, [run_task(task.part(k)) for k in range(3)])
    assert merged["converged"] and merged["reason"] == whole["reason"] == ""
    for gait in (whole["gait"], merged["gait"]):
        gait.pop("provenance", None)
        gait["solver"].pop("wall_time")
    assert merged["gait"] == whole["gait"]
    assert merged["gait"]["solver"]["multi_start"]["starts"] == 3


def test_bad_number_of_starts_is_refused() -> None:
    with pytest.raises(BadInput, match="starts"):
        optimize_gait("walking", 1.8, starts=0)


def test_random_starts_get_a_bounded_number_of_iterations(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every IPOPT run of a random start is capped at RANDOM_START_ITERATIONS (a start far from
    any gait used to run 1000 iterations); the warm or default start is not. Both are
    constructed guesses (IPOPT's GUESS options)."""
    from planar_biped.nlp.program import NLP

    runs: list[tuple[int | None, bool]] = []
    solve = NLP.solve

    def recording(self, guess, params, multipliers=None, max_iterations=None, guessed=False):
        runs.append((max_iterations, guessed))
        return solve(self, guess, params, multipliers, max_iterations, guessed)

    monkeypatch.setattr(NLP, "solve", recording)
    gait = optimize_gait("walking", 1.9, starts=3)
    assert gait.solver["multi_start"]["random_start_iterations"] == RANDOM_START_ITERATIONS
    assert runs[0] == (None, True)  # the default start
    assert runs[1:] and all(run == (RANDOM_START_ITERATIONS, True) for run in runs[1:])


def test_a_start_through_nan_leaves_no_casadi_warning(capfd: pytest.CaptureFixture[str]) -> None:
    """Walking at 1.9 m/s from the sweep's second random start, solved as a solution's point
    (IPOPT's COLD options; the sweep's own start takes GUESS and converges): IPOPT meets a NaN
    in the constraint Jacobian and its status says so; CasADi's own warning is not printed."""
    problem = problem_for("human_five_link", "walking")
    guess = problem.random_guess(1.9, np.random.default_rng([0, 2]))
    limit = RANDOM_START_ITERATIONS
    solution, _ = problem.solve(1.9, c_P=DEFAULT_C_P, guess=guess, max_iterations=limit)
    assert solution.status == "Invalid_Number_Detected"
    assert "WARNING" not in capfd.readouterr().err


def test_the_running_cot_is_positive_wherever_the_variables_are_within_bounds() -> None:
    """The cot is work / (weight x step length). With the step length an expression of the
    variables, points within the bounds had negative ones and a cot of any sign (a random
    start at 2.5 m/s drove it to -8 and failed at the cap). It is a variable bounded below by
    the shortest step, so within the bounds (slacks >= 0) the cot is never negative."""
    import casadi as ca

    problem = problem_for("human_five_link", "running")
    nlp = problem.nlp
    cot = ca.Function("cot", [nlp.x, nlp.p], [nlp.objective])
    lower, upper = nlp.bounds[:2]
    rng = np.random.default_rng(3)
    guess = problem.guess(2.0)
    x = guess + rng.normal(0.0, 1.0, (400, guess.size)) * np.maximum(abs(guess), 0.1)
    x = np.clip(x, lower, upper).T
    p = [[2.0], [DEFAULT_C_P], [0.8]]
    values = np.asarray(cot.map(400)(x, np.tile(p, (1, 400)))).ravel()
    assert np.isfinite(values).all() and values.min() >= 0.0


def test_a_random_running_start_at_2_5_m_s_keeps_a_positive_cot_at_every_iterate() -> None:
    """The start that drove the cot to -8 (its step length through zero) and ran out of
    iterations now stays positive throughout."""
    problem = problem_for("human_five_link", "running")
    nlp = problem.nlp
    guess = problem.random_guess(2.5, np.random.default_rng([0, 1]))
    nlp.solve(guess, {"speed": 2.5, "c_P": DEFAULT_C_P, "mu": 0.8}, None, 250, True)
    objective = nlp._solver_for("guess", 250).stats()["iterations"]["obj"]
    assert len(objective) > 10 and min(objective) > 0.0
