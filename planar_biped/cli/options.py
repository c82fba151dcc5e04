"""Options several subcommands share: the robot and its physics, the NLP settings, starts."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from planar_biped.defaults import (
    DEFAULT_DEGREE,
    DEFAULT_NODES,
    FLIGHT_DEGREE,
    MIN_DEGREE,
    MIN_FLIGHT,
    MIN_FLIGHT_DEGREE,
    SWING_CLEARANCE,
)

DEBUG_HELP = "show tracebacks of errors (anywhere on the command line)"
# the stated maxima of the size options (docs/hardening.md): beyond them a run takes hours or
# memory without end (--nodes 10000 used 1.67 GB and printed nothing for minutes)
MAX_DEGREE = 20  # --degree, --flight-degree (a gait file's Bézier degree too)
MAX_NODES = 200  # --nodes (quadrature nodes of a phase)
MAX_INTERVALS = 160  # --intervals (the collocation's refinement stops there)
MAX_STARTS = 100  # --starts
MAX_JOBS = 256  # --jobs
MAX_REPLAY_STEPS = 200  # replay --steps (the HTML file grows with them)
MAX_SEQUENCE_STEPS = 100  # --steps-before, --steps-after of a sequence


def bounded(lowest: int, highest: int) -> Callable[[str], int]:
    """An argparse type: an integer from ``lowest`` to ``highest``, else argparse's one-line
    error naming the option (exit 2)."""

    def integer(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid int value: {text!r}") from None
        if value < lowest:
            raise argparse.ArgumentTypeError(f"must be at least {lowest}, got {value}")
        if value > highest:
            raise argparse.ArgumentTypeError(
                f"must be at most {highest} (the stated maximum), got {value}"
            )
        return value

    return integer


def common() -> argparse.ArgumentParser:
    """The options every subcommand takes too: ``--debug``."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=DEBUG_HELP)
    return common


def cp_option(p: argparse.ArgumentParser) -> None:
    """--cp C: the motor loss coefficient (default: the calibrated value)."""
    p.add_argument(
        "--cp",
        type=float,
        default=None,
        help="motor loss coefficient c_P [W/(N m)^2] (default: calibrated, 2.081e-3)",
    )


def model_options(p: argparse.ArgumentParser) -> None:
    """--robot, --map, --cp and --mu: the robot and the physics of a gait."""
    p.add_argument(
        "--robot", default="human_five_link", help="URDF path or shipped name (%(default)s)"
    )
    p.add_argument("--map", metavar="FILE", help="leg/foot name mapping of the URDF (JSON)")
    cp_option(p)
    p.add_argument("--mu", type=float, default=0.8, help="friction coefficient (default 0.8)")


def settings_options(p: argparse.ArgumentParser) -> None:
    """--degree, --flight-degree, --nodes, --clearance, --min-flight, --max-torque-rate,
    --braking-cost and --max-eigenvalue: the NLP's discretization, design bounds and cost
    (:class:`planar_biped.defaults.ProblemSettings`)."""
    p.add_argument(
        "--degree",
        type=bounded(MIN_DEGREE, MAX_DEGREE),
        default=DEFAULT_DEGREE,
        help="stance Bézier degree (default %(default)s)",
    )
    p.add_argument(
        "--flight-degree",
        type=bounded(MIN_FLIGHT_DEGREE, MAX_DEGREE),
        default=FLIGHT_DEGREE,
        help="Bézier degree of the joints in flight, running (default %(default)s)",
    )
    p.add_argument(
        "--nodes",
        type=bounded(2, MAX_NODES),
        default=DEFAULT_NODES,
        help="quadrature nodes (default %(default)s)",
    )
    p.add_argument(
        "--clearance",
        type=float,
        default=SWING_CLEARANCE,
        metavar="M",
        help="swing-foot clearance at mid-step [m] (default %(default)s)",
    )
    p.add_argument(
        "--min-flight",
        type=float,
        default=MIN_FLIGHT,
        metavar="S",
        help="shortest flight of a run [s] (default %(default)s)",
    )
    p.add_argument(
        "--max-torque-rate",
        type=float,
        default=None,
        metavar="R",
        help="bound on every joint's |du/dt| within a phase [N m/s] (default: none, the paper's)",
    )
    p.add_argument(
        "--braking-cost",
        type=float,
        default=0.0,
        metavar="K",
        help="adds K max(-P, 0) to eq. 6's max(P, 0), P = c_P u^2 + u qdot (default 0, the "
        "paper's; 1 charges |P|)",
    )
    p.add_argument(
        "--max-eigenvalue",
        type=float,
        default=None,
        metavar="LAMBDA",
        help="walking: delta^2, the restricted Poincaré map's eigenvalue, at most LAMBDA in "
        "(0, 1) (default: none, the paper's)",
    )


def jobs_option(p: argparse.ArgumentParser) -> None:
    """--jobs N: parallel worker processes."""
    p.add_argument(
        "--jobs",
        type=bounded(1, MAX_JOBS),
        default=1,
        help="parallel worker processes (default %(default)s)",
    )


def robot_override(p: argparse.ArgumentParser) -> None:
    """--robot URDF of simulate and replay: the gait's URDF when its recorded path is gone."""
    p.add_argument(
        "--robot",
        metavar="URDF",
        help="the gait's URDF (path or shipped name; must match its sha256), instead of the "
        "path the file names or the copy it carries",
    )


def starts_option(p: argparse.ArgumentParser, default: int, sweep: bool = False) -> None:
    """--starts N: multi-start (seeded random initial guesses; the cheapest converged kept);
    a sweep's continuations from both sides of each speed come on top of them."""
    p.add_argument(
        "--starts",
        type=bounded(1, MAX_STARTS),
        default=default,
        metavar="N",
        help=(
            "initial guesses per speed"
            + (
                " (the first: the continuations from both sides)"
                if sweep
                else " (--method collocation: the Bézier optima of stance degrees D, D+3, ...)"
            )
            + f"; the cheapest converged gait is kept (default {default})"
        ),
    )


def method_options(p: argparse.ArgumentParser, free_phase: bool = True) -> None:
    """--method, --intervals and (with ``free_phase``) --free-phase: the paper's Bézier NLP
    or the direct collocation of the same hybrid model (:mod:`planar_biped.collocation`)."""
    p.add_argument(
        "--method",
        choices=["bezier", "collocation"],
        default="bezier",
        help="bezier: the paper's virtual constraints (default); collocation: free torques in "
        "time, the parametrization-free optimum, from the Bézier one",
    )
    p.add_argument(
        "--intervals",
        type=bounded(4, MAX_INTERVALS),
        default=None,
        metavar="N",
        help="collocation: intervals of the first, uniform mesh (default 40; refined where "
        "the local error is largest, then checked at twice as many)",
    )
    if not free_phase:
        return
    p.add_argument(
        "--free-phase",
        action="store_true",
        help="collocation: drop theta_dot > 0 (the gait then need not be trackable by the "
        "paper's controller; the file says whether theta stayed monotone)",
    )
