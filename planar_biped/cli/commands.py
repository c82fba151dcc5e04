"""The ``planar-biped`` subcommands: each takes the parsed arguments and returns the exit status.

Thin: each checks its options (BadInput, exit 2), calls the library, prints what it did, and
its last line says where its files are. Long commands report on stderr through
:class:`~planar_biped.progress.Progress`; the study commands are in
:mod:`planar_biped.cli.study_commands`. Heavy modules are imported inside the commands, so
``--help`` and small commands start fast.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import TYPE_CHECKING

from planar_biped.cli.arguments import check_writable
from planar_biped.errors import BadInput
from planar_biped.progress import Progress

if TYPE_CHECKING:
    pass


DEFAULT_PERTURBATION = 1e-3  # [rad, rad/s] simulate's start, off the orbit
MAX_SIMULATED_STEPS = 1000  # a stated bound on simulate --steps


def simulate(args: argparse.Namespace) -> int:
    """``simulate GAIT``: the closed loop at ``--epsilon`` from a start off the orbit; exit 1
    when it fails, when its Poincaré map is unstable (|lambda| >= 1) or when the file's
    claims are not reproduced (:mod:`planar_biped.sim.file_check`)."""
    from pathlib import Path

    from planar_biped.gait import load_gait, robot_of
    from planar_biped.sequence import is_sequence_file
    from planar_biped.sim.closed_loop import simulate
    from planar_biped.sim.controller import PDGains

    if not math.isfinite(args.perturb) or args.perturb < 0:
        raise BadInput(f"--perturb must be a non-negative number, got {args.perturb}")
    if not (math.isfinite(args.epsilon) and args.epsilon > 0):
        raise BadInput(f"--epsilon must be a time constant > 0 [s], got {args.epsilon}")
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
        gains=PDGains.critically_damped(args.epsilon),
        eigenvalues=not args.no_eigenvalues,
        progress=progress,
    )
    bar.close()
    print(result.report())
    problems = _simulate_verdict(args, gait, robot, result)
    print("no file written (simulate checks the gait; it writes nothing)")
    for problem in problems:
        print(f"planar-biped: simulate: {problem}", file=sys.stderr)
    return 1 if problems else 0


def _simulate_verdict(args: argparse.Namespace, gait, robot, result) -> list[str]:
    """Print the closed loop's stability at epsilon and the file's claims; the problems."""
    import numpy as np

    from planar_biped.sim.file_check import check_file

    problems = [f"simulation failed: {result.failure}"] if result.failure else []
    start = "on the orbit" if args.perturb == 0 else f"{args.perturb:g} off the orbit"
    if result.eigenvalues is not None:
        lam = float(np.abs(result.eigenvalues).max())
        stable = lam < 1.0
        print(
            f"closed loop at epsilon {args.epsilon:g} s (start {start}): dominant Poincaré "
            f"|eigenvalue| {lam:.4f}, {'stable' if stable else 'UNSTABLE'}"
        )
        if not stable:
            problems.append(
                f"the closed-loop orbit is unstable at epsilon {args.epsilon:g} s "
                f"(dominant Poincaré |eigenvalue| {lam:.4f} >= 1): a smaller --epsilon "
                "tracks the virtual constraints faster"
            )
    claims = check_file(gait, robot, result.steps)
    print("the file's claims against what it reproduces:")
    for claim in claims:
        print("  " + claim.line())
    problems += [
        f"the file's {c.field} is not what it reproduces: {c.line().removeprefix('FAIL ')}"
        for c in claims
        if not c.holds
    ]
    return problems


def simulate_sequence(args: argparse.Namespace) -> int:
    """``simulate SEQ.json``: source gait, transition steps, target gait in closed loop."""
    import json
    from pathlib import Path

    from planar_biped.files import atomic_write_text
    from planar_biped.gait import robot_of
    from planar_biped.sequence import load_sequence
    from planar_biped.sim.sequence_loop import simulate_sequence

    if args.report:
        check_writable(args.report, "--report")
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

    check_writable(args.out, "--out")
    source, target = load_gait(args.source), load_gait(args.target)
    direction = check_pair(source, target)
    robot = robot_of(source, relative_to=Path(args.source).parent)
    print(
        f"optimizing the {direction} transition ({source.gait} {source.speed} m/s -> "
        f"{target.gait} {target.speed} m/s, "
        + (f"{args.steps} step(s)" if args.steps else "one step; two if one is infeasible")
        + ") ...",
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
    steps = len(sequence.steps)
    print(
        f"converged: IPOPT {solver['status']} in {solver['iterations']} iterations "
        f"({steps} transition step{'s' if steps != 1 else ''})"
    )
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
        check_writable(args.html, "--html")
    from planar_biped.sequence import is_sequence_file

    if is_sequence_file(args.gait):
        return replay_sequence(args)
    gait = load_gait(args.gait)
    robot = robot_of(gait, relative_to=Path(args.gait).parent, urdf=args.robot)
    from planar_biped import viz

    grf = not args.no_grf
    if args.html is not None:
        bar = Progress("replay")
        path = viz.replay(
            gait, steps=args.steps, robot=robot, grf=grf, html=args.html, progress=bar.line
        )
        bar.close()
        print(f"wrote {path} (open it in a web browser)")
        return 0
    vis = viz.replay(gait, steps=args.steps, robot=robot, grf=grf, live=True, host=args.host)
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
