"""``planar-biped convergence``: the transition speed and the cot at 2 m/s as the Bézier
degrees grow, the torque rate and braking variants, and the collocation limit
(:mod:`planar_biped.study.convergence`)."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from planar_biped.cli import options
from planar_biped.cli.arguments import check_folder, check_scheduler, robot_spec
from planar_biped.errors import BadInput
from planar_biped.progress import Progress


def _degrees(text: str, option: str, lowest: int) -> tuple[int, ...]:
    """``4:12`` or ``4,6,8``: integer degrees of at least ``lowest``, each once."""
    try:
        if ":" in text:
            first, last = (int(x) for x in text.split(":"))
            values = tuple(range(first, last + 1))
        else:
            values = tuple(dict.fromkeys(int(x) for x in text.split(",")))
    except ValueError:
        values = ()
    if not values or min(values) < lowest:
        raise BadInput(f"{option} {text!r}: give degrees of at least {lowest}, e.g. 4:12 or 4,6,8")
    return values


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> None:
    """The ``convergence`` subcommand's parser."""
    p = add(
        "convergence",
        help="transition and cot at 2 m/s per stance / flight degree, braking variants, "
        "collocation limit",
    )
    p.add_argument("--out", default="convergence", help="output folder, resumable (%(default)s)")
    p.add_argument("--speeds", default="1.2:2.4:0.1", help="start:stop:step [m/s] (%(default)s)")
    p.add_argument("--stance-degrees", default="4:12", help="at flight degree 3 (%(default)s)")
    p.add_argument("--flight-degrees", default="3:6", help="at stance degree 6 (%(default)s)")
    p.add_argument(
        "--no-variants", action="store_true", help="skip the torque rate and braking variants"
    )
    p.add_argument("--no-collocation", action="store_true", help="skip the collocation limit")
    p.add_argument(
        "--collocation-speeds",
        default="1.0:2.4:0.2",
        help="speeds [m/s] of the collocation limit's crossing, start:stop:step or a list "
        "(2 m/s always among them; %(default)s)",
    )
    p.add_argument(
        "--collocation-starts",
        type=options.bounded(1, options.MAX_STARTS),
        default=1,
        metavar="N",
        help="solve each collocation point from the Bézier optima of stance degrees 6, 9, ... "
        "(N of them) and keep the cheapest converged (%(default)s)",
    )
    p.add_argument("--robot", default="human_five_link", help="URDF path or shipped name")
    options.cp_option(p)
    p.add_argument("--jobs", type=int, default=1, help="parallel worker processes (%(default)s)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster")
    p.set_defaults(run=convergence)


def convergence(args: argparse.Namespace) -> int:
    from planar_biped.defaults import DEFAULT_C_P, MIN_DEGREE, MIN_FLIGHT_DEGREE
    from planar_biped.study.convergence import run_convergence, study_settings
    from planar_biped.study.sweep import parse_speeds

    check_folder(args.out, "--out")
    check_scheduler(args.scheduler)
    stance = _degrees(args.stance_degrees, "--stance-degrees", MIN_DEGREE)
    flight = _degrees(args.flight_degrees, "--flight-degrees", MIN_FLIGHT_DEGREE)
    settings = study_settings(stance, flight, variants=not args.no_variants)
    bar = Progress("convergence", stages=len(settings))
    doc = run_convergence(
        args.out,
        speeds=parse_speeds(args.speeds),
        robot=robot_spec(args).urdf,
        c_P=DEFAULT_C_P if args.cp is None else args.cp,
        jobs=args.jobs,
        scheduler=args.scheduler,
        settings=settings,
        collocation=not args.no_collocation,
        collocation_speeds=tuple(parse_speeds(args.collocation_speeds)),
        collocation_starts=args.collocation_starts,
        progress=bar.line,
    )
    bar.close()
    for r in doc["settings"]:
        t = r["transition"]
        where = f"transition {t['speed']:.3f} m/s" if t else r["transition_reason"]
        cots = ", ".join(f"{g} cot {m['cot']:.4f}" for g, m in r["at_2"].items())
        print(f"{r['name']}: {where}; at 2 m/s {cots}")
    print(f"wrote {args.out}/convergence.json, the two figures and one sweep per setting")
    return 0
