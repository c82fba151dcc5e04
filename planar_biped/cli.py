"""The ``planar-biped`` command line: a thin layer over the library (DESIGN.md, contract).

Exit status: 0 success; 1 the computation failed (no feasible or converged gait); 2 bad input
or usage. Errors are one line on stderr, never a traceback (``--debug`` or
``PLANAR_BIPED_DEBUG=1`` shows it, for bug reports). Heavy modules are imported lazily.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from collections.abc import Callable, Sequence

from planar_biped.errors import BadInput, ComputationFailed, PlanarBipedError


class _Parser(argparse.ArgumentParser):
    """argparse that raises BadInput (one line) instead of printing usage and exiting."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise BadInput(f"{self.prog}: {message} (see --help)")


def _check_robot(args: argparse.Namespace) -> int:
    from planar_biped.robot import load_robot

    robot = load_robot(args.urdf)
    print(robot.summary())
    print("ok: a usable planar five-link biped")
    return 0


def _wait_until_interrupted() -> None:
    """Block until Ctrl-C (KeyboardInterrupt); the live viewer serves in the meantime."""
    import time

    while True:
        time.sleep(3600)


def _replay(args: argparse.Namespace) -> int:
    from pathlib import Path

    from planar_biped.gait import load_gait
    from planar_biped.robot import Robot

    if args.steps < 1:
        raise BadInput(f"replay: --steps must be >= 1, got {args.steps}")
    gait = load_gait(args.gait)
    robot = Robot(gait.resolve_urdf(relative_to=Path(args.gait).parent))
    from planar_biped import viz

    grf = not args.no_grf
    if args.html is not None:
        path = viz.replay(gait, steps=args.steps, robot=robot, grf=grf, html=args.html)
        print(path)
        return 0
    vis = viz.replay(gait, steps=args.steps, robot=robot, grf=grf, live=True)
    print(f"replaying {args.gait} at {vis.url()} (Ctrl-C to stop)", flush=True)
    try:
        _wait_until_interrupted()
    except KeyboardInterrupt:
        pass
    finally:
        server = getattr(vis.window, "server_proc", None)
        if server is not None:
            server.terminate()
            server.wait(timeout=10)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="planar-biped",
        description="Energy-optimal walking and running of planar five-link bipeds.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("check-robot", help="say whether a URDF is a usable planar biped")
    p.add_argument("urdf", help="URDF path or shipped robot name (e.g. human_five_link)")
    p.set_defaults(run=_check_robot)

    p = sub.add_parser("replay", help="replay a gait in meshcat (live viewer or an HTML file)")
    p.add_argument("gait", help="gait file (JSON, planar_biped.gait)")
    p.add_argument(
        "--html",
        metavar="FILE",
        help="write one self-contained HTML file (no server, no network) instead of serving",
    )
    p.add_argument("--steps", type=int, default=6, help="number of steps to show (default 6)")
    p.add_argument(
        "--no-grf", action="store_true", help="do not draw the ground reaction force arrow"
    )
    p.set_defaults(run=_replay)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv or os.environ.get("PLANAR_BIPED_DEBUG", "") not in ("", "0")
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


def _fail(exc: BaseException, status: int, debug: bool, prefix: str = "") -> int:
    if debug:
        traceback.print_exc()
    message = " ".join(str(exc).split()) or type(exc).__name__
    hint = "" if debug or not prefix else " (run with --debug for the traceback)"
    print(f"planar-biped: error: {prefix}{message}{hint}", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
