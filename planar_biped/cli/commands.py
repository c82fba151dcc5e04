"""The ``planar-biped`` subcommands: each takes the parsed arguments and returns the exit status.

Thin: each checks its options (BadInput, exit 2), calls the library, prints what it did, and
its last line says where its files are. Long commands report on stderr through
:class:`~planar_biped.progress.Progress`; the study commands are in
:mod:`planar_biped.cli.study_commands`. Heavy modules are imported inside the commands, so
``--help`` and small commands start fast.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import sys
import time
from typing import TYPE_CHECKING

from planar_biped.defaults import ProblemSettings
from planar_biped.errors import BadInput
from planar_biped.progress import Progress

if TYPE_CHECKING:
    from planar_biped.model.robot import RobotSpec


def check_robot(args: argparse.Namespace) -> int:
    from planar_biped.errors import RobotModelError
    from planar_biped.model.robot import load_robot

    try:
        robot = load_robot(args.urdf, mapping=args.map)
    except RobotModelError as exc:
        hint = _reduce_hint(args.urdf, str(exc))
        if hint:
            raise RobotModelError(f"{exc}; {hint}") from None
        raise
    print(robot.summary())
    print("ok: a usable planar five-link biped")
    return 0


def _reduce_hint(source: str, message: str) -> str:
    """A pointer to ``reduce`` when a refused URDF looks like a 3D robot, else ""."""
    if source.startswith("erd:"):
        return (
            f"{source} is a 3D humanoid: reduce it to a planar five-link URDF first "
            f"(planar-biped reduce {source} --out planar.urdf)"
        )
    moving = _moving_joints(source)
    if moving > 4 or "not planar" in message:
        return (
            f"it has {moving} moving joints; a 3D humanoid reduces to a planar five-link URDF "
            f"with planar-biped reduce {source} --hips J1,J2 --knees K1,K2 --out planar.urdf"
        )
    return ""


def _moving_joints(path: str) -> int:
    """The number of non-fixed joints of the URDF file at ``path`` (0 if unreadable)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError):
        return 0
    return sum(j.get("type") not in ("fixed", None) for j in root.iter("joint"))


def robot_spec(args: argparse.Namespace) -> RobotSpec:
    """``--robot`` and ``--map FILE``: the robot of a command (the mapping validated now)."""
    from planar_biped.model.robot import RobotSpec

    return RobotSpec.of(args.robot, getattr(args, "map", None))


def problem_settings(args: argparse.Namespace) -> ProblemSettings:
    """--degree, --nodes, --clearance and --min-flight checked (BadInput naming the option)."""
    if args.degree < 4:
        raise BadInput(f"--degree (stance Bézier degree) must be at least 4, got {args.degree}")
    if args.nodes < 2:
        raise BadInput(f"--nodes (quadrature nodes) must be at least 2, got {args.nodes}")
    if not (math.isfinite(args.clearance) and args.clearance >= 0):
        raise BadInput(f"--clearance must be a non-negative length [m], got {args.clearance}")
    if not (math.isfinite(args.min_flight) and args.min_flight > 0):
        raise BadInput(f"--min-flight must be a positive duration [s], got {args.min_flight}")
    return ProblemSettings(args.degree, args.nodes, args.clearance, args.min_flight)


def reduce(args: argparse.Namespace) -> int:
    from planar_biped.model.reduce import reduce_humanoid
    from planar_biped.model.robot import Robot

    text = reduce_humanoid(
        args.urdf,
        hips=args.hips,
        knees=args.knees,
        feet=args.feet,
        mount_rotation=args.mount_x_rotation,
        out=args.out,
        name=args.name,
    )
    if args.out is None:
        sys.stdout.write(text)
        return 0
    print(Robot(args.out).summary())
    print(f"wrote {args.out}")
    return 0


def _check_writable(path: str, option: str) -> None:
    """BadInput before any work when the output file ``path`` cannot be written.

    An empty path or one ending in a slash (a folder) is refused; the nearest existing folder
    of ``path`` must take a (deleted at once) temporary file, so a long computation is never
    lost to an unwritable ``--out``.
    """
    import os
    import tempfile
    from pathlib import Path

    if not path.strip():
        raise BadInput(f"{option} is empty; give a file name")
    if path.endswith(("/", os.sep)):
        raise BadInput(f"{option} {path} ends in a slash (a folder); give a file name in it")
    target = Path(path)
    if target.is_dir():
        raise BadInput(f"{option} {path} is a folder; give a file name")
    folder = target.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise BadInput(f"{option} {path}: cannot write there ({exc.strerror or exc})") from None


def check_folder(path: str, option: str) -> None:
    """BadInput for an empty output-folder option (it would write into the current folder)."""
    if not path.strip():
        raise BadInput(f"{option} is empty; give a folder name")


def _check_warm(warm, gait: str, spec: RobotSpec, path: str) -> None:
    """BadInput unless the ``--warm`` gait is of the same gait type and robot (URDF sha256)."""
    if warm.gait != gait:
        raise BadInput(f"--warm {path} is a {warm.gait} gait; optimize {gait} needs a {gait} one")
    if warm.robot["urdf_sha256"] != spec.load().urdf_sha256:
        raise BadInput(
            f"--warm {path} was computed for robot {warm.robot['name']!r}, another URDF than "
            f"--robot {spec.urdf} (sha256 differs)"
        )


_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ws|wss|ucx|inproc)://)?[\w.\-\[\]:]*[\w\]]:\d{1,5}$")


def check_scheduler(address: str | None) -> None:
    """BadInput unless ``--scheduler`` looks like a Dask address, ``[tcp://]host:port``."""
    if address is not None and not _ADDRESS.match(address):
        raise BadInput(
            f"--scheduler {address!r} is not a Dask scheduler address (e.g. tcp://host:8786)"
        )


def _format_metrics(gait) -> str:
    m = gait.metrics
    return (
        f"{gait.gait} at {gait.speed} m/s (c_P {gait.c_P:g}): cot {m['cot']:.4f}, "
        f"w_stat {m['w_stat']:.4f}, w_imp {m['w_imp']:.4f}, w_mech_neg {m['w_mech_neg']:.4f}, "
        f"delta {m['delta']:.4f}, u_max {m['u_max']:.0f} N m, step {m['step_length']:.3f} m, "
        f"{m['step_frequency']:.2f} Hz"
    )


def optimize(args: argparse.Namespace) -> int:
    from pathlib import Path

    from planar_biped.defaults import DEFAULT_C_P
    from planar_biped.errors import OptimizationFailed
    from planar_biped.gait import load_gait, save_gait
    from planar_biped.gaits.optimize import check_inputs, optimize_gait

    c_P = DEFAULT_C_P if args.cp is None else args.cp
    check_inputs(args.speed, c_P, args.mu)
    settings = problem_settings(args)
    if args.out is not None:
        _check_writable(args.out, "--out")
    spec = robot_spec(args)
    spec.load()  # a one-line error for a bad URDF before any progress output
    warm = load_gait(args.warm) if args.warm else None
    if warm is not None:
        _check_warm(warm, args.gait, spec, args.warm)
    print(f"optimizing {args.gait} at {args.speed} m/s for {args.robot} ...", file=sys.stderr)
    try:
        gait = optimize_gait(
            args.gait,
            args.speed,
            robot=spec,
            c_P=c_P,
            mu=args.mu,
            **dataclasses.asdict(settings),
            warm_start=warm,
            starts=args.starts,
        )
    except OptimizationFailed as exc:
        if args.out and exc.best is not None:
            best = Path(args.out).with_suffix(".unconverged.json")
            save_gait(exc.best, best)
            raise OptimizationFailed(f"{exc} (best point written to {best})") from None
        raise
    print(_format_metrics(gait))
    solver = gait.solver
    if "multi_start" in solver:
        ms = solver["multi_start"]
        print(
            f"multi-start: {ms['starts_converged']}/{ms['starts']} starts converged, "
            f"{ms['starts_at_best']} within 0.1 % of the best cot"
        )
    print(
        f"converged: IPOPT {solver['status']} in {solver['iterations']} iterations, "
        f"{solver['wall_time']:.2f} s"
    )
    if args.out:
        save_gait(gait, args.out)
        print(f"wrote {args.out}")
    else:
        print("no file written (--out FILE writes the gait file)")
    return 0


def simulate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from planar_biped.gait import load_gait, robot_of
    from planar_biped.sequence import is_sequence_file
    from planar_biped.sim.closed_loop import simulate

    if not math.isfinite(args.perturb) or args.perturb < 0:
        raise BadInput(f"--perturb must be a non-negative number, got {args.perturb}")
    if is_sequence_file(args.gait):
        return simulate_sequence(args)
    gait = load_gait(args.gait)
    robot = robot_of(gait, relative_to=Path(args.gait).parent, urdf=args.robot)
    bar = Progress("simulate")

    def progress(k: int, n: int, record) -> None:
        bar.update(k, n, f"step {k}")
        if not bar.tty:
            bar.message(f"  simulated step {k}/{n}")

    result = simulate(
        gait,
        robot,
        steps=args.steps,
        perturbation=args.perturb,
        eigenvalues=not args.no_eigenvalues,
        progress=progress,
    )
    bar.close()
    print(result.report())
    print("no file written (simulate checks the gait; it writes nothing)")
    if result.failure:
        print(f"planar-biped: simulation failed: {result.failure}", file=sys.stderr)
    return 1 if result.failure else 0


def simulate_sequence(args: argparse.Namespace) -> int:
    """``simulate SEQ.json``: source gait, transition steps, target gait in closed loop."""
    import json
    from pathlib import Path

    from planar_biped.files import atomic_write_text
    from planar_biped.gait import robot_of
    from planar_biped.sequence import load_sequence
    from planar_biped.sim.sequence_loop import simulate_sequence

    if args.report:
        _check_writable(args.report, "--report")
    sequence = load_sequence(args.gait)
    robot = robot_of(sequence.source, relative_to=Path(args.gait).parent, urdf=args.robot)
    bar = Progress("simulate")

    def progress(k: int, n: int, label: str) -> None:
        bar.update(k, n, label)
        if not bar.tty:
            bar.message(f"  simulated step {k}/{n} ({label})")

    result = simulate_sequence(
        sequence,
        robot,
        steps_before=args.steps_before,
        steps_after=args.steps_after,
        perturbation=args.perturb,
        progress=progress,
    )
    bar.close()
    print(result.report())
    if args.report:
        atomic_write_text(args.report, json.dumps(result.to_dict(), indent=1) + "\n")
        print(f"wrote {args.report}")
    else:
        print("no file written (--report FILE writes the report)")
    if result.failure:
        print(f"planar-biped: simulation failed: {result.failure}", file=sys.stderr)
    return 1 if result.failure else 0


def transition(args: argparse.Namespace) -> int:
    """``transition FROM.json TO.json --out SEQ.json``: the transition steps, optimized."""
    import shlex
    from pathlib import Path

    from planar_biped.errors import OptimizationFailed
    from planar_biped.gait import load_gait, robot_of
    from planar_biped.gaits.transition import check_pair, optimize_transition
    from planar_biped.sequence import save_sequence

    _check_writable(args.out, "--out")
    source, target = load_gait(args.source), load_gait(args.target)
    direction = check_pair(source, target)
    robot = robot_of(source, relative_to=Path(args.source).parent)
    print(
        f"optimizing the {direction} transition ({source.gait} {source.speed} m/s -> "
        f"{target.gait} {target.speed} m/s, {args.steps or 'one or two'} step(s)) ...",
        file=sys.stderr,
    )
    command = shlex.join(["planar-biped", *sys.argv[1:]])
    try:
        sequence = optimize_transition(
            source, target, steps=args.steps, robot=robot, command=command
        )
    except OptimizationFailed as exc:
        if exc.best is not None:
            best = Path(args.out).with_suffix(".unconverged.json")
            save_sequence(exc.best, best)
            raise OptimizationFailed(f"{exc} (best point written to {best})") from None
        raise
    print(sequence.summary())
    solver = sequence.solver
    print(f"converged: IPOPT {solver['status']} in {solver['iterations']} iterations")
    save_sequence(sequence, args.out)
    print(f"wrote {args.out}")
    return 0


def _wait_until_interrupted() -> None:
    """Block until Ctrl-C (KeyboardInterrupt); the live viewer serves in the meantime."""

    while True:
        time.sleep(3600)


def replay_sequence(args: argparse.Namespace) -> int:
    """``replay SEQ.json --html FILE``: source steps, the transition, target steps."""
    from pathlib import Path

    from planar_biped.gait import robot_of
    from planar_biped.sequence import load_sequence
    from planar_biped.viz.sequence_replay import replay_sequence as replay_frames

    if args.html is None:
        raise BadInput("replay of a sequence file writes an HTML file: give --html FILE")
    sequence = load_sequence(args.gait)
    robot = robot_of(sequence.source, relative_to=Path(args.gait).parent, urdf=args.robot)
    path = replay_frames(
        sequence,
        html=args.html,
        before=args.steps_before,
        after=args.steps_after,
        robot=robot,
        grf=not args.no_grf,
    )
    print(f"wrote {path} (open it in a web browser)")
    return 0


def replay(args: argparse.Namespace) -> int:
    from pathlib import Path

    from planar_biped.gait import load_gait, robot_of

    if args.steps < 1:
        raise BadInput(f"replay: --steps must be >= 1, got {args.steps}")
    if args.html is not None:
        _check_writable(args.html, "--html")
    from planar_biped.sequence import is_sequence_file

    if is_sequence_file(args.gait):
        return replay_sequence(args)
    gait = load_gait(args.gait)
    robot = robot_of(gait, relative_to=Path(args.gait).parent, urdf=args.robot)
    from planar_biped import viz

    grf = not args.no_grf
    if args.html is not None:
        path = viz.replay(gait, steps=args.steps, robot=robot, grf=grf, html=args.html)
        print(f"wrote {path} (open it in a web browser)")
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
