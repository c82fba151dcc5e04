"""The ``optimize`` subcommand: one optimal walking or running gait at one speed.

The gait file is written only when the solve converged; otherwise the best point found goes
to ``*.unconverged.json`` beside ``--out`` and the exit status is 1.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import TYPE_CHECKING

from planar_biped.cli.arguments import (
    c_P_of,
    check_writable,
    format_metrics,
    problem_settings,
    robot_spec,
)
from planar_biped.errors import BadInput

if TYPE_CHECKING:
    from planar_biped.gait import Gait
    from planar_biped.model.robot import RobotSpec


def _check_warm(warm: Gait, gait: str, spec: RobotSpec, path: str) -> None:
    """BadInput unless the ``--warm`` gait is of the same gait type and robot (URDF sha256)."""
    if warm.gait != gait:
        raise BadInput(f"--warm {path} is a {warm.gait} gait; optimize {gait} needs a {gait} one")
    if warm.robot["urdf_sha256"] != spec.load().urdf_sha256:
        raise BadInput(
            f"--warm {path} was computed for robot {warm.robot['name']!r}, another URDF than "
            f"--robot {spec.urdf} (sha256 differs)"
        )


def optimize(args: argparse.Namespace) -> int:
    from pathlib import Path

    from planar_biped.defaults import DEFAULT_C_P
    from planar_biped.errors import OptimizationFailed
    from planar_biped.gait import load_gait, save_gait
    from planar_biped.gaits.optimize import check_inputs, optimize_gait

    check_inputs(args.speed, DEFAULT_C_P if args.cp is None else args.cp, args.mu)
    settings = problem_settings(args)
    if args.out is not None:
        check_writable(args.out, "--out")
    spec = robot_spec(args)
    spec.load()  # a one-line error for a bad URDF before any progress output
    c_P = c_P_of(args, spec)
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
    print(format_metrics(gait))
    solver = gait.solver
    if "multi_start" in solver:
        ms = solver["multi_start"]
        print(
            f"multi-start: {ms['starts_converged']}/{ms['starts']} starts converged, "
            f"{ms['starts_at_best']} within 0.1 % of the best cot"
        )
    print(
        f"converged: IPOPT {solver['status']} in {solver['iterations']} iterations, "
        f"{solver['wall_time']:.2f} s in {solver.get('solves', 1)} solve(s)"
    )
    if args.out:
        save_gait(gait, args.out)
        print(f"wrote {args.out}")
    else:
        print("no file written (--out FILE writes the gait file)")
    return 0
