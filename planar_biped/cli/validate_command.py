"""``planar-biped validate`` and ``planar-biped robustness``: a gait in MuJoCo.

``validate GAIT --engine mujoco`` runs the gait file in MuJoCo (model from its own URDF,
checked against Pinocchio) and prints one summary line; exit 0 when the gait holds
(survives every step, within the stated tolerances), 1 when it falls or leaves them, 2 on
bad input (mujoco missing included: one line naming ``pip install ".[mujoco]"``).
``robustness GAIT --out FOLDER`` sweeps the perturbations, resumable.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from planar_biped.cli.arguments import check_folder, check_scheduler, check_writable
from planar_biped.errors import BadInput

ENGINES = ("mujoco",)
MAX_STEPS = 1000  # a stated bound on robustness --steps (validate's is the library's)


def _numbers(text: str, option: str, count: tuple[int, ...]) -> tuple[float, ...]:
    """Comma-separated finite numbers, as many as one of ``count``."""
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        values = ()
    if len(values) not in count or not all(math.isfinite(x) for x in values):
        n = " or ".join(str(c) for c in count)
        raise BadInput(f"{option} takes {n} comma-separated numbers, got {text!r}")
    return values


def _push(text: str):
    """``IMPULSE[@STEP]``: a horizontal push [N s] at mid-stance of STEP (default 5)."""
    from planar_biped.validate import Push

    impulse, _, step = text.partition("@")
    (value,) = _numbers(impulse, "--push", (1,))
    if step and not (step.isdigit() and int(step) >= 1):
        raise BadInput(f"--push IMPULSE[@STEP]: STEP must be a step number >= 1, got {step!r}")
    return Push(impulse=value, step=int(step) if step else 5)


def _noise(text: str | None) -> tuple[float, float]:
    """``SQ[,SV]``: standard deviations on q [m, rad] and v [m/s, rad/s] (SV default 0)."""
    if not text:
        return (0.0, 0.0)
    values = _numbers(text, "--noise", (1, 2))
    return (values[0], values[1] if len(values) > 1 else 0.0)


def _mass_error(text: str) -> tuple[float, dict[str, float]]:
    """``E`` (the trunk's relative mass error) or ``LINK=E,LINK=E``: (trunk factor, others)."""
    if "=" not in text:
        (e,) = _numbers(text, "--mass-error", (1,))
        factors: tuple[float, dict[str, float]] = (1.0 + e, {})
    else:
        links = {}
        for part in text.split(","):
            name, _, value = part.partition("=")
            (e,) = _numbers(value, f"--mass-error {name}", (1,))
            links[name.strip()] = 1.0 + e
        factors = (1.0, links)
    if not all(f > 0 for f in (factors[0], *factors[1].values())):
        raise BadInput(f"--mass-error must stay above -1 (a mass > 0), got {text!r}")
    return factors


def _contact(args: argparse.Namespace):
    from planar_biped.validate import ContactSettings

    default = ContactSettings()
    solref = _numbers(args.solref, "--solref", (1, 2)) if args.solref else (default.solref,)
    return ContactSettings(
        timestep=default.timestep if args.timestep is None else args.timestep,
        solref=solref[0],
        damping=solref[1] if len(solref) > 1 else default.damping,
        solimp=_numbers(args.solimp, "--solimp", (5,)) if args.solimp else default.solimp,
    )


def validate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from planar_biped.gait import load_gait, robot_of
    from planar_biped.validate import converge, require_mujoco, validate_gait

    if args.engine not in ENGINES:
        raise BadInput(f"--engine must be one of {', '.join(ENGINES)}, got {args.engine!r}")
    for path, option in ((args.json, "--json"), (args.plot, "--plot")):
        if path is not None:
            check_writable(path, option)
    require_mujoco()
    trunk, links = _mass_error(args.mass_error) if args.mass_error else (1.0, {})
    options = {
        "steps": args.steps,
        "delay": args.delay,
        "compensate": args.compensate,
        "push": _push(args.push) if args.push else None,
        "mass_scale": trunk,
        "segment_mass": links,
        "noise": _noise(args.noise),
        "epsilon": args.epsilon,
        "trace": args.plot is not None,
    }
    gait = load_gait(args.gait)
    options["robot"] = robot_of(gait, relative_to=Path(args.gait).parent)
    if args.converge:
        both = converge(gait, default=_contact(args), **options)
        report, doc = both.default, both.to_dict()
        print(both.stiff.summary().replace("in MuJoCo", "in MuJoCo (stiffer contact)"))
        print(both.summary())
        reports = [both.default, both.stiff]
    else:
        report = validate_gait(gait, contact=_contact(args), **options)
        doc, reports = report.to_dict(), [report]
    print(report.summary())
    _write(args, doc, report)
    problems = [p for r in reports for p in r.problems()]
    return 0 if not problems else 1


def _write(args: argparse.Namespace, doc: dict, report) -> None:
    from planar_biped.files import atomic_write_text, json_text

    written = []
    if args.json:
        atomic_write_text(args.json, json_text(doc))
        written.append(args.json)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        report.plot().savefig(args.plot, dpi=110)
        written.append(args.plot)
    print(f"wrote {', '.join(written)}" if written else "no file written (--json, --plot)")


def robustness(args: argparse.Namespace) -> int:
    from planar_biped.gait import load_gait
    from planar_biped.progress import Progress
    from planar_biped.validate import require_mujoco, run_robustness

    check_folder(args.out, "--out")
    check_scheduler(args.scheduler)
    if args.jobs < 1:
        raise BadInput(f"--jobs must be at least 1, got {args.jobs}")
    if not 1 <= args.steps <= MAX_STEPS:
        raise BadInput(f"--steps must be between 1 and {MAX_STEPS}, got {args.steps}")
    if not 1 <= args.push_step <= args.steps:
        raise BadInput(f"--push-step must be between 1 and --steps {args.steps}")
    require_mujoco()
    gait = load_gait(args.gait)
    bar = Progress("robustness")
    report = run_robustness(
        gait,
        args.out,
        steps=args.steps,
        push_step=args.push_step,
        jobs=args.jobs,
        scheduler=args.scheduler,
        progress=bar.line,
    )
    bar.close()
    print(report.table())
    print(f"wrote {args.out}/robustness.json, robustness.md, robustness.png and cases/")
    return 0


def _seconds(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a time >= 0 [s], got {text}")
    return value


def _validate_parser(add: Callable[..., argparse.ArgumentParser]) -> None:
    p = add("validate", help="run a gait in an engine nobody here wrote (MuJoCo)")
    p.add_argument("gait", help="gait file (planar_biped.gait)")
    p.add_argument("--engine", default="mujoco", help="the engine (only mujoco)")
    p.add_argument("--steps", type=int, default=20, help="steps to walk (default 20)")
    p.add_argument("--timestep", type=float, default=None, help="MuJoCo timestep [s] (2e-4)")
    p.add_argument("--solref", help="contact time constant [s][,damping ratio] (5e-4,1)")
    p.add_argument("--solimp", help="MuJoCo solimp d0,d_width,width,midpoint,power")
    p.add_argument(
        "--converge", action="store_true", help="rerun at 5e-5 s, solref 1.25e-4 s and compare"
    )
    p.add_argument("--delay", type=_seconds, default=0.0, help="torque delay [s] (default 0)")
    p.add_argument(
        "--compensate",
        action="store_true",
        help="delay compensation: torques computed at the state predicted one delay ahead",
    )
    p.add_argument("--push", metavar="IMPULSE[@STEP]", help="push [N s] at mid-stance of STEP")
    p.add_argument("--mass-error", metavar="E|LINK=E,...", help="relative plant mass error")
    p.add_argument("--noise", metavar="SQ[,SV]", help="sensor noise std on q [rad], v [rad/s]")
    p.add_argument("--epsilon", type=float, default=0.05, help="controller time constant [s]")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON")
    p.add_argument("--plot", metavar="FILE", help="write a figure (PNG)")
    p.set_defaults(run=validate)


def add_parsers(add: Callable[..., argparse.ArgumentParser]) -> None:
    """The ``validate`` and ``robustness`` subcommands."""
    _validate_parser(add)
    p = add("robustness", help="survival of a gait in MuJoCo under delay, pushes, mass, noise")
    p.add_argument("gait", help="gait file (planar_biped.gait)")
    p.add_argument("--out", required=True, metavar="FOLDER", help="output folder (resumable)")
    p.add_argument("--steps", type=int, default=20, help="steps per case (default 20)")
    p.add_argument("--push-step", type=int, default=5, help="the step pushed (default 5)")
    p.add_argument("--jobs", type=int, default=1, help="parallel worker processes (default 1)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster")
    p.set_defaults(run=robustness)
