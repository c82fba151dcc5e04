"""A planar biped's structure from its URDF tree: the free model, the legs and the feet.

The free (flight) model has ``q = v = [x, z, pitch, joints...]``, (x, z, pitch) the pose of the
URDF's root link frame, built as PX and PZ joints in front of the URDF loaded under a pitch
(RY) root joint (not ``JointModelPlanar``, whose q holds cos/sin). The legs are two chains
root -> hip -> knee -> foot frame, every joint revolute about +-y (either sign, per joint), in
any naming; fixed joints (a massless ``base_link``, sensor links) are merged by Pinocchio; the
foot of a leg is a frame on the shank found by the rules of :func:`_find_foot`, or named by a
mapping (:mod:`planar_biped.model.mapping`).

The URDF's own text is checked first (:mod:`planar_biped.model.urdf_checks`: limits, mimic
joints, inertia).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from planar_biped.errors import RobotModelError
from planar_biped.model.urdf_checks import check_depth, check_inertials, note_once, prepare

FOOT_WORDS = ("foot", "sole", "toe", "ankle", "contact")


@dataclass(frozen=True)
class Leg:
    """One leg: hip and knee joint names, their indices in q and v, the foot frame.

    ``hip_sign``/``knee_sign`` are +1 when the URDF joint axis is +y and -1 when it is -y,
    so that ``sign * q`` is the rotation about +y (a positive knee rotation about +y is
    flexion for a leg hanging down: the foot moves behind the knee).
    """

    hip: str
    knee: str
    foot: str
    hip_index: int
    knee_index: int
    foot_frame_id: int
    hip_sign: float
    knee_sign: float
    foot_rule: str = ""  # how the foot was found (for ``check-robot``)


def joint_axis(joint: pin.JointModel) -> np.ndarray | None:
    """The rotation axis (joint frame) of a 1-DOF revolute joint, else None."""
    kind = joint.shortname()
    if kind in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return np.eye(3)["XYZ".index(kind[-1])]
    if kind == "JointModelRevoluteUnaligned":
        return np.asarray(joint.extract().axis, dtype=float)
    return None


def load_body(text: str, label: str) -> pin.Model:
    """The URDF text under a pitch (RY) root joint, with errors turned into one line.

    ``label`` names the URDF in messages (its file name). Its depth and inertia are checked
    before Pinocchio reads it (:mod:`planar_biped.model.urdf_checks`); a tensor that is only
    planar gets a one-line note on stderr (once per process).
    """
    try:  # parse in Python first: urdfdom prints its own errors to the C stderr
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise RobotModelError(f"{label} is not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise RobotModelError(f"{label} is not a URDF: its root element is <{root.tag}>")
    check_depth(root, label)
    note_once(check_inertials(root, label))
    text = prepare(root, label)
    try:
        return pin.buildModelFromXML(text, pin.JointModelRY(), "base_pitch")
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError with long texts
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotModelError(f"{label} could not be parsed as a URDF: {first}") from None


def add_point_foot(model: pin.Model, name: str, link: str, xyz: list[float], label: str) -> None:
    """Add a frame ``name`` at ``xyz`` [m] in link ``link``'s frame (a foot point)."""
    ids = [i for i, f in enumerate(model.frames) if f.name == link and f.type == pin.FrameType.BODY]
    if not ids:
        raise RobotModelError(f"{label}: foot point on {link!r}, which is not a link of the URDF")
    body = model.frames[ids[0]]
    placement = body.placement * pin.SE3(np.eye(3), np.asarray(xyz, dtype=float))
    model.addFrame(pin.Frame(name, body.parentJoint, ids[0], placement, pin.FrameType.OP_FRAME))


def free_model(body: pin.Model) -> pin.Model:
    """PX and PZ joints in front of the pitch-rooted URDF model: the 7-DOF flight model."""
    base = pin.Model()
    jx = base.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "base_x")
    jz = base.addJoint(jx, pin.JointModelPZ(), pin.SE3.Identity(), "base_z")
    frame = base.addFrame(
        pin.Frame("base_z_frame", jz, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME)
    )
    return pin.appendModel(base, body, frame, pin.SE3.Identity())


# ---- legs and feet from the tree -------------------------------------------------------


def _distance_from_joint(model: pin.Model, frame: int) -> float:
    """Distance [m] of a frame from the origin of the joint it moves with."""
    return float(np.linalg.norm(model.frames[frame].placement.translation))


def _find_foot(
    model: pin.Model,
    knee: int,
    name: str,
    wanted: str | None = None,
    label: str = "mapping",
    hint: str = "",
) -> tuple[int, str]:
    """The foot frame of a shank and the rule that found it.

    Rules, in order: (1) the frame the mapping names (a link or frame moving with the knee);
    (2) the only leaf frame on the shank (a frame moving with the knee that no other frame
    hangs from, not at the knee itself: a massless link on a fixed joint at the sole); (3) of
    several leaves, the only one named like a foot (foot, sole, toe, ankle, contact);
    (4) of several (named) leaves, the one farthest from the knee. Equally far: ambiguous.
    ``hint`` ends the message when there is no foot (:func:`suggest_foot`).
    """
    frames = list(model.frames)
    if wanted is not None:
        ids = [i for i, f in enumerate(frames) if f.name == wanted]
        if not ids:
            raise RobotModelError(f"{label}: foot {wanted!r} is not a link or frame of the URDF")
        on_shank = [i for i in ids if frames[i].parentJoint == knee]
        if not on_shank:
            other = model.names[frames[ids[0]].parentJoint]
            raise RobotModelError(
                f"{label}: foot {wanted!r} is not on the shank of knee {name!r} "
                f"(it moves with joint {other!r})"
            )
        bodies = [i for i in on_shank if frames[i].type == pin.FrameType.BODY]
        foot = (bodies or on_shank)[0]
        if _distance_from_joint(model, foot) < 1e-9:
            raise RobotModelError(
                f"{label}: foot {wanted!r} is at knee {name!r}: a point foot is at the sole"
            )
        return foot, "named by the mapping"
    is_parent = {f.parentFrame for f in frames}
    leaves = [
        i
        for i, f in enumerate(frames)
        if f.parentJoint == knee
        and i not in is_parent
        and f.type != pin.FrameType.JOINT
        and _distance_from_joint(model, i) > 1e-9
    ]
    if not leaves:
        raise RobotModelError(
            f"no foot frame below knee {name!r}: add a fixed joint to a massless link at the "
            f"sole (or name the foot in a mapping{hint})"
        )
    if len(leaves) == 1:
        return leaves[0], "the only leaf frame on the shank"
    named = [i for i in leaves if any(w in frames[i].name.lower() for w in FOOT_WORDS)]
    if len(named) == 1:
        return named[0], f"the only one of {len(leaves)} leaf frames on the shank named like a foot"
    pool = named or leaves
    dist = np.array([_distance_from_joint(model, i) for i in pool])
    if np.sum(np.isclose(dist, dist.max(), rtol=0.0, atol=1e-9)) > 1:
        names = ", ".join(frames[i].name for i in pool)
        raise RobotModelError(
            f"ambiguous foot frames below knee {name!r}: {names} (equally far from the knee); "
            "name the foot in a mapping <urdf stem>.map.json: "
            '{"legs": [{"hip": ..., "knee": ..., "foot": ...}, {...}]}'
        )
    kind = f"{len(pool)} leaf frames named like a foot" if named else f"{len(pool)} leaf frames"
    return pool[int(np.argmax(dist))], f"the farthest from the knee of {kind} on the shank"


def _geometry_ends(element: ET.Element) -> list[np.ndarray]:
    """The ends [m, link frame] of a <visual>/<collision> shape along its own z axis."""
    origin = element.find("origin")
    xyz = np.zeros(3)
    rotation = np.eye(3)
    if origin is not None:
        xyz = np.array([float(c) for c in origin.get("xyz", "0 0 0").split()])
        rpy = [float(c) for c in origin.get("rpy", "0 0 0").split()]
        rotation = pin.rpy.rpyToMatrix(*rpy)
    geometry = element.find("geometry")
    shape = None if geometry is None or len(geometry) == 0 else geometry[0]
    half = 0.0
    if shape is not None and shape.tag in ("cylinder", "capsule"):
        half = 0.5 * float(shape.get("length", "0"))
        half += float(shape.get("radius", "0")) if shape.tag == "capsule" else 0.0
    elif shape is not None and shape.tag == "box":
        half = 0.5 * float(shape.get("size", "0 0 0").split()[2])
    elif shape is not None and shape.tag == "sphere":
        half = float(shape.get("radius", "0"))
    axis = rotation @ np.array([0.0, 0.0, half])
    return [xyz + axis, xyz - axis]


def suggest_foot(root: ET.Element, model: pin.Model, knee: int) -> str:
    """A mapping entry naming a foot point at the far end of the shank's geometry ("" when the
    shank has no shape): the end of its visual or collision shapes farthest from the knee."""
    joint = next((j for j in root.iter("joint") if j.get("name") == model.names[knee]), None)
    child = None if joint is None else joint.find("child")
    link_name = None if child is None else child.get("link")
    link = next((lk for lk in root.iter("link") if lk.get("name") == link_name), None)
    if link is None:
        return ""
    try:
        ends = [
            e for tag in ("visual", "collision") for s in link.iter(tag) for e in _geometry_ends(s)
        ]
    except (ValueError, IndexError):
        return ""
    if not ends:
        return ""
    far = max(ends, key=lambda e: float(np.linalg.norm(e[[0, 2]])))
    xyz = [round(float(c), 6) + 0.0 for c in far]
    return f'; the far end of its shape would be "foot": {{"link": "{link_name}", "xyz": {xyz}}}'


_JOINT_HINTS = {
    "FreeFlyer": " (a 'floating' joint: remove it, the package adds the planar base x, z, pitch)",
    "Planar": " (a 'planar' joint: remove it, the package adds the planar base x, z, pitch)",
    "Spherical": " (a ball joint)",
}


def _world_axis(model: pin.Model, j: int, axis: np.ndarray) -> np.ndarray:
    """The rotation axis of joint j at q = 0 in the root link frame."""
    rotation = np.eye(3)
    k = j
    while k > 0:
        rotation = model.jointPlacements[k].rotation @ rotation
        k = model.parents[k]
    return rotation @ axis


def _check_joints(model: pin.Model, joints: list[int]) -> dict[int, float]:
    """The +-1 axis sign of each joint; RobotModelError for a joint that is not about +-y."""
    signs: dict[int, float] = {}
    for j in joints:
        jm = model.joints[j]
        axis = joint_axis(jm)
        if axis is None:
            kind = jm.shortname().replace("JointModel", "")
            hint = _JOINT_HINTS.get(kind, "")
            raise RobotModelError(
                f"joint {model.names[j]!r} is {kind}{hint}; a planar biped needs 4 revolute "
                "joints about +-y"
            )
        world_axis = _world_axis(model, j, axis)
        if not np.allclose(np.abs(world_axis), [0.0, 1.0, 0.0], atol=1e-9):
            raise RobotModelError(
                f"joint {model.names[j]!r} rotates about {np.round(world_axis, 3).tolist()} "
                "in the world, not about +-y: the robot is not planar in x-z"
            )
        signs[j] = float(np.sign(world_axis[1]))
    return signs


def _mapped_chains(
    model: pin.Model,
    chains: list[tuple[int, int]],
    mapping: list[dict[str, str]],
    label: str,
) -> list[tuple[int, int, str | None]]:
    """The (hip, knee, foot name) of each leg in the mapping's order."""
    frames = list(model.frames)
    hip_names = ", ".join(model.names[h] for h, _ in chains)
    out: list[tuple[int, int, str | None]] = []
    for k, entry in enumerate(mapping):
        picks = set(range(len(chains)))
        if "hip" in entry:
            picks &= {i for i, (h, _) in enumerate(chains) if model.names[h] == entry["hip"]}
            if not picks:
                raise RobotModelError(
                    f"{label}: leg {k} hip {entry['hip']!r} is not a hip joint of the URDF "
                    f"(hips found: {hip_names})"
                )
        if "knee" in entry:
            knees = {i for i, (_, kn) in enumerate(chains) if model.names[kn] == entry["knee"]}
            if not knees & picks:
                raise RobotModelError(
                    f"{label}: leg {k} knee {entry['knee']!r} is not the knee of "
                    f"{'hip ' + repr(entry['hip']) if 'hip' in entry else 'a leg'} (knees "
                    f"found: {', '.join(model.names[kn] for _, kn in chains)})"
                )
            picks &= knees
        if "foot" in entry and picks == set(range(len(chains))):
            on = {
                i
                for i, (_, kn) in enumerate(chains)
                for f in frames
                if f.name == entry["foot"] and f.parentJoint == kn
            }
            if not on:
                raise RobotModelError(
                    f"{label}: leg {k} foot {entry['foot']!r} is not a link or frame on a shank"
                )
            picks &= on
        hip, knee = chains[min(picks)]
        out.append((hip, knee, entry.get("foot")))
    if out[0][0] == out[1][0]:
        raise RobotModelError(
            f"{label}: both entries name the leg at hip {model.names[out[0][0]]!r}"
        )
    return out


def find_legs(
    model: pin.Model,
    urdf: Path,
    mapping: list[dict[str, str]] | None = None,
    label: str = "mapping",
    suggest: ET.Element | None = None,
) -> tuple[Leg, Leg]:
    """Two chains root -> hip -> knee -> foot, every joint revolute about +-y.

    ``suggest``: the parsed URDF, to suggest a foot point (:func:`suggest_foot`) when a shank
    has no foot frame.
    """
    pitch = model.getJointId("base_pitch")
    joints = list(range(pitch + 1, model.njoints))
    signs = _check_joints(model, joints)
    if len(joints) != 4:
        raise RobotModelError(
            f"{urdf.name} has {len(joints)} moving joints "
            f"({', '.join(model.names[j] for j in joints) or 'none'}); "
            "a planar five-link biped has 4 joints (two hips, two knees)"
        )
    hips = [j for j in joints if model.parents[j] == pitch]
    if len(hips) != 2:
        raise RobotModelError(
            f"{urdf.name}: {len(hips)} joints hang from the root link "
            f"({', '.join(model.names[j] for j in hips) or 'none'}); expected two hips"
        )
    chains = []
    for hip in hips:
        knees = [j for j in joints if model.parents[j] == hip]
        if len(knees) != 1 or any(model.parents[j] == knees[0] for j in joints):
            raise RobotModelError(
                f"leg at hip {model.names[hip]!r} is not a chain hip -> knee -> foot "
                "of two revolute joints"
            )
        chains.append((hip, knees[0]))
    if mapping is None:
        picked: list[tuple[int, int, str | None]] = [(h, k, None) for h, k in chains]
    else:
        picked = _mapped_chains(model, chains, mapping, label)
    legs = []
    for hip, knee, wanted in picked:
        hint = "" if suggest is None or wanted else suggest_foot(suggest, model, knee)
        foot, rule = _find_foot(model, knee, model.names[knee], wanted, label, hint)
        legs.append(
            Leg(
                hip=model.names[hip],
                knee=model.names[knee],
                foot=model.frames[foot].name,
                hip_index=model.joints[hip].idx_q,
                knee_index=model.joints[knee].idx_q,
                foot_frame_id=foot,
                hip_sign=signs[hip],
                knee_sign=signs[knee],
                foot_rule=rule,
            )
        )
    return legs[0], legs[1]
