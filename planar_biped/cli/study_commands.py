"""The study subcommands of ``planar-biped``: sweep, calibrate, fidelity, transition-vs-cp.

As :mod:`planar_biped.cli.commands`: each takes the parsed arguments, checks its options
(BadInput, exit 2), calls the library, reports progress on stderr and says where its files are.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from planar_biped.cli.arguments import (
    c_P_of,
    check_folder,
    check_scheduler,
    problem_settings,
    robot_spec,
)
from planar_biped.errors import BadInput
from planar_biped.progress import Progress, clock


def sweep(args: argparse.Namespace) -> int:
    from pathlib import Path

    from planar_biped.defaults import DEFAULT_C_P
    from planar_biped.gaits.optimize import check_inputs
    from planar_biped.study.results import SweepInterrupted
    from planar_biped.study.sweep import parse_gaits, parse_speeds, run_sweep

    check_folder(args.out, "--out")
    check_scheduler(args.scheduler)
    speeds = parse_speeds(args.speeds)
    gaits = list(dict.fromkeys(parse_gaits(args.gaits)))  # walking,walking: once
    check_inputs(speeds[0], DEFAULT_C_P if args.cp is None else args.cp, args.mu)
    settings = problem_settings(args)
    _check_sweep_method(args)
    spec = robot_spec(args)
    c_P = c_P_of(args, spec)
    bar = Progress("sweep")
    common = dict(speeds=speeds, gaits=gaits, robot=spec, c_P=c_P, mu=args.mu, jobs=args.jobs,
                  scheduler=args.scheduler, settings=settings, progress=bar.line)  # fmt: skip
    try:
        if args.method == "collocation":
            from planar_biped.study.collocation_sweep import run_collocation_sweep

            result = run_collocation_sweep(args.out, intervals=args.intervals,
                                           starts=args.starts, **common)  # fmt: skip
        else:
            result = run_sweep(args.out, cold_starts=args.cold_starts, starts=args.starts,
                               **common)  # fmt: skip
    except SweepInterrupted as stop:
        bar.close()
        done = sum(p.converged for pts in stop.result.points.values() for p in pts)
        print(
            f"planar-biped: sweep interrupted; {done} finished gaits kept in {args.out} "
            "(run the same command again to resume)",
            file=sys.stderr,
        )
        return 128 + stop.signum  # the shell convention: 130 for Ctrl-C, 143 for SIGTERM
    bar.close()
    print(result.summary())
    transitions = " and transitions/" if (Path(args.out) / "transitions").is_dir() else ""
    print(f"wrote {args.out}/sweep.json, sweep.csv, table1.md, gaits/{transitions} and the figures")
    return 0


def _check_sweep_method(args: argparse.Namespace) -> None:
    """BadInput for a sweep option that has no meaning for ``--method``."""
    if args.method == "bezier":
        if args.intervals is not None:
            raise BadInput("--intervals has no meaning for --method bezier (use --method "
                           "collocation)")  # fmt: skip
        return
    given = [name for name, on in (("--cold-starts", args.cold_starts),
                                   ("--max-eigenvalue",
                                    getattr(args, "max_eigenvalue", None) is not None))
             if on]  # fmt: skip
    if given:
        raise BadInput(f"{given[0]} has no meaning for --method collocation (each point starts "
                       "from the Bézier optimum at its speed)")  # fmt: skip


def calibrate(args: argparse.Namespace) -> int:
    from planar_biped.study.calibrate import calibrate

    if args.target is not None and not (math.isfinite(args.target) and args.target > 0):
        raise BadInput(f"--target must be a positive number, got {args.target}")
    bar = Progress("calibrate")
    evaluations = 0

    def progress(line: str) -> None:  # a bisection: the count of optimizations, no total
        nonlocal evaluations
        evaluations += 1
        elapsed = clock(time.monotonic() - bar.started)
        bar.message(f"[optimization {evaluations}, {elapsed} elapsed] {line}")

    result = calibrate(
        robot=robot_spec(args),
        quantity=args.quantity,
        target=args.target,
        speed=args.speed,
        progress=progress,
    )
    print(result.message)
    if result.c_P is None:
        return 1
    print(
        f"c_P = {result.c_P:.6g} W/(N m)^2 ({args.quantity} {result.achieved:.5f} for "
        f"walking at {args.speed} m/s)"
    )
    print(f"no file written (use --cp {result.c_P:.6g} with optimize or sweep)")
    return 0


def fidelity(args: argparse.Namespace) -> int:
    from planar_biped.defaults import DEFAULT_C_P
    from planar_biped.study.fidelity import VARIANTS, run_fidelity
    from planar_biped.study.sweep import parse_speeds

    check_folder(args.out, "--out")
    check_scheduler(args.scheduler)
    bar = Progress("fidelity", stages=len(VARIANTS))
    rows = run_fidelity(
        args.out,
        speeds=parse_speeds(args.speeds),
        robot=robot_spec(args).urdf,
        c_P=DEFAULT_C_P if args.cp is None else args.cp,
        jobs=args.jobs,
        scheduler=args.scheduler,
        starts=args.starts,
        progress=bar.line,
    )
    bar.close()
    for r in rows:
        t = r["transition"]
        where = f"transition {t['speed']:.3f} m/s" if t else r["transition_reason"]
        print(f"{r['group']} = {r['label']}: {where}")
    print(f"wrote {args.out}/fidelity.md, fidelity.json, fidelity.png and one sweep per variant")
    return 0


def transition_vs_cp(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from planar_biped.defaults import DEFAULT_C_P
    from planar_biped.files import atomic_write_text
    from planar_biped.study.cp_study import transition_versus_cp
    from planar_biped.study.sweep import parse_speeds
    from planar_biped.viz.plots import save_png, transition_cp_figure

    check_folder(args.out, "--out")
    factors = _factors(args.factors)
    bar = Progress("transition-vs-cp", stages=len(factors))
    rows = transition_versus_cp(
        args.out,
        factors=factors,
        speeds=parse_speeds(args.speeds),
        robot=args.robot,
        jobs=args.jobs,
        progress=bar.line,
    )
    bar.close()
    out = Path(args.out)
    atomic_write_text(out / "transition_vs_cp.json", json.dumps(rows, indent=1) + "\n")
    save_png(transition_cp_figure(rows, DEFAULT_C_P), out / "transition_vs_cp.png")
    for r in rows:
        t = r["transition"]
        print(f"c_P {r['c_P']:.4g}: " + (f"transition {t['speed']:.3f} m/s" if t else r["reason"]))
    print(f"wrote {out}/transition_vs_cp.png and .json")
    return 0


def _factors(text: str) -> tuple[float, ...]:
    """``--factors 0.316,1,3.16``: positive, finite multiples of the default c_P, each once."""
    try:
        factors = tuple(dict.fromkeys(float(f) for f in text.split(",")))
    except ValueError:
        factors = ()
    if not factors or not all(math.isfinite(f) and f > 0 for f in factors):
        raise BadInput(f"--factors {text!r}: give positive numbers, e.g. 0.316,1,3.16")
    return factors
