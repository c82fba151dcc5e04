"""The small JSON mapping that names a robot's legs and feet where the URDF tree is ambiguous.

::

    {"legs": [{"hip": "L_HipPitch", "knee": "L_Knee", "foot": "L_sole"},
              {"hip": "R_HipPitch", "knee": "R_Knee", "foot": "R_sole"}]}

Every key is optional; the list order is the legs' order, leg 0 first. A robot takes it as a
file or a dict (``Robot(urdf, mapping=...)``, the command line's ``--map FILE``), else from
``<urdf stem>.map.json`` beside the URDF.

A URDF without a sole frame names its foot as a point on a link (the shank, or a link fixed
to it): ``"foot": {"link": "left_shin", "xyz": [0, 0, -0.4]}`` ([m] in the link's frame). The
robot adds a frame there named ``left_shin@0,0,-0.4`` (:func:`point_foot_name`), the name a
gait file's ``feet`` record then carries and that rebuilds the same foot.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path

from planar_biped.errors import RobotModelError
from planar_biped.files import read_input_text

MAPPING_SUFFIX = ".map.json"  # <urdf stem>.map.json beside the URDF
MAPPING_KEYS = ("hip", "knee", "foot")
POINT_MARK = "@"  # a foot frame name link@x,y,z: a point on a link [m]


def point_foot_name(link: str, xyz: Sequence[float]) -> str:
    """The frame name of a foot point on a link: ``link@x,y,z`` (shortest exact decimals)."""
    return f"{link}{POINT_MARK}" + ",".join(repr(float(c)) for c in xyz)


def parse_point_foot(name: str) -> tuple[str, list[float]] | None:
    """(link, xyz [m]) of a ``link@x,y,z`` foot name, else None (a plain frame name)."""
    link, mark, rest = name.rpartition(POINT_MARK)
    if not mark or not link:
        return None
    try:
        xyz = [float(c) for c in rest.split(",")]
    except ValueError:
        return None
    return (link, xyz) if len(xyz) == 3 and all(map(math.isfinite, xyz)) else None


def mapping_path_for(urdf: str | os.PathLike) -> Path:
    """The default mapping file of a URDF: ``<urdf stem>.map.json`` beside it."""
    path = Path(urdf)
    return path.with_name(path.stem + MAPPING_SUFFIX)


def read_mapping(source: str | os.PathLike | dict) -> tuple[list[dict[str, str]], str]:
    """The legs of a mapping (a JSON file or a dict) and a label naming it in messages.

    The mapping is ``{"legs": [{"hip": ..., "knee": ..., "foot": ...}, {...}]}``: two entries,
    leg 0 first, each naming any of the hip joint, the knee joint and the foot (a link or
    frame on the shank). A top-level ``"comment"`` is allowed.

    Raises:
        RobotModelError: One line naming the file and what is wrong.
    """
    if isinstance(source, dict):
        doc, label = source, "mapping"
    else:
        path = Path(source)
        label = f"mapping {path}"
        try:
            doc = json.loads(read_input_text(path, "mapping", error=RobotModelError))
        except (ValueError, RecursionError) as exc:
            raise RobotModelError(f"{label} is not valid JSON: {exc}") from None
    expected = '{"legs": [{"hip": ..., "knee": ..., "foot": ...}, {...}]}'
    if not isinstance(doc, dict) or not isinstance(doc.get("legs"), list):
        raise RobotModelError(f"{label}: expected {expected}")
    extra = sorted(set(doc) - {"legs", "comment"})
    if extra:
        raise RobotModelError(f"{label}: unknown keys {extra}; expected {expected}")
    legs = doc["legs"]
    if len(legs) != 2:
        raise RobotModelError(f"{label}: {len(legs)} legs listed, expected 2")
    out = []
    for k, entry in enumerate(legs):
        if not isinstance(entry, dict) or not entry:
            raise RobotModelError(f"{label}: leg {k} must name a hip, knee or foot")
        unknown = sorted(set(entry) - set(MAPPING_KEYS))
        if unknown:
            raise RobotModelError(
                f"{label}: leg {k} has unknown keys {unknown} (allowed: hip, knee, foot)"
            )
        entry = dict(entry)
        foot = entry.get("foot")
        if isinstance(foot, dict):
            entry["foot"] = _point_foot(foot, f"{label}: leg {k} foot")
        if not all(isinstance(v, str) and v for v in entry.values()):
            raise RobotModelError(f"{label}: leg {k}: names must be non-empty strings")
        out.append(entry)
    return out, label


def _point_foot(foot: dict, where: str) -> str:
    """The frame name of a ``{"link": ..., "xyz": [x, y, z]}`` foot (RobotModelError if bad)."""
    link, xyz = foot.get("link"), foot.get("xyz")
    ok = set(foot) == {"link", "xyz"} and isinstance(link, str) and link
    ok = ok and isinstance(xyz, list) and len(xyz) == 3
    ok = ok and all(isinstance(c, int | float) and math.isfinite(c) for c in xyz)
    if not ok:
        raise RobotModelError(
            f'{where}: expected {{"link": <link name>, "xyz": [x, y, z]}} (a point in metres)'
        )
    return point_foot_name(link, xyz)


def legs_mapping(legs: Sequence[Sequence[str]], feet: Sequence[str]) -> dict:
    """The mapping that names a gait file's legs and feet (its ``trajectory`` record).

    ``Robot(urdf, mapping=legs_mapping(traj["legs"], traj["feet"]))`` rebuilds the robot
    exactly as the gait was computed, whatever mapping was used then.
    """
    return {
        "legs": [
            {"hip": str(leg[0]), "knee": str(leg[1]), "foot": str(foot)}
            for leg, foot in zip(legs, feet, strict=True)
        ]
    }
