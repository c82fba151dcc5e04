"""The point foot of each leg of a reduced humanoid (step 4 of :mod:`planar_biped.model.reduce`).

A foot is found at the neutral configuration, in the world frame of the mounted model (z up,
x forward; metres), in this order of preference:

1. a given frame at the sole (it must move with the leg's knee);
2. the lowest point of the foot's visual geometry, straight under the ankle (the first joint
   below the knee in the full model): (x, y) of the ankle, z of the geometry's lowest point;
3. if no geometry can be loaded, or none lies below the shank's frames, the lowest frame on
   the shank.

Each foot comes with the rule that found it, written into the planar URDF's comment.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from planar_biped.errors import BadInput, RobotModelError
from planar_biped.model.humanoids import example_robot_data_dir

KNEE_CLEARANCE = 1e-6  # [m] a foot must lie this far below its knee at neutral


class Foot(NamedTuple):
    """A leg's point foot: its frame name, (x, y, z) world position at neutral [m] and the
    rule that found it."""

    name: str
    point: np.ndarray
    rule: str


def ancestors(model: pin.Model, j: int) -> list[int]:
    """The joints above joint ``j`` in the tree, nearest first (the universe 0 last)."""
    out = []
    while j > 0:
        j = model.parents[j]
        out.append(j)
    return out


def geometry_lowest_points(
    full: pin.Model, path: Path, R: np.ndarray
) -> list[tuple[int, float]] | None:
    """(parent joint, lowest world z [m]) of each visual geometry at neutral, or None.

    ``R`` is the mount rotation (3x3) taking the humanoid's root frame to the world. None when
    the URDF's geometry (meshes) cannot be loaded.
    """
    dirs = [str(path.parent), str(path.parent.parent), str(path.parent.parent.parent)]
    try:
        robots = example_robot_data_dir()
        dirs = [str(robots.parent.parent), str(robots.parent), *dirs]
    except BadInput:
        pass
    try:
        geom = pin.buildGeomFromUrdf(full, str(path), pin.GeometryType.VISUAL, package_dirs=dirs)
    except Exception:  # missing meshes: fall back to frames
        return None
    data, gdata = full.createData(), geom.createData()
    pin.updateGeometryPlacements(full, data, geom, gdata, pin.neutral(full))
    out = []
    for i, obj in enumerate(geom.geometryObjects):
        placement = gdata.oMg[i]
        z = lowest_z(obj.geometry, R @ placement.rotation, (R @ placement.translation)[2])
        if z is not None:
            out.append((int(obj.parentJoint), z))
    return out


def lowest_z(shape, rotation: np.ndarray, z0: float) -> float | None:
    """The lowest world z [m] of a coal shape placed at (rotation, centre height z0 [m]);
    None for a shape of another kind."""
    kind = type(shape).__name__
    if hasattr(shape, "vertices"):
        try:
            vertices = np.asarray(shape.vertices())
        except Exception:
            return None
        if vertices.size == 0:
            return None
        return float(z0 + (vertices @ rotation.T)[:, 2].min())
    r2 = rotation[2]
    if kind == "Box":
        return float(z0 - np.abs(r2) @ np.asarray(shape.halfSide))
    if kind == "Sphere":
        return float(z0 - shape.radius)
    if kind in ("Cylinder", "Capsule"):
        c = abs(r2[2])
        side = shape.radius * math.sqrt(max(1.0 - c * c, 0.0))
        cap = shape.radius if kind == "Capsule" else side
        return float(z0 - c * shape.halfLength - cap)
    return None


def lowest_body(red: pin.Model, data: pin.Data, j: int) -> str:
    """The BODY frame on reduced joint j lowest at neutral (the deepest one of equals)."""
    bodies = [
        i for i, f in enumerate(red.frames) if f.parentJoint == j and f.type == pin.FrameType.BODY
    ]
    if not bodies:
        return red.names[j]
    z = min(data.oMf[i].translation[2] for i in bodies)
    return red.frames[[i for i in bodies if data.oMf[i].translation[2] <= z + 1e-9][-1]].name


def _given_foot(red: pin.Model, data: pin.Data, label: str, knee: str, name: str) -> Foot:
    """The given sole frame ``name`` of the leg of ``knee``; RobotModelError if it is not on
    that shank."""
    k = red.getJointId(knee)
    ids = [i for i, f in enumerate(red.frames) if f.name == name]
    if not ids:
        known = [f.name for f in red.frames if f.parentJoint == k]
        close = difflib.get_close_matches(name, known, n=3)
        hint = f"; frames on that shank include {', '.join(close or known[:4])}"
        raise RobotModelError(f"feet: frame {name!r} is not in {label}{hint}")
    if red.frames[ids[0]].parentJoint != k:
        raise RobotModelError(
            f"{label}: foot frame {name!r} does not move with knee {knee!r} "
            f"(it moves with {red.names[red.frames[ids[0]].parentJoint]!r})"
        )
    return Foot(name, data.oMf[ids[0]].translation.copy(), f"the given frame {name!r}")


def _found_foot(
    full: pin.Model,
    red: pin.Model,
    data: pin.Data,
    knee: str,
    geometry: list[tuple[int, float]],
) -> Foot:
    """The foot of the leg of ``knee`` from the geometry under its ankle, else the lowest
    frame on its shank (rules 2 and 3 of the module docstring)."""
    k, knee_full = red.getJointId(knee), full.getJointId(knee)
    below = [j for j in range(1, full.njoints) if full.parents[j] == knee_full]
    shank_frames = [i for i, f in enumerate(red.frames) if f.parentJoint == k]
    ankle, ankle_name = None, ""
    if below:
        ankle_name = full.names[below[0]]
        ankle = data.oMf[red.getFrameId(ankle_name)].translation.copy()
    lowest_frame = min(shank_frames, key=lambda i: data.oMf[i].translation[2])
    frame_z = data.oMf[lowest_frame].translation[2]
    below_knee = [z for j, z in geometry if j == knee_full or knee_full in ancestors(full, j)]
    if below_knee and min(below_knee) < frame_z:
        anchor = ankle if ankle is not None else data.oMf[lowest_frame].translation
        point = np.array([anchor[0], anchor[1], min(below_knee)])
        where = f" under the ankle {ankle_name!r}" if ankle is not None else ""
        return Foot(
            f"{lowest_body(red, data, k)}_sole",
            point,
            f"the lowest point of the foot geometry{where}",
        )
    name = lowest_body(red, data, k)
    point = data.oMf[lowest_frame].translation.copy()
    return Foot(name, point, f"the lowest frame on the shank {name!r}")


def find_feet(
    full: pin.Model,
    red: pin.Model,
    path: Path,
    label: str,
    R: np.ndarray,
    knees: Sequence[str],
    feet: Sequence[str] | None,
) -> tuple[Foot, Foot]:
    """The point foot of each leg (leg 0, leg 1), see the module docstring.

    ``full`` is the humanoid with a fixed base, ``red`` its reduced mounted model, ``path``
    its URDF (for the geometry), ``R`` the mount rotation, ``knees`` the knee joints and
    ``feet`` the given sole frames or None. RobotModelError when a given frame is not on its
    shank or a foot is not below its knee.
    """
    data = red.createData()
    pin.framesForwardKinematics(red, data, pin.neutral(red))
    found = []
    geometry: list[tuple[int, float]] | None = None  # loaded once, when a foot needs it
    for leg, knee in enumerate(knees):
        if feet is not None:
            foot = _given_foot(red, data, label, knee, feet[leg])
        else:
            if geometry is None:
                geometry = geometry_lowest_points(full, path, R) or []
            foot = _found_foot(full, red, data, knee, geometry)
        if foot.point[2] >= data.oMi[red.getJointId(knee)].translation[2] - KNEE_CLEARANCE:
            raise RobotModelError(f"{label}: the foot of knee {knee!r} is not below the knee")
        found.append(foot)
    return found[0], found[1]
