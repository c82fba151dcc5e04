"""What the subcommands check of their options before any work (BadInput names the option).

The robot (``--robot``, ``--map``), the NLP settings (``--degree``, ``--nodes``, ...), output
files and folders (an unwritable ``--out`` is refused before a long computation), a Dask
``--scheduler`` address, and the one-line metrics summary the gait commands print.
"""

from __future__ import annotations

import argparse
import math
import re
from typing import TYPE_CHECKING

from planar_biped.defaults import ProblemSettings
from planar_biped.errors import BadInput

if TYPE_CHECKING:
    from planar_biped.gait import Gait
    from planar_biped.model.robot import RobotSpec


def robot_spec(args: argparse.Namespace) -> RobotSpec:
    """``--robot`` and ``--map FILE``: the robot of a command (the mapping validated now)."""
    from planar_biped.model.robot import RobotSpec

    return RobotSpec.of(args.robot, getattr(args, "map", None))


def problem_settings(args: argparse.Namespace) -> ProblemSettings:
    """--clearance, --min-flight, --max-torque-rate, --braking-cost and --max-eigenvalue
    checked (BadInput naming the option); --degree, --flight-degree and --nodes are bounded
    by their argparse types (:func:`planar_biped.cli.options.bounded`)."""
    if not (math.isfinite(args.clearance) and args.clearance >= 0):
        raise BadInput(f"--clearance must be a non-negative length [m], got {args.clearance}")
    if not (math.isfinite(args.min_flight) and args.min_flight > 0):
        raise BadInput(f"--min-flight must be a positive duration [s], got {args.min_flight}")
    rate, k = args.max_torque_rate, args.braking_cost
    if rate is not None and not (math.isfinite(rate) and rate > 0):
        raise BadInput(f"--max-torque-rate must be a positive rate [N m/s], got {rate}")
    if not (math.isfinite(k) and k >= 0):
        raise BadInput(f"--braking-cost must be a non-negative number, got {k}")
    bound = _max_eigenvalue(args)
    return ProblemSettings(
        args.degree, args.nodes, args.clearance, args.min_flight, args.flight_degree, rate, k,
        bound,
    )  # fmt: skip


def _max_eigenvalue(args: argparse.Namespace) -> float | None:
    """--max-eigenvalue: in (0, 1), and only for walking (``optimize running`` or a sweep
    whose --gaits name running: BadInput with the reason)."""
    bound = args.max_eigenvalue
    if bound is None:
        return None
    if not 0 < bound < 1:  # NaN too
        raise BadInput(
            f"--max-eigenvalue must be in (0, 1) (a bound on walking's delta^2), got {bound}"
        )
    gaits = [args.gait] if hasattr(args, "gait") else args.gaits.split(",")
    if "running" in [g.strip() for g in gaits]:
        raise BadInput(
            "--max-eigenvalue is for walking only: running's restricted Poincaré map is not "
            "delta^2 (its lift-off and touchdown move with the orbit; give a sweep --gaits "
            "walking)"
        )
    return bound


def check_writable(path: str, option: str) -> None:
    """BadInput before any work when the output file ``path`` cannot be written.

    An empty path or one ending in a slash (a folder) is refused, and whatever the writer
    (:func:`planar_biped.files.output_target`) refuses: a folder, a socket, a block device, a
    path below a file. A device or FIFO is written into; for a file (a symlink's target), the
    nearest existing folder must take a (deleted at once) temporary file, so a long
    computation is never lost to an unwritable ``--out``.
    """
    import os
    import tempfile

    from planar_biped.files import output_target

    if not path.strip():
        raise BadInput(f"{option} is empty; give a file name")
    if path.endswith(("/", os.sep)):
        raise BadInput(f"{option} {path} ends in a slash (a folder); give a file name in it")
    try:
        target, kind = output_target(path)
    except BadInput as exc:
        raise BadInput(f"{option} {exc}") from None
    if kind == "stream":
        return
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


_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ws|wss|ucx|inproc)://)?[\w.\-\[\]:]*[\w\]]:\d{1,5}$")


def check_scheduler(address: str | None) -> None:
    """BadInput unless ``--scheduler`` looks like a Dask address, ``[tcp://]host:port``."""
    if address is not None and not _ADDRESS.match(address):
        raise BadInput(
            f"--scheduler {address!r} is not a Dask scheduler address (e.g. tcp://host:8786)"
        )


def c_P_of(args: argparse.Namespace, spec: RobotSpec) -> float:
    """``--cp``, else the default, with a one-line note on stderr when the default (the human
    model's calibration) is applied to another robot, whose motors it does not describe."""
    import sys

    from planar_biped.defaults import DEFAULT_C_P, DEFAULT_ROBOT
    from planar_biped.model.robot import RobotSpec

    if args.cp is not None:
        return args.cp
    if spec.load().urdf_sha256 != RobotSpec.of(DEFAULT_ROBOT).load().urdf_sha256:
        print(
            f"note: c_P {DEFAULT_C_P:g} is the calibration of the {DEFAULT_ROBOT} model (its "
            "walking cot at 2 m/s fitted to the paper's 0.1421); for this robot's motors give "
            f"--cp, or fit one with planar-biped calibrate --robot {spec.urdf}",
            file=sys.stderr,
        )
    return DEFAULT_C_P


def format_metrics(gait: Gait) -> str:
    """One line: the gait, its speed and c_P, and the Table 1 quantities."""
    m = gait.metrics
    return (
        f"{gait.gait} at {gait.speed} m/s (c_P {gait.c_P:g}): cot {m['cot']:.4f}, "
        f"w_stat {m['w_stat']:.4f}, w_imp {m['w_imp']:.4f}, w_mech_neg {m['w_mech_neg']:.4f}, "
        f"delta {m['delta']:.4f}, u_max {m['u_max']:.0f} N m, step {m['step_length']:.3f} m, "
        f"{m['step_frequency']:.2f} Hz"
    )
