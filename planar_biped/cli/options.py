"""Options several subcommands share: the robot and its physics, the NLP settings, starts."""

from __future__ import annotations

import argparse

from planar_biped.defaults import (
    DEFAULT_DEGREE,
    DEFAULT_NODES,
    FLIGHT_DEGREE,
    MIN_FLIGHT,
    SWING_CLEARANCE,
)

DEBUG_HELP = "show tracebacks of errors (anywhere on the command line)"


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
    """--degree, --flight-degree, --nodes, --clearance, --min-flight, --max-torque-rate and
    --braking-cost: the NLP's discretization, design bounds and cost
    (:class:`planar_biped.defaults.ProblemSettings`)."""
    p.add_argument(
        "--degree",
        type=int,
        default=DEFAULT_DEGREE,
        help="stance Bézier degree (default %(default)s)",
    )
    p.add_argument(
        "--flight-degree",
        type=int,
        default=FLIGHT_DEGREE,
        help="Bézier degree of the joints in flight, running (default %(default)s)",
    )
    p.add_argument(
        "--nodes", type=int, default=DEFAULT_NODES, help="quadrature nodes (default %(default)s)"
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

    def positive(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = 0
        if value < 1:
            raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
        return value

    p.add_argument(
        "--starts",
        type=positive,
        default=default,
        metavar="N",
        help=(
            "initial guesses per speed"
            + (" (the first: the continuations from both sides)" if sweep else "")
            + f"; the cheapest converged gait is kept (default {default})"
        ),
    )


def method_options(p: argparse.ArgumentParser) -> None:
    """--method, --intervals and --free-phase: the paper's Bézier NLP or the direct
    collocation of the same hybrid model (:mod:`planar_biped.collocation`)."""
    p.add_argument(
        "--method",
        choices=["bezier", "collocation"],
        default="bezier",
        help="bezier: the paper's virtual constraints (default); collocation: free torques in "
        "time, the parametrization-free optimum, from the Bézier one",
    )
    p.add_argument(
        "--intervals",
        type=int,
        default=None,
        metavar="N",
        help="collocation: intervals of the first, uniform mesh (default 40; refined where "
        "the local error is largest, then checked at twice as many)",
    )
    p.add_argument(
        "--free-phase",
        action="store_true",
        help="collocation: drop theta_dot > 0 (the gait then need not be trackable by the "
        "paper's controller; the file says whether theta stayed monotone)",
    )
