"""Hardening III (issue 36), the command line: every size option has a stated maximum.

Each bound reproduces a finding of the issue's probe and failed before its fix: ``--nodes
10000`` was still building its NLP after 150 s at 1.67 GB with no output, and ``simulate
--steps 1000000`` and ``replay --steps 100000`` had no upper bound. Now a value beyond the
maximum is argparse's one-line error naming the option (exit 2) before any work, and the
maximum itself is accepted.
"""

from __future__ import annotations

import pytest

from planar_biped.cli import main, options
from planar_biped.cli.commands import MAX_SIMULATED_STEPS
from planar_biped.cli.parser import build_parser
from planar_biped.errors import BadInput

ERROR = "planar-biped: error: "
OPT = ["optimize", "walking", "--speed", "2"]
SWEEP = ["sweep", "--speeds", "2"]

BOUNDS = {  # name: (argv before the option, option, dest, stated maximum)
    "optimize --nodes": (OPT, "--nodes", "nodes", options.MAX_NODES),
    "optimize --degree": (OPT, "--degree", "degree", options.MAX_DEGREE),
    "optimize --flight-degree": (OPT, "--flight-degree", "flight_degree", options.MAX_DEGREE),
    "optimize --starts": (OPT, "--starts", "starts", options.MAX_STARTS),
    "optimize --intervals": (OPT, "--intervals", "intervals", options.MAX_INTERVALS),
    "sweep --nodes": (SWEEP, "--nodes", "nodes", options.MAX_NODES),
    "sweep --jobs": (SWEEP, "--jobs", "jobs", options.MAX_JOBS),
    "sweep --starts": (SWEEP, "--starts", "starts", options.MAX_STARTS),
    "fidelity --jobs": (["fidelity"], "--jobs", "jobs", options.MAX_JOBS),
    "transition-vs-cp --jobs": (["transition-vs-cp"], "--jobs", "jobs", options.MAX_JOBS),
    "simulate --steps": (["simulate", "g.json"], "--steps", "steps", MAX_SIMULATED_STEPS),
    "simulate --steps-before": (
        ["simulate", "s.json"],
        "--steps-before",
        "steps_before",
        options.MAX_SEQUENCE_STEPS,
    ),
    "simulate --steps-after": (
        ["simulate", "s.json"],
        "--steps-after",
        "steps_after",
        options.MAX_SEQUENCE_STEPS,
    ),
    "replay --steps": (["replay", "g.json"], "--steps", "steps", options.MAX_REPLAY_STEPS),
    "replay --steps-after": (
        ["replay", "s.json"],
        "--steps-after",
        "steps_after",
        options.MAX_SEQUENCE_STEPS,
    ),
}


@pytest.mark.parametrize("name", list(BOUNDS))
def test_a_size_option_beyond_its_stated_maximum_exits_2_in_one_line(
    name: str, capfd: pytest.CaptureFixture[str]
) -> None:
    head, option, _, highest = BOUNDS[name]
    assert main([*head, option, str(highest + 1)]) == 2
    err = capfd.readouterr().err.strip()
    assert "\n" not in err and err.startswith(ERROR), err
    assert option in err and f"at most {highest}" in err, err


@pytest.mark.parametrize("name", list(BOUNDS))
def test_a_size_option_at_its_stated_maximum_is_accepted(name: str) -> None:
    head, option, dest, highest = BOUNDS[name]
    args = build_parser().parse_args([*head, option, str(highest)])
    assert getattr(args, dest) == highest


@pytest.mark.parametrize("text", ["x", "1.5", ""])
def test_a_size_option_that_is_not_an_integer_is_refused(text: str) -> None:
    with pytest.raises(BadInput, match="--nodes: invalid int value"):
        build_parser().parse_args([*OPT, "--nodes", text])


def test_the_nodes_that_ran_for_minutes_are_refused_before_any_work(
    capfd: pytest.CaptureFixture[str],
) -> None:
    """The probe's case: exit 2 at parsing, before the robot is even loaded."""
    assert main([*OPT, "--nodes", "10000", "--robot", "no_such_robot"]) == 2
    err = capfd.readouterr().err
    assert "--nodes" in err and "no_such_robot" not in err


def test_the_stated_maxima_agree_with_the_library() -> None:
    """The gait file reader bounds the Bézier degree as the command line does; the
    collocation's first mesh is bounded by where its refinement stops."""
    from planar_biped.collocation.optimize import MAX_INTERVALS
    from planar_biped.hzd.gait_parameters import MAX_DEGREE

    assert options.MAX_DEGREE == MAX_DEGREE
    assert options.MAX_INTERVALS == MAX_INTERVALS
