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


def collocation_summary(gait: Gait) -> str:
    """The mesh rule, the largest defect, the torques' peak rate and time at the effort limit,
    theta's monotonicity and the fitted virtual constraints of a collocation gait."""
    p = gait.parameters
    change = p.get("mesh_change")
    rule = "not checked" if change is None else f"change {100 * change:.3f} %"
    at_limit = ", ".join(f"{k} {1e3 * v:.2f} ms" for k, v in p["effort_limit_time"].items() if v)
    fit = p.get("fit_error")
    return (
        f"collocation: {p['N']} intervals, cot {p.get('cot_N')} at N and {p.get('cot_2N')} at "
        f"2N ({rule}); largest defect {p['max_defect']:.2g}; peak torque rate "
        f"{p['peak_torque_rate']:.3g} N m/s; at the effort limit: {at_limit or 'none'}; theta "
        f"{'monotone' if p['theta_monotone'] else 'NOT monotone'}; virtual constraints: "
        + ("none (theta not monotone, or no Bézier within pi)" if fit is None
           else f"Bézier degree {p['fit_degree']} in theta, fit error {fit:.2g} rad")
        + _starts_summary(p.get("starts", []))
    )  # fmt: skip


def _starts_summary(starts: list[dict]) -> str:
    """'; starts: ...' of a collocation multi-start: each start's cot (or that it failed)."""
    if len(starts) < 2:
        return ""
    parts = [f"{s['start']}: " + (f"cot {s['cot']:.6f}" if s["converged"] else "not converged")
             for s in starts]  # fmt: skip
    return "; starts: " + ", ".join(parts)


def _check_method(args: argparse.Namespace) -> None:
    """BadInput for an option that has no meaning for ``--method``."""
    if args.method == "bezier":
        given = [name for name, on in (("--intervals", args.intervals is not None),
                                       ("--free-phase", args.free_phase)) if on]  # fmt: skip
        if given:
            raise BadInput(
                f"{given[0]} has no meaning for --method bezier (use --method collocation)"
            )
        return
    if args.max_eigenvalue is not None:
        raise BadInput("--max-eigenvalue is a bound of the Bézier NLP's delta^2; the "
                       "collocation does not keep it (use --method bezier)")  # fmt: skip
    from planar_biped.collocation.optimize import DEFAULT_INTERVALS, check_collocation

    check_collocation(args.gait, DEFAULT_INTERVALS if args.intervals is None else args.intervals)


def _solve(args: argparse.Namespace, spec: RobotSpec, c_P: float, settings, warm) -> Gait:
    """The gait of ``--method``: the Bézier NLP, or the collocation from the Bézier optimum."""
    if args.method == "collocation":
        from planar_biped.collocation.optimize import DEFAULT_INTERVALS, optimize_collocation

        intervals = DEFAULT_INTERVALS if args.intervals is None else args.intervals
        return optimize_collocation(spec, args.gait, args.speed, settings=settings, c_P=c_P,
                                    mu=args.mu, intervals=intervals, free_phase=args.free_phase,
                                    warm_start=warm, starts=args.starts)  # fmt: skip
    from planar_biped.gaits.optimize import optimize_gait

    return optimize_gait(args.gait, args.speed, robot=spec, c_P=c_P, mu=args.mu,
                         **dataclasses.asdict(settings), warm_start=warm,
                         starts=args.starts)  # fmt: skip


def optimize(args: argparse.Namespace) -> int:
    from pathlib import Path

    from planar_biped.defaults import DEFAULT_C_P
    from planar_biped.errors import OptimizationFailed
    from planar_biped.gait import load_gait, save_gait
    from planar_biped.gaits.optimize import check_inputs

    check_inputs(args.speed, DEFAULT_C_P if args.cp is None else args.cp, args.mu)
    _check_method(args)
    settings = problem_settings(args)
    if args.out is not None:
        check_writable(args.out, "--out")
    spec = robot_spec(args)
    spec.load()  # a one-line error for a bad URDF before any progress output
    c_P = c_P_of(args, spec)
    warm = load_gait(args.warm) if args.warm else None
    if warm is not None:
        _check_warm(warm, args.gait, spec, args.warm)
    method = "" if args.method == "bezier" else " by collocation"
    print(f"optimizing {args.gait}{method} at {args.speed} m/s for {args.robot} ...",
          file=sys.stderr)  # fmt: skip
    try:
        gait = _solve(args, spec, c_P, settings, warm)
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
    if gait.parameters.get("method") == "collocation":
        print(collocation_summary(gait))
    if args.out:
        save_gait(gait, args.out)
        print(f"wrote {args.out}")
    else:
        print("no file written (--out FILE writes the gait file)")
    return 0
