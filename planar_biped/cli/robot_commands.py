"""The robot subcommands: ``check-robot`` (is a URDF a usable planar biped?) and ``reduce``
(a 3D humanoid URDF to its sagittal five-link equivalent)."""

from __future__ import annotations

import argparse
import sys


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

    from planar_biped.errors import BadInput
    from planar_biped.files import read_input_text

    try:
        root = ET.fromstring(read_input_text(path, "URDF"))  # a FIFO or device: not read
    except (BadInput, ET.ParseError):
        return 0
    return sum(j.get("type") not in ("fixed", None) for j in root.iter("joint"))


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
