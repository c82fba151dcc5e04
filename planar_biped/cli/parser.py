"""The ``planar-biped`` command line: the parser and ``main`` (commands in :mod:`commands`).

Exit status: 0 success; 1 the computation failed (no feasible or converged gait); 2 bad input
or usage. Errors are one line on stderr, never a traceback (``--debug``, anywhere on the
command line, or ``PLANAR_BIPED_DEBUG=1`` shows it, for bug reports). Heavy modules are
imported lazily. ``--version`` prints the package version (and git commit, when known).
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import os
import shlex
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from typing import NoReturn

from planar_biped import files
from planar_biped.cli import (
    commands,
    convergence_command,
    optimize_command,
    options,
    robot_commands,
    study_commands,
)
from planar_biped.defaults import SWEEP_STARTS
from planar_biped.errors import BadInput, ComputationFailed, PlanarBipedError


class _Parser(argparse.ArgumentParser):
    """argparse that raises BadInput (one line) instead of printing usage and exiting."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise BadInput(f"{self.prog}: {message} (see --help)")


def version_text() -> str:
    """``planar-biped 0.1.0`` and the git commit of the package's checkout, when known."""
    commit = files.git_commit()
    return f"planar-biped {files.package_version()}" + (f" (git {commit})" if commit else "")


class _Version(argparse.Action):
    """--version: :func:`version_text` (which asks git) only when it is given."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(version_text())
        parser.exit()


def _robot_commands(add: Callable[..., argparse.ArgumentParser]) -> None:
    """Check-robot and reduce: is a URDF a planar biped; a 3D humanoid reduced."""
    p = add("check-robot", help="say whether a URDF is a usable planar biped")
    p.add_argument("urdf", help="URDF path or shipped robot name (e.g. human_five_link)")
    p.add_argument("--map", metavar="FILE", help="leg/foot name mapping (JSON)")
    p.set_defaults(run=robot_commands.check_robot)

    p = add("reduce", help="reduce a 3D humanoid URDF to a planar five-link URDF")
    p.add_argument("urdf", help="URDF path, or erd:human / erd:talos (example-robot-data)")
    p.add_argument("--hips", help="sagittal hip joints J1,J2 (leg 0, leg 1)")
    p.add_argument("--knees", help="knee joints K1,K2")
    p.add_argument("--feet", help="sole frames F1,F2 (default: lowest foot point under ankle)")
    p.add_argument(
        "--mount-x-rotation",
        type=float,
        default=None,
        metavar="RAD",
        help="rotation about x making the model z-up (y-up models: 1.5708; within 1e-4 rad of "
        "a quarter turn counts as exactly one)",
    )
    p.add_argument(
        "--name",
        help="robot name in the URDF (default: the --out file's stem, else <source>_planar)",
    )
    p.add_argument("--out", metavar="FILE", help="output URDF (default: standard output)")
    p.set_defaults(run=robot_commands.reduce)


def _gait_commands(add: Callable[..., argparse.ArgumentParser]) -> None:
    """Optimize and transition: gaits and the maneuvers between them."""
    p = add("optimize", help="optimal walking or running gait at one speed")
    p.add_argument("gait", choices=["walking", "running"])
    p.add_argument("--speed", type=float, required=True, help="average speed [m/s]")
    options.model_options(p)
    options.settings_options(p)
    options.method_options(p)
    p.add_argument("--warm", metavar="GAIT", help="warm start from a gait file")
    options.starts_option(p, 1)
    p.add_argument("--out", metavar="FILE", help="write the gait file (only when converged)")
    p.set_defaults(run=optimize_command.optimize)

    p = add("transition", help="the walk->run or run->walk transition steps between two gait files")
    p.add_argument("source", metavar="FROM", help="gait file the transition starts from")
    p.add_argument("target", metavar="TO", help="gait file of the other gait (same robot)")
    p.add_argument("--out", required=True, metavar="SEQ", help="sequence file to write")
    p.add_argument(
        "--steps",
        type=int,
        choices=[1, 2],
        default=None,
        help="transition steps (default: one, else two when one is infeasible)",
    )
    p.set_defaults(run=commands.transition)


def _study_commands(add: Callable[..., argparse.ArgumentParser]) -> None:
    """The studies: sweep, calibrate, fidelity, transition-vs-cp, convergence."""
    p = add("sweep", help="the walk-to-run transition study over a speed range")
    p.add_argument(
        "--speeds",
        default="1.5:2.5:0.1",
        help="start:stop:step [m/s] or a list a,b,c (default %(default)s)",
    )
    p.add_argument(
        "--gaits", default="walking,running", help="comma-separated gaits (default %(default)s)"
    )
    options.model_options(p)
    p.add_argument("--out", default="sweep_out", help="output folder (default %(default)s)")
    options.jobs_option(p)
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on an existing Dask cluster (e.g. tcp://host:8786)",
    )
    p.add_argument(
        "--cold-starts",
        action="store_true",
        help="also solve every speed from the default guess and keep the cheaper gait",
    )
    options.starts_option(p, SWEEP_STARTS, sweep=True)
    options.settings_options(p)
    options.method_options(p, free_phase=False)
    p.set_defaults(run=study_commands.sweep)

    p = add("calibrate", help="the c_P at which walking at 2 m/s matches Table 1")
    p.add_argument(
        "--quantity",
        default="cot",
        choices=["cot", "w_stat"],
        help="Table 1 quantity to match (default cot = 0.1421)",
    )
    p.add_argument("--target", type=float, default=None, help="target value (default: paper)")
    p.add_argument("--speed", type=float, default=2.0, help="walking speed [m/s] (default 2)")
    p.add_argument("--robot", default="human_five_link", help="URDF path or shipped name")
    p.add_argument("--map", metavar="FILE", help="leg/foot name mapping of the URDF (JSON)")
    p.set_defaults(run=study_commands.calibrate)

    _variation_studies(add)
    convergence_command.add_parser(add)


def _variation_studies(add: Callable[..., argparse.ArgumentParser]) -> None:
    """The studies that vary what the paper leaves open: fidelity, transition-vs-cp."""
    p = add(
        "fidelity", help="the paper's unknowns, each varied: transition and Table 1 per variant"
    )
    p.add_argument(
        "--out", default="fidelity", help="output folder, resumable (default %(default)s)"
    )
    p.add_argument(
        "--speeds", default="1.5:2.3:0.1", help="start:stop:step [m/s] (default %(default)s)"
    )
    p.add_argument(
        "--robot", default="human_five_link", help="URDF path or shipped name (%(default)s)"
    )
    options.cp_option(p)
    options.jobs_option(p)
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster")
    options.starts_option(p, SWEEP_STARTS, sweep=True)
    p.set_defaults(run=study_commands.fidelity)

    p = add(
        "transition-vs-cp", help="the transition speed for c_P over a decade around the default"
    )
    p.add_argument(
        "--out", default="cp_study", help="output folder, resumable (default %(default)s)"
    )
    p.add_argument(
        "--speeds", default="1.0:2.6:0.2", help="start:stop:step [m/s] (default %(default)s)"
    )
    p.add_argument(
        "--factors",
        default="0.316,0.562,1,1.78,3.16",
        help="multiples of the default c_P (default %(default)s)",
    )
    p.add_argument(
        "--robot", default="human_five_link", help="URDF path or shipped name (%(default)s)"
    )
    options.jobs_option(p)
    p.set_defaults(run=study_commands.transition_vs_cp)


def _sim_commands(add: Callable[..., argparse.ArgumentParser]) -> None:
    """Simulate and replay: the closed loop and the viewer."""
    p = add("simulate", help="full-order closed-loop simulation of a gait or sequence file")
    p.add_argument("gait", help="gait file (planar_biped.gait) or sequence file")
    sequence_steps = options.bounded(0, options.MAX_SEQUENCE_STEPS)
    p.add_argument(
        "--steps",
        type=options.bounded(1, commands.MAX_SIMULATED_STEPS),
        default=10,
        help=f"number of steps (default 10, at most {commands.MAX_SIMULATED_STEPS})",
    )
    p.add_argument(
        "--steps-before",
        type=sequence_steps,
        default=3,
        help="sequence: steps of the first gait (3)",
    )
    p.add_argument(
        "--steps-after",
        type=sequence_steps,
        default=5,
        help="sequence: steps of the second gait (5)",
    )
    p.add_argument("--report", metavar="FILE", help="sequence: write the report as JSON")
    options.robot_override(p)
    p.add_argument(
        "--perturb",
        type=float,
        default=commands.DEFAULT_PERTURBATION,
        help="norm of a random initial perturbation of the reduced state [rad, rad/s] "
        "(default %(default)g: the start is off the orbit; 0 starts on it)",
    )
    p.add_argument(
        "--epsilon",
        type=float,
        default=0.05,
        help="controller time constant [s]: K_p = 1/eps^2, K_d = 2/eps (default %(default)g)",
    )
    p.add_argument(
        "--no-eigenvalues", action="store_true", help="skip the Poincaré map linearization"
    )
    p.set_defaults(run=commands.simulate)

    p = add("replay", help="replay a gait or a sequence in meshcat (live viewer or HTML)")
    p.add_argument("gait", help="gait file, or a sequence file (then --html is needed)")
    p.add_argument(
        "--html",
        metavar="FILE",
        help="write one self-contained HTML file (no server, no network) instead of serving",
    )
    p.add_argument(
        "--steps",
        type=options.bounded(1, options.MAX_REPLAY_STEPS),
        default=6,
        help=f"number of steps to show (default 6, at most {options.MAX_REPLAY_STEPS})",
    )
    p.add_argument(
        "--steps-before",
        type=sequence_steps,
        default=2,
        help="sequence: steps before the transition",
    )
    p.add_argument(
        "--steps-after", type=sequence_steps, default=3, help="sequence: steps after the transition"
    )
    options.robot_override(p)
    p.add_argument(
        "--no-grf", action="store_true", help="do not draw the ground reaction force arrow"
    )
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address the live viewer listens on (default %(default)s, this machine only; "
        "0.0.0.0 for every network)",
    )
    p.set_defaults(run=commands.replay)


def build_parser() -> argparse.ArgumentParser:
    """The ``planar-biped`` parser: the global options and every subcommand."""
    parser = _Parser(
        prog="planar-biped",
        description="Energy-optimal walking and running of planar five-link bipeds.",
    )
    parser.add_argument("--debug", action="store_true", help=options.DEBUG_HELP)
    parser.add_argument("--version", action=_Version, nargs=0, help="show the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    common = [options.common()]

    def add(name: str, **kwargs) -> argparse.ArgumentParser:
        return sub.add_parser(name, parents=common, **kwargs)

    _robot_commands(add)
    _gait_commands(add)
    _study_commands(add)
    _sim_commands(add)
    from planar_biped.cli import validate_command  # validate, robustness: MuJoCo

    validate_command.add_parsers(add)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv or os.environ.get("PLANAR_BIPED_DEBUG", "") not in ("", "0")
    files.set_command(shlex.join(["planar-biped", *argv]))
    try:
        args = build_parser().parse_args(argv)
        run: Callable[[argparse.Namespace], int] = args.run
        return run(args)
    except BadInput as exc:
        return _fail(exc, 2, debug)
    except ComputationFailed as exc:
        return _fail(exc, 1, debug)
    except PlanarBipedError as exc:
        return _fail(exc, 1, debug)
    except KeyboardInterrupt:
        print("planar-biped: interrupted; finished results were kept", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: still one line unless --debug
        return _fail(exc, 1, debug, prefix="internal error: ")
    finally:
        files.set_command(None)


def _fail(exc: BaseException, status: int, debug: bool, prefix: str = "") -> int:
    if debug:
        traceback.print_exc()
    message = " ".join(str(exc).split()) or type(exc).__name__
    hint = "" if debug or not prefix else " (run with --debug for the traceback)"
    print(f"planar-biped: error: {prefix}{message}{hint}", file=sys.stderr)
    return status


def run() -> NoReturn:
    """The ``planar-biped`` command: :func:`main`, then the process ends without the
    interpreter's teardown.

    Python's own exit steps run (other threads joined, ``atexit`` handlers: a sweep's worker
    pool is shut down there) and the output is flushed; only the freeing of every module's
    objects one by one (CasADi's functions, Pinocchio's models, Matplotlib) is skipped. That
    teardown took 0.07-0.12 s of ``optimize`` (after a 1.2 s command) and 0.23-0.44 s of the
    default sweep. Every file the package writes is closed (and fsynced) before ``main``
    returns, and the live viewer's server is stopped by its command.
    """
    status = main()
    shutdown = getattr(threading, "_shutdown", None)  # what the interpreter calls first
    if shutdown is not None:
        shutdown()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed pipe, a closed stream
            stream.flush()
    os._exit(status)
