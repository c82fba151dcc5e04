"""A 3D humanoid reduced to its sagittal five-link model (steps 1-4 of
:mod:`planar_biped.model.reduce`): :class:`ReducedHumanoid`.

1. load the humanoid's URDF with a fixed base (its root link's inertia sits on the universe);
2. attach it to a planar base (PX, PZ, RY joints) through a mount rotation ``R_mount`` that
   makes it z-up and facing +x (:func:`mounted_model`);
3. ``pin.buildReducedModel`` locking every joint but the base and the two sagittal hips and
   knees at the neutral configuration (:func:`reduced_model`): the upper body is lumped into
   the trunk, the ankles and feet into the shanks, exactly;
4. a point foot per leg (:mod:`planar_biped.model.humanoid_feet`).

Every input is checked on the way, with a one-line error naming the file and the joint: the
hips and knees exist, are revolute, each knee is below its hip, the hips are on two chains,
and every kept joint rotates about +-y once mounted.
"""

from __future__ import annotations

import difflib
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from planar_biped.errors import BadInput, RobotModelError
from planar_biped.files import read_input_text
from planar_biped.model.humanoid_feet import ancestors, find_feet
from planar_biped.model.humanoids import resolve_source
from planar_biped.model.topology import joint_axis
from planar_biped.model.urdf_checks import check_depth

BASE_JOINTS = ("base_x", "base_z", "base_pitch")
AXIS_TOLERANCE = 1e-4  # [rad] a hip or knee axis this close to +-y after mounting is sagittal


@dataclass(frozen=True)
class ReducedHumanoid:
    """The reduced sagittal model of a humanoid and what the planar URDF is written from.

    ``model`` is the 7-DOF reduced Pinocchio model (q = [x, z, pitch, kept joints in the tree's
    order]); ``mounted`` the full humanoid on the planar base; ``mount_rotation`` the 3x3
    rotation of the humanoid's root link in the base frame; ``feet_world`` the (x, y, z) foot
    points at neutral [m, world frame: x forward, z up]; ``foot_rules`` how each was found;
    ``hips`` and ``knees`` the joint names of leg 0 then leg 1.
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


def load_full(path: Path, label: str) -> pin.Model:
    """The humanoid with a fixed base; errors as one line naming the file."""
    text = read_input_text(path, "URDF", error=RobotModelError)
    try:
        check_depth(ET.fromstring(text), label)  # before Pinocchio's recursive reader
    except ET.ParseError as exc:
        raise RobotModelError(f"{label} is not well-formed XML: {exc}") from None
    try:
        return pin.buildModelFromXML(text)
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotModelError(f"{label} could not be parsed as a URDF: {first}") from None


def mount(rotation: np.ndarray | float | None) -> np.ndarray:
    """The 3x3 mount rotation from None (identity), an angle about x [rad] or a matrix.

    A rotation within AXIS_TOLERANCE of a quarter-turn one (an angle written with 4 digits,
    1.5708 for pi/2, or a matrix of such entries) is taken as exactly that quarter turn.
    """
    if rotation is None:
        return np.eye(3)
    if np.ndim(rotation) == 0:
        return _snapped(pin.utils.rotate("x", float(rotation)))
    R = np.asarray(rotation, dtype=float)
    if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
        raise BadInput(f"mount rotation must be a 3x3 rotation matrix, got {R.tolist()}")
    if np.linalg.det(R) < 0:
        raise BadInput("mount rotation must be a proper rotation (determinant +1)")
    return _snapped(R)


def _snapped(R: np.ndarray) -> np.ndarray:
    """``R`` with entries within AXIS_TOLERANCE of -1, 0 or 1 rounded, if all of them are."""
    rounded = np.round(R)
    return rounded if np.allclose(R, rounded, atol=AXIS_TOLERANCE) else R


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
    """RobotModelError naming the model's joints when one of ``names`` is not among them."""
    known = [full.names[j] for j in range(1, full.njoints)]
    for name in names:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise RobotModelError(
                f"{option}: joint {name!r} is not in {label}{hint} (its joints: {', '.join(known)})"
            )


def _pair(option: str, value: Sequence[str] | None) -> tuple[str, str] | None:
    """Two names (leg 0, leg 1) from a sequence or ``"A,B"``; None stays None."""
    if value is None:
        return None
    if isinstance(value, str):
        value = [v.strip() for v in value.split(",")]
    items = tuple(str(v) for v in value)
    if len(items) != 2 or not all(items):
        raise BadInput(f"{option} needs two names (leg 0, leg 1), got {list(items)}")
    return items  # type: ignore[return-value]


def _check_legs(full: pin.Model, label: str, hips: Sequence[str], knees: Sequence[str]) -> None:
    """The hips and knees exist and are revolute, each knee below its hip, the hips on two
    chains (in the full model); RobotModelError naming the joint otherwise."""
    _check_names(full, label, "hips", hips)
    _check_names(full, label, "knees", knees)
    for hip, knee in zip(hips, knees, strict=True):
        h, k = full.getJointId(hip), full.getJointId(knee)
        if h not in ancestors(full, k):
            raise RobotModelError(f"{label}: knee {knee!r} is not below hip {hip!r} in the tree")
        for j in (h, k):
            if full.joints[j].nv != 1 or joint_axis(full.joints[j]) is None:
                raise RobotModelError(
                    f"{label}: joint {full.names[j]!r} is "
                    f"{full.joints[j].shortname().replace('JointModel', '')}; hips and knees "
                    "must be revolute"
                )
    h0, h1 = full.getJointId(hips[0]), full.getJointId(hips[1])
    if h0 in ancestors(full, h1) or h1 in ancestors(full, h0):
        raise RobotModelError(f"{label}: hips {hips[0]!r} and {hips[1]!r} are on one chain")


def _check_sagittal(red: pin.Model, label: str, hips: Sequence[str], knees: Sequence[str]):
    """Every kept joint rotates about +-y at neutral once mounted, and the reduced tree is
    pitch -> hip -> knee per leg; RobotModelError with a hint otherwise."""
    names = [red.names[j] for j in range(1, red.njoints)]
    data = red.createData()
    pin.framesForwardKinematics(red, data, pin.neutral(red))
    pitch = red.getJointId(BASE_JOINTS[2])
    for j in range(pitch + 1, red.njoints):
        axis = data.oMi[j].rotation @ joint_axis(red.joints[j])
        if not np.allclose(np.abs(axis), [0.0, 1.0, 0.0], atol=AXIS_TOLERANCE):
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
    for hip, knee in zip(hips, knees, strict=True):
        h, k = red.getJointId(hip), red.getJointId(knee)
        if red.parents[h] != pitch or red.parents[k] != h:
            raise RobotModelError(f"{label}: unexpected reduced tree {names}")


def reduce_source(
    source: str | os.PathLike,
    hips: Sequence[str] | None,
    knees: Sequence[str] | None,
    feet: Sequence[str] | None,
    mount_rotation: np.ndarray | float | None,
) -> ReducedHumanoid:
    """The reduced sagittal model of a humanoid (URDF path or ``erd:NAME``; a preset brings
    its joints, feet and mount rotation where none is given). See the module docstring."""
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
    R = mount(mount_rotation)
    full = load_full(path, label)
    _check_legs(full, label, hips_, knees_)
    mounted = mounted_model(full, R)
    red = reduced_model(mounted, (*hips_, *knees_))
    _check_sagittal(red, label, hips_, knees_)
    foot0, foot1 = find_feet(full, red, path, label, R, knees_, feet_)
    return ReducedHumanoid(
        model=red,
        mounted=mounted,
        source=path,
        label=label,
        mount_rotation=R,
        hips=hips_,
        knees=knees_,
        feet=(foot0.name, foot1.name),
        feet_world=(foot0.point, foot1.point),
        foot_rules=(foot0.rule, foot1.rule),
    )
