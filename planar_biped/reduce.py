"""A 3D humanoid reduced to its sagittal five-link equivalent, written as a planar URDF.

Recipe (``notes/pinocchio-4.md`` §2b, verified there to 5e-13 and 4e-16):

1. load the humanoid's URDF with a fixed base (its root link's inertia sits on the universe);
2. attach it to a planar base (PX, PZ, RY joints) through a mount rotation ``R_mount`` that
   makes it z-up and facing +x (identity for Talos; a rotation about x by pi/2 for
   example-robot-data's y-up ``human``); ``appendModel`` moves the root inertia onto the pitch;
3. ``pin.buildReducedModel`` locking every joint but the base and the two sagittal hips and
   knees at the neutral configuration: the upper body (arms, head) is lumped into the trunk,
   the ankles and feet into the shanks, exactly;
4. a point foot per leg: a given frame at the sole, or else the lowest point of the foot's
   geometry at neutral, straight under the ankle (the first joint below the knee), or if no
   geometry can be loaded the lowest frame on the shank;
5. a *truly planar* five-link URDF written from the reduced model at neutral: per body its
   mass, (x, z) COM and the diagonal of its inertia about the COM in world axes (the iyy that
   the sagittal dynamics use; products of inertia and the lateral COM offset dropped), (x, z)
   joint offsets (the hips' lateral y offset kept for display; it does not enter the planar
   dynamics), axes +-y as in the model (so the joint coordinates and their signs are kept),
   and simple visuals (a box trunk, cylinder segments, sphere feet).

The written URDF is checked against the reduced model before it is returned (M, h and the
foot Jacobians at seeded random states). The same inputs always give the same text.

Sources may be a URDF path or ``erd:NAME`` for a robot of example-robot-data: ``erd:human``
(``human_description/robots/human.urdf``, y-up, hips ``*_hip_Z``, knees ``*_knee_Z``) and
``erd:talos`` (``talos_data/robots/talos_reduced.urdf``, hips ``leg_*_3_joint``, knees
``leg_*_4_joint``, soles ``*_sole_link``) come with their joint names and mount rotation, or
``erd:<path under robots/>`` for any other file of the package.

``python -m planar_biped.reduce`` regenerates the shipped ``models/urdf/talos_planar.urdf``.
"""

from __future__ import annotations

import argparse
import difflib
import hashlib
import math
import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from planar_biped.errors import BadInput, RobotModelError
from planar_biped.files import atomic_write_text
from planar_biped.robot import joint_axis

__all__ = [
    "HUMANOIDS",
    "Humanoid",
    "ReducedHumanoid",
    "example_robot_data_dir",
    "main",
    "mounted_model",
    "reduce_humanoid",
    "reduced_model",
    "resolve_source",
]

BASE_JOINTS = ("base_x", "base_z", "base_pitch")
ERD_PREFIX = "erd:"
CHECK_TOLERANCE = 1e-8  # written URDF vs reduced model, M and h (12 significant digits)
_REPO_ROOT = Path(__file__).resolve().parents[1]
_SHIPPED_URDF_DIR = _REPO_ROOT / "models" / "urdf"
_MATERIALS = {"grey": "0.6 0.6 0.6 1", "red": "0.8 0.25 0.25 1", "blue": "0.25 0.35 0.8 1"}


@dataclass(frozen=True)
class Humanoid:
    """A humanoid of example-robot-data with its sagittal joints and mount rotation.

    Attributes:
        path: The URDF, relative to example-robot-data's ``robots/`` folder.
        hips: Sagittal hip joints (leg 0, leg 1).
        knees: Knee joints (leg 0, leg 1).
        feet: Sole frames, or None for the lowest point of the foot under the ankle.
        mount_x_rotation: Rotation about x [rad] making the model z-up.
    """

    path: str
    hips: tuple[str, str]
    knees: tuple[str, str]
    feet: tuple[str, str] | None
    mount_x_rotation: float


HUMANOIDS: dict[str, Humanoid] = {
    "human": Humanoid(
        "human_description/robots/human.urdf",
        ("left_hip_Z", "right_hip_Z"),
        ("left_knee_Z", "right_knee_Z"),
        None,
        math.pi / 2,
    ),
    "talos": Humanoid(
        "talos_data/robots/talos_reduced.urdf",
        ("leg_left_3_joint", "leg_right_3_joint"),
        ("leg_left_4_joint", "leg_right_4_joint"),
        ("left_sole_link", "right_sole_link"),
        0.0,
    ),
}

# the shipped reductions: file stem -> source
SHIPPED = {"talos_planar": "erd:talos"}


# ---- sources ---------------------------------------------------------------------------


def example_robot_data_dir() -> Path:
    """The ``robots/`` folder of the installed example-robot-data.

    Looked for through the ``example_robot_data`` Python module when it exists (older
    releases), else the cmeel wheel's ``cmeel.prefix/share/example-robot-data/robots``.

    Raises:
        BadInput: If example-robot-data is not installed.
    """
    try:
        import example_robot_data  # type: ignore[import-not-found]

        probe = HUMANOIDS["talos"].path
        base = Path(example_robot_data.getModelPath(probe))
        if (base / probe).is_file():
            return base
    except Exception:  # the module is absent from recent wheels
        pass
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise BadInput(
            "example-robot-data is not installed: pip install example-robot-data"
        ) from None
    for sub in ("cmeel.prefix/share/example-robot-data/robots", "share/example-robot-data/robots"):
        path = Path(str(dist.locate_file(sub)))
        if path.is_dir():
            return path
    raise BadInput("example-robot-data is installed but its robots/ folder was not found")


def resolve_source(source: str | os.PathLike) -> tuple[Path, str, Humanoid | None]:
    """(URDF path, label for messages and the URDF header, preset or None) of a source.

    ``source`` is a URDF path, ``erd:human``, ``erd:talos`` or ``erd:<path under robots/>``.
    """
    text = str(source)
    preset = None
    if text.startswith(ERD_PREFIX):
        name = text[len(ERD_PREFIX) :]
        robots = example_robot_data_dir()
        preset = HUMANOIDS.get(name)
        relative = preset.path if preset is not None else name
        path = robots / relative
        if not path.is_file():
            raise BadInput(
                f"{text}: no such example-robot-data URDF (known: "
                f"{', '.join(ERD_PREFIX + n for n in HUMANOIDS)}, or erd:<path under robots/>)"
            )
        return path, f"example-robot-data {relative}", preset
    path = Path(text)
    if not path.is_file():
        raise RobotModelError(
            f"URDF file not found: {path} (or give {', '.join(ERD_PREFIX + n for n in HUMANOIDS)})"
        )
    return path, path.name, None


def _load_full(path: Path, label: str) -> pin.Model:
    """The humanoid with a fixed base; errors as one line naming the file."""
    try:
        text = path.read_text()
        ET.fromstring(text)
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotModelError(f"cannot read URDF {label}: {exc}") from None
    except ET.ParseError as exc:
        raise RobotModelError(f"{label} is not well-formed XML: {exc}") from None
    try:
        return pin.buildModelFromXML(text)
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotModelError(f"{label} could not be parsed as a URDF: {first}") from None


def _mount(rotation: np.ndarray | float | None) -> np.ndarray:
    """The 3x3 mount rotation from None (identity), an angle about x [rad] or a matrix."""
    if rotation is None:
        return np.eye(3)
    if np.ndim(rotation) == 0:
        return pin.utils.rotate("x", float(rotation))
    R = np.asarray(rotation, dtype=float)
    if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
        raise BadInput(f"mount rotation must be a 3x3 rotation matrix, got {R.tolist()}")
    if np.linalg.det(R) < 0:
        raise BadInput("mount rotation must be a proper rotation (determinant +1)")
    return R


# ---- the reduction ---------------------------------------------------------------------


def mounted_model(full: pin.Model, mount_rotation: np.ndarray) -> pin.Model:
    """The fixed-base humanoid attached to a PX, PZ, RY planar base through ``mount_rotation``.

    q = [x, z, pitch, the humanoid's joints...]; the root link's inertia moves to the pitch.
    """
    base = pin.Model()
    jx = base.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), BASE_JOINTS[0])
    jz = base.addJoint(jx, pin.JointModelPZ(), pin.SE3.Identity(), BASE_JOINTS[1])
    jp = base.addJoint(jz, pin.JointModelRY(), pin.SE3.Identity(), BASE_JOINTS[2])
    frame = base.addFrame(
        pin.Frame("planar_mount", jp, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME)
    )
    return pin.appendModel(base, full, frame, pin.SE3(mount_rotation, np.zeros(3)))


def reduced_model(mounted: pin.Model, kept: Sequence[str]) -> pin.Model:
    """``buildReducedModel`` of a mounted model keeping the base and ``kept`` joints.

    Every other joint is locked at the neutral configuration.
    """
    keep = set(BASE_JOINTS) | set(kept)
    lock = [j for j in range(1, mounted.njoints) if mounted.names[j] not in keep]
    return pin.buildReducedModel(mounted, lock, pin.neutral(mounted))


def _check_names(full: pin.Model, label: str, option: str, names: Sequence[str]) -> None:
    known = [full.names[j] for j in range(1, full.njoints)]
    for name in names:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise RobotModelError(f"{option}: joint {name!r} is not in {label}{hint}")


def _pair(option: str, value: Sequence[str] | None) -> tuple[str, str] | None:
    if value is None:
        return None
    if isinstance(value, str):
        value = [v.strip() for v in value.split(",")]
    items = tuple(str(v) for v in value)
    if len(items) != 2 or not all(items):
        raise BadInput(f"{option} needs two names (leg 0, leg 1), got {list(items)}")
    return items  # type: ignore[return-value]


def _ancestors(model: pin.Model, j: int) -> list[int]:
    out = []
    while j > 0:
        j = model.parents[j]
        out.append(j)
    return out


@dataclass(frozen=True)
class ReducedHumanoid:
    """The reduced sagittal model of a humanoid and what the planar URDF is written from.

    ``model`` is the 7-DOF reduced Pinocchio model (q = [x, z, pitch, kept joints in the tree's
    order]); ``feet_world`` the (x, y, z) foot points at neutral [m]; ``foot_rules`` how each
    was found; ``kept`` the hip and knee joint names of leg 0 then leg 1.
    """

    model: pin.Model
    mounted: pin.Model
    source: Path
    label: str
    mount_rotation: np.ndarray
    hips: tuple[str, str]
    knees: tuple[str, str]
    feet: tuple[str, str]
    feet_world: tuple[np.ndarray, np.ndarray]
    foot_rules: tuple[str, str]


def _geometry_lowest_points(
    full: pin.Model, path: Path, R: np.ndarray
) -> list[tuple[int, float]] | None:
    """(parent joint, lowest world z [m]) of each visual geometry at neutral, or None.

    None when the URDF's geometry (meshes) cannot be loaded.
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
        z = _lowest_z(obj.geometry, R @ placement.rotation, (R @ placement.translation)[2])
        if z is not None:
            out.append((int(obj.parentJoint), z))
    return out


def _lowest_z(shape, rotation: np.ndarray, z0: float) -> float | None:
    """The lowest world z of a coal shape placed at (rotation, centre height z0)."""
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


def _reduce(
    source: str | os.PathLike,
    hips: Sequence[str] | None,
    knees: Sequence[str] | None,
    feet: Sequence[str] | None,
    mount_rotation: np.ndarray | float | None,
) -> ReducedHumanoid:
    path, label, preset = resolve_source(source)
    hips_, knees_, feet_ = _pair("hips", hips), _pair("knees", knees), _pair("feet", feet)
    if preset is not None:
        hips_ = hips_ or preset.hips
        knees_ = knees_ or preset.knees
        if feet_ is None and knees_ == preset.knees:
            feet_ = preset.feet
        if mount_rotation is None:
            mount_rotation = preset.mount_x_rotation
    if hips_ is None or knees_ is None:
        raise BadInput(
            f"{label}: give the sagittal hip and knee joints (--hips J1,J2 --knees K1,K2)"
        )
    R = _mount(mount_rotation)
    full = _load_full(path, label)
    _check_names(full, label, "hips", hips_)
    _check_names(full, label, "knees", knees_)
    for hip, knee in zip(hips_, knees_, strict=True):
        h, k = full.getJointId(hip), full.getJointId(knee)
        if h not in _ancestors(full, k):
            raise RobotModelError(f"{label}: knee {knee!r} is not below hip {hip!r} in the tree")
        for j in (h, k):
            if full.joints[j].nv != 1 or joint_axis(full.joints[j]) is None:
                raise RobotModelError(
                    f"{label}: joint {full.names[j]!r} is "
                    f"{full.joints[j].shortname().replace('JointModel', '')}; hips and knees "
                    "must be revolute"
                )
    h0, h1 = full.getJointId(hips_[0]), full.getJointId(hips_[1])
    if h0 in _ancestors(full, h1) or h1 in _ancestors(full, h0):
        raise RobotModelError(f"{label}: hips {hips_[0]!r} and {hips_[1]!r} are on one chain")

    mounted = mounted_model(full, R)
    red = reduced_model(mounted, (*hips_, *knees_))
    names = [red.names[j] for j in range(1, red.njoints)]
    data = red.createData()
    pin.framesForwardKinematics(red, data, pin.neutral(red))
    pitch = red.getJointId(BASE_JOINTS[2])
    for j in range(pitch + 1, red.njoints):
        axis = data.oMi[j].rotation @ joint_axis(red.joints[j])
        if not np.allclose(np.abs(axis), [0.0, 1.0, 0.0], atol=1e-9):
            looks_y_up = abs(axis[2]) > 1 - 1e-9
            hint = (
                " (the model looks y-up: try a mount rotation about x of pi/2, "
                "--mount-x-rotation 1.5708)"
                if looks_y_up
                else " (not a sagittal joint, or the model needs a mount rotation)"
            )
            raise RobotModelError(
                f"{label}: joint {red.names[j]!r} rotates about "
                f"{np.round(axis, 3).tolist()} after mounting, not about +-y{hint}"
            )
    for hip, knee in zip(hips_, knees_, strict=True):
        h, k = red.getJointId(hip), red.getJointId(knee)
        if red.parents[h] != pitch or red.parents[k] != h:
            raise RobotModelError(f"{label}: unexpected reduced tree {names}")

    feet_names, feet_world, rules = [], [], []
    geometry: list[tuple[int, float]] | None = None  # loaded once, when a foot needs it
    for leg, knee in enumerate(knees_):
        k = red.getJointId(knee)
        knee_full = full.getJointId(knee)
        if feet_ is not None:
            name = feet_[leg]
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
            point = data.oMf[ids[0]].translation.copy()
            rule = f"the given frame {name!r}"
        else:
            below = [j for j in range(1, full.njoints) if full.parents[j] == knee_full]
            shank_frames = [i for i, f in enumerate(red.frames) if f.parentJoint == k]
            ankle, ankle_name = None, ""
            if below:
                ankle_name = full.names[below[0]]
                ankle = data.oMf[red.getFrameId(ankle_name)].translation.copy()
            lowest_frame = min(shank_frames, key=lambda i: data.oMf[i].translation[2])
            frame_z = data.oMf[lowest_frame].translation[2]
            if geometry is None:
                geometry = _geometry_lowest_points(full, path, R) or []
            below_knee = [
                z for j, z in geometry if j == knee_full or knee_full in _ancestors(full, j)
            ]
            if below_knee and min(below_knee) < frame_z:
                anchor = ankle if ankle is not None else data.oMf[lowest_frame].translation
                point = np.array([anchor[0], anchor[1], min(below_knee)])
                where = f" under the ankle {ankle_name!r}" if ankle is not None else ""
                rule = f"the lowest point of the foot geometry{where}"
                name = f"{_lowest_body(red, data, k)}_sole"
            else:
                point = data.oMf[lowest_frame].translation.copy()
                name = _lowest_body(red, data, k)
                rule = f"the lowest frame on the shank {name!r}"
        if point[2] >= data.oMi[k].translation[2] - 1e-6:
            raise RobotModelError(f"{label}: the foot of knee {knee!r} is not below the knee")
        feet_names.append(name)
        feet_world.append(point)
        rules.append(rule)
    return ReducedHumanoid(
        model=red,
        mounted=mounted,
        source=path,
        label=label,
        mount_rotation=R,
        hips=hips_,
        knees=knees_,
        feet=(feet_names[0], feet_names[1]),
        feet_world=(feet_world[0], feet_world[1]),
        foot_rules=(rules[0], rules[1]),
    )


def _link_masses(path: Path) -> dict[str, float]:
    """link name -> mass [kg] from the URDF text (0 for a link without <inertial>)."""
    out = {}
    for link in ET.fromstring(path.read_text()).findall("link"):
        mass = link.find("inertial/mass")
        try:
            out[link.get("name", "")] = float(mass.get("value", "0")) if mass is not None else 0.0
        except ValueError:
            out[link.get("name", "")] = 0.0
    return out


def _segment_link(red: pin.Model, j: int, masses: dict[str, float]) -> str:
    """A name for the planar link of reduced joint j: its heaviest original link."""
    bodies = [f.name for f in red.frames if f.parentJoint == j and f.type == pin.FrameType.BODY]
    if not bodies:
        return f"{red.names[j]}_link"
    return max(bodies, key=lambda b: (masses.get(b, 0.0), -bodies.index(b)))


def _lowest_body(red: pin.Model, data: pin.Data, j: int) -> str:
    """The BODY frame on reduced joint j lowest at neutral (the deepest one of equals)."""
    bodies = [
        i for i, f in enumerate(red.frames) if f.parentJoint == j and f.type == pin.FrameType.BODY
    ]
    if not bodies:
        return red.names[j]
    z = min(data.oMf[i].translation[2] for i in bodies)
    return red.frames[[i for i in bodies if data.oMf[i].translation[2] <= z + 1e-9][-1]].name


def _root_link(path: Path) -> str:
    root = ET.fromstring(path.read_text())
    links = [link.get("name", "") for link in root.findall("link")]
    children = {
        j.find("child").get("link") for j in root.findall("joint") if j.find("child") is not None
    }
    roots = [name for name in links if name not in children]
    return roots[0] if roots else "trunk"


# ---- the planar URDF -------------------------------------------------------------------


def _num(x: float) -> str:
    """12 significant digits, no ``-0``: deterministic text, ~1e-12 relative rounding."""
    s = f"{float(x) + 0.0:.12g}"
    return "0" if s in ("-0", "0") else s


def _xyz(v: Sequence[float]) -> str:
    return " ".join(_num(c) for c in v)


def _inertial(link: ET.Element, mass: float, com: np.ndarray, diag: np.ndarray) -> None:
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_xyz(com), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=_num(mass))
    ET.SubElement(
        inertial,
        "inertia",
        ixx=_num(diag[0]),
        ixy="0",
        ixz="0",
        iyy=_num(diag[1]),
        iyz="0",
        izz=_num(diag[2]),
    )


def _visual(link: ET.Element, centre, pitch: float, material: str, shape: str, **dims) -> None:
    visual = ET.SubElement(link, "visual")
    ET.SubElement(visual, "origin", xyz=_xyz(centre), rpy=f"0 {_num(pitch)} 0")
    ET.SubElement(ET.SubElement(visual, "geometry"), shape, **{k: str(v) for k, v in dims.items()})
    ET.SubElement(visual, "material", name=material)


def _segment_visual(link: ET.Element, start: np.ndarray, end: np.ndarray, material: str) -> None:
    """A cylinder from ``start`` to ``end`` (link frame, x-z plane) [m]."""
    d = end - start
    length = float(math.hypot(d[0], d[2]))
    angle = math.atan2(d[0], d[2])  # rotation about y taking the cylinder's z onto d
    if abs(angle) > math.pi / 2:  # the same cylinder, a smaller angle
        angle -= math.copysign(math.pi, angle)
    _visual(
        link,
        0.5 * (start + end),
        angle,
        material,
        "cylinder",
        radius=_num(0.09 * length),
        length=_num(length),
    )


def planar_urdf(reduced: ReducedHumanoid, name: str) -> str:
    """The truly planar five-link URDF text of a reduced humanoid (see the module docstring)."""
    red = reduced.model
    data = red.createData()
    pin.framesForwardKinematics(red, data, pin.neutral(red))
    pitch = red.getJointId(BASE_JOINTS[2])
    masses = _link_masses(reduced.source)

    def body(j: int) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
        """(joint origin world, mass, COM world, inertia diagonal about the COM, world axes)."""
        oMi, Y = data.oMi[j], red.inertias[j]
        com = oMi.translation + oMi.rotation @ Y.lever
        inertia = oMi.rotation @ Y.inertia @ oMi.rotation.T
        return oMi.translation.copy(), float(Y.mass), com, np.diag(inertia).copy()

    def planar(v: np.ndarray) -> np.ndarray:
        return np.array([v[0], 0.0, v[2]])

    total = float(pin.computeTotalMass(red))
    robot = ET.Element("robot", name=name)
    R = np.round(reduced.mount_rotation, 12) + 0.0
    sha = hashlib.sha256(reduced.source.read_bytes()).hexdigest()
    legs = "; ".join(
        f"leg {k}: hip {reduced.hips[k]}, knee {reduced.knees[k]}, foot {reduced.feet[k]} "
        f"({reduced.foot_rules[k]})"
        for k in range(2)
    )
    robot.append(
        ET.Comment(
            f" Generated by planar_biped.reduce from {reduced.label} (sha256 {sha}); do not "
            f"edit. Sagittal five-link reduction: mount rotation {R.tolist()}, every joint but "
            f"the hips and knees locked at neutral (pin.buildReducedModel), upper body lumped "
            f"into the trunk and feet into the shanks; {legs}. Per body: mass, (x, z) COM, "
            f"inertia diagonal about the COM in world axes; hip y offsets are display only. "
            f"Total mass {_num(total)} kg. "
        )
    )
    for material, rgba in _MATERIALS.items():
        ET.SubElement(ET.SubElement(robot, "material", name=material), "color", rgba=rgba)

    joint_names = {red.names[j] for j in range(1, red.njoints)}

    def link_name(wanted: str) -> str:
        return wanted if wanted not in joint_names else f"{wanted}_link"

    _, mass, com, diag = body(pitch)
    trunk_name = link_name(_root_link(reduced.source))
    trunk = ET.SubElement(robot, "link", name=trunk_name)
    _inertial(trunk, mass, planar(com), diag)
    hips_world = [data.oMi[red.getJointId(h)].translation for h in reduced.hips]
    hip_z = min(h[2] for h in hips_world)
    width = 2.0 * max(abs(h[1]) for h in hips_world) + 0.1
    height = 2.0 * max(com[2] - hip_z, 0.15)
    _visual(
        trunk,
        [com[0], 0.0, hip_z + 0.5 * height],
        0.0,
        "grey",
        "box",
        size=_xyz([0.3 * height, width, height]),
    )
    head = 0.18 * height
    _visual(trunk, [com[0], 0.0, hip_z + height + head], 0.0, "grey", "sphere", radius=_num(head))

    for leg, material in ((0, "red"), (1, "blue")):
        hip, knee = red.getJointId(reduced.hips[leg]), red.getJointId(reduced.knees[leg])
        parent = trunk_name
        parent_origin = data.oMi[pitch].translation
        for j, end in ((hip, data.oMi[knee].translation), (knee, reduced.feet_world[leg])):
            joint_origin, mass, com, diag = body(j)
            offset = joint_origin - parent_origin
            if j == knee:
                offset[1] = 0.0  # lateral offsets only at the hips (display)
            child = link_name(_segment_link(red, j, masses))
            axis = data.oMi[j].rotation @ joint_axis(red.joints[j])
            joint = ET.SubElement(robot, "joint", name=red.names[j], type="revolute")
            ET.SubElement(joint, "parent", link=parent)
            ET.SubElement(joint, "child", link=child)
            ET.SubElement(joint, "origin", xyz=_xyz(offset), rpy="0 0 0")
            ET.SubElement(joint, "axis", xyz=f"0 {'1' if axis[1] > 0 else '-1'} 0")
            iq, iv = red.joints[j].idx_q, red.joints[j].idx_v
            lower, upper = red.lowerPositionLimit[iq], red.upperPositionLimit[iq]
            if not (np.isfinite(lower) and np.isfinite(upper)) or lower >= upper:
                lower, upper = -math.pi, math.pi
            ET.SubElement(
                joint,
                "limit",
                lower=_num(lower),
                upper=_num(upper),
                effort=_num(red.effortLimit[iv]) if np.isfinite(red.effortLimit[iv]) else "1000",
                velocity=_num(red.velocityLimit[iv])
                if np.isfinite(red.velocityLimit[iv])
                else "30",
            )
            link = ET.SubElement(robot, "link", name=child)
            _inertial(link, mass, planar(com - joint_origin), diag)
            _segment_visual(link, np.zeros(3), planar(end - joint_origin), material)
            parent, parent_origin = child, joint_origin
        foot = link_name(reduced.feet[leg])
        joint = ET.SubElement(robot, "joint", name=f"{foot}_joint", type="fixed")
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=foot)
        ET.SubElement(
            joint, "origin", xyz=_xyz(planar(reduced.feet_world[leg] - parent_origin)), rpy="0 0 0"
        )
        link = ET.SubElement(robot, "link", name=foot)
        _visual(link, [0.0, 0.0, 0.0], 0.0, material, "sphere", radius="0.03")

    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def _planar_free_model(text: str) -> pin.Model:
    base = pin.Model()
    jx = base.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), BASE_JOINTS[0])
    jz = base.addJoint(jx, pin.JointModelPZ(), pin.SE3.Identity(), BASE_JOINTS[1])
    frame = base.addFrame(
        pin.Frame("base_z_frame", jz, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME)
    )
    body = pin.buildModelFromXML(text, pin.JointModelRY(), BASE_JOINTS[2])
    return pin.appendModel(base, body, frame, pin.SE3.Identity())


def check_planar_urdf(reduced: ReducedHumanoid, text: str, *, samples: int = 5) -> float:
    """Largest |difference| of M, h and the foot (x, z) Jacobians, planar URDF vs reduced model.

    At ``samples`` seeded random states (joints within +-1 rad, rates of a few rad/s).
    """
    red, planar = reduced.model, _planar_free_model(text)
    if [planar.names[j] for j in range(planar.njoints)] != [
        red.names[j] for j in range(red.njoints)
    ]:
        raise RobotModelError("the planar URDF's joints differ from the reduced model's")
    rd, pd = red.createData(), planar.createData()
    pin.forwardKinematics(red, rd, pin.neutral(red))
    feet_red = []
    for leg in range(2):
        k = red.getJointId(reduced.knees[leg])
        local = rd.oMi[k].actInv(reduced.feet_world[leg])
        feet_red.append(
            red.addFrame(
                pin.Frame(
                    f"check_foot_{leg}", k, 0, pin.SE3(np.eye(3), local), pin.FrameType.OP_FRAME
                )
            )
        )
    rd = red.createData()
    feet_planar = [planar.getFrameId(f) for f in reduced.feet]
    rng = np.random.default_rng(20240607)
    worst = 0.0
    for _ in range(samples):
        q = rng.uniform(-1.0, 1.0, red.nq)
        v = rng.uniform(-3.0, 3.0, red.nv)
        worst = max(
            worst,
            np.abs(pin.crba(red, rd, q) - pin.crba(planar, pd, q)).max(),
            np.abs(
                pin.nonLinearEffects(red, rd, q, v) - pin.nonLinearEffects(planar, pd, q, v)
            ).max(),
        )
        for fr, fp in zip(feet_red, feet_planar, strict=True):
            Jr = pin.computeFrameJacobian(red, rd, q, fr, pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
            Jp = pin.computeFrameJacobian(planar, pd, q, fp, pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
            worst = max(worst, np.abs(Jr - Jp).max())
    return float(worst)


def reduce_humanoid(
    urdf_or_robot_name: str | os.PathLike,
    hips: Sequence[str] | None = None,
    knees: Sequence[str] | None = None,
    feet: Sequence[str] | None = None,
    mount_rotation: np.ndarray | float | None = None,
    out: str | os.PathLike | None = None,
    *,
    name: str | None = None,
) -> str:
    """The planar five-link URDF (text) of a 3D humanoid's sagittal dynamics.

    Args:
        urdf_or_robot_name: A URDF path, or ``erd:human`` / ``erd:talos`` (which bring their
            joint names, feet and mount rotation) / ``erd:<path under robots/>``.
        hips: The two sagittal hip joints (leg 0, leg 1); a sequence or ``"J1,J2"``.
        knees: The two knee joints, same order.
        feet: Two sole frames (links) on the shanks, or None for the lowest point of each
            foot's geometry straight under its ankle at neutral.
        mount_rotation: The rotation of the humanoid's root link in the planar base frame
            (3x3), or an angle about x [rad]; None: identity (or the preset's).
        out: Write the text there too (atomically).
        name: The robot name in the URDF (default: the stem of ``out``, else
            ``<source stem>_planar``).

    Returns:
        The URDF text; the same inputs always give the same text.

    Raises:
        RobotModelError / BadInput: One line, for a missing file or joint, a joint that is not
            sagittal after mounting, a foot frame off the shank.
    """
    reduced = _reduce(urdf_or_robot_name, hips, knees, feet, mount_rotation)
    name = name or (Path(out).stem if out is not None else f"{reduced.source.stem}_planar")
    if not name or any(ch.isspace() for ch in name):
        raise BadInput(f"robot name must be non-empty without whitespace, got {name!r}")
    text = planar_urdf(reduced, name)
    error = check_planar_urdf(reduced, text)
    scale = max(1.0, float(pin.computeTotalMass(reduced.model)))
    if error > CHECK_TOLERANCE * scale:
        raise RobotModelError(
            f"{reduced.label}: the planar URDF differs from the reduced model by {error:.3g}"
        )
    if out is not None:
        target = Path(out)
        if not target.parent.is_dir():
            raise BadInput(f"cannot write {target}: directory {target.parent} does not exist")
        atomic_write_text(target, text)
    return text


# ---- command line ----------------------------------------------------------------------


def shipped_text(stem: str) -> str:
    """The text a shipped reduction (``talos_planar``) is regenerated to."""
    return reduce_humanoid(SHIPPED[stem], name=stem)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m planar_biped.reduce``: regenerate the shipped reduced humanoids."""
    parser = argparse.ArgumentParser(
        prog="python -m planar_biped.reduce",
        description="Regenerate models/urdf/talos_planar.urdf (see planar-biped reduce).",
    )
    parser.parse_args(sys.argv[1:] if argv is None else list(argv))
    try:
        for stem in SHIPPED:
            path = atomic_write_text(_SHIPPED_URDF_DIR / f"{stem}.urdf", shipped_text(stem))
            print(f"wrote {path}", file=sys.stderr)
    except BadInput as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
