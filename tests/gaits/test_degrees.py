"""The gait problems at other Bézier degrees than the paper's 6 (stance) and 3 (flight).

Issue 33: the sweep's run -> walk maneuver crashed for any stance degree but 6 (the transition
was built at the default degree whatever its gaits'). A transition's steps now take the
degrees of its gaits; what is checked is the sampled maneuver (``Sequence.converged``: the
dense feasibility checks, and its first and last states within 1e-4 of the two orbits'
states on dense samples, not the optimizer's own numbers) and the degrees it records.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from planar_biped.errors import BadInput
from planar_biped.gaits.optimize import optimize_gait
from planar_biped.gaits.transition import optimize_transition

DEGREE, FLIGHT_DEGREE = 8, 4


@cache
def gait(kind: str):
    return optimize_gait(kind, 2.0, degree=DEGREE, flight_degree=FLIGHT_DEGREE)


def test_a_running_gait_records_its_flight_degree() -> None:
    running = gait("running")
    assert running.converged
    assert running.parameters["degree"] == DEGREE
    assert running.parameters["flight_degree"] == FLIGHT_DEGREE
    assert np.shape(running.parameters["alpha"]) == (4, DEGREE + 1)
    assert np.shape(running.parameters["alpha_flight"]) == (4, FLIGHT_DEGREE + 1)


@pytest.mark.parametrize(("source", "target"), [("running", "walking"), ("walking", "running")])
def test_a_transition_between_degree_8_gaits_meets_both_orbits(source: str, target: str) -> None:
    sequence = optimize_transition(gait(source), gait(target), steps=1)
    assert sequence.converged, sequence.solver["reasons"]
    assert max(sequence.mismatch.values()) <= 1e-4
    (step,) = sequence.steps
    assert step.parameters["degree"] == DEGREE
    assert np.shape(step.parameters["alpha"]) == (4, DEGREE + 1)
    if step.kind == "running":  # the flight of the walk -> run step
        assert np.shape(step.parameters["alpha_flight"]) == (4, FLIGHT_DEGREE + 1)


@pytest.mark.parametrize(("option", "value"), [("degree", 3), ("flight_degree", 1)])
def test_too_low_a_degree_is_refused(option: str, value: int) -> None:
    with pytest.raises(BadInput, match=option):
        optimize_gait("running", 2.0, **{option: value})


def test_a_sweeps_maneuvers_at_degree_8_flight_4_converge(tmp_path) -> None:
    """The sweep's maneuver step (:func:`write_maneuvers`, run -> walk in two steps where one
    is infeasible) between stance-degree-8 / flight-degree-4 gaits: both directions converge,
    meet both orbits, and their sequence files record the degrees."""
    from planar_biped.sequence import load_sequence
    from planar_biped.study.maneuvers import write_maneuvers

    gaits = {(kind, 2.0): gait(kind) for kind in ("walking", "running")}
    rows = write_maneuvers(tmp_path, gaits, {"speed": 2.0, "cot": 0.14}, lambda _line: None)
    assert [r["direction"] for r in rows] == ["walk_to_run", "run_to_walk"]
    for row in rows:
        assert row["converged"], row.get("reason")
        sequence = load_sequence(tmp_path / row["file"])
        assert max(sequence.mismatch.values()) <= 1e-4
        for step in sequence.steps:
            assert step.parameters["degree"] == DEGREE
            assert np.shape(step.parameters["alpha"]) == (4, DEGREE + 1)
            if "alpha_flight" in step.parameters:
                assert np.shape(step.parameters["alpha_flight"]) == (4, FLIGHT_DEGREE + 1)


@pytest.mark.parametrize(
    ("argv", "named"),
    [(["--flight-degree", "1"], "--flight-degree"), (["--degree", "3"], "--degree")],
)
def test_the_command_line_refuses_too_low_a_degree(argv: list[str], named: str, capsys) -> None:
    """Exit 2 and one line naming the option, before any work."""
    from planar_biped.cli import main

    assert main(["optimize", "running", "--speed", "2.0", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert named in err and "\n" not in err and "Traceback" not in err


def test_the_flight_degree_option_reaches_the_settings() -> None:
    """``--flight-degree 5`` on sweep is the settings' flight degree (the default 3)."""
    from planar_biped.cli.arguments import problem_settings
    from planar_biped.cli.parser import build_parser

    parser = build_parser()
    for argv, expected in ((["sweep"], 3), (["sweep", "--flight-degree", "5"], 5)):
        assert problem_settings(parser.parse_args(argv)).flight_degree == expected
