"""A planar five-link biped loaded from a URDF into Pinocchio.

Coordinates (DESIGN.md, contract): world x forward, y to the robot's left, z up; motion in
the x-z plane; every rotation is about +y (a positive pitch tilts the trunk forward). The free
(flight) model has ``q = v = [x, z, pitch, joints...]`` where (x, z, pitch) is the pose of the
URDF's root link frame, built as PX, PZ and RY joints followed by the URDF tree (not
``JointModelPlanar``, whose q holds cos/sin). The four joints keep the URDF's order, which is
Pinocchio's depth-first order of the tree.

The legs, their hip and knee joints and their point feet are found from the tree: two chains
root -> hip -> knee -> foot frame, every joint revolute about +-y (either sign, per joint), in
any naming. The root link frame may sit anywhere on the trunk; fixed joints (a massless
``base_link`` above the trunk, sensor or marker links anywhere) are merged by Pinocchio. The
foot of a leg is a frame (a massless link on a fixed joint) on the shank, found by the rules of
:func:`_find_foot`. Where the tree is ambiguous, a small JSON mapping names the parts::

    {"legs": [{"hip": "L_HipPitch", "knee": "L_Knee", "foot": "L_sole"},
              {"hip": "R_HipPitch", "knee": "R_Knee", "foot": "R_sole"}]}

(every key optional; the list order is the legs' order, leg 0 first). It is read from
``Robot(urdf, mapping=...)``, else from a mapping registered for that URDF with
:func:`register_mapping` (the command line's ``--map FILE``), else from ``<urdf stem>.map.json``
beside the URDF.
"""

from __future__ import annotations

import hashlib
import json
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from planar_biped.errors import RobotModelError

PLANAR_ROWS = [0, 2]  # x and z rows of a 3D linear quantity
BASE_COORDINATES = ("x", "z", "pitch")
FOOT_WORDS = ("foot", "sole", "toe", "ankle", "contact")
MAPPING_SUFFIX = ".map.json"  # <urdf stem>.map.json beside the URDF
MAPPING_KEYS = ("hip", "knee", "foot")
MAPPINGS_ENV = "PLANAR_BIPED_ROBOT_MAPS"  # JSON {urdf path: mapping file}, inherited by workers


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


def shipped_urdf_dir() -> Path:
    """The folder of the URDFs shipped with the package (wheel) or the source checkout."""
    packaged = resources.files("planar_biped").joinpath("_models").joinpath("urdf")
    if packaged.is_dir():
        return Path(str(packaged))
    return Path(__file__).resolve().parent.parent / "models" / "urdf"


def shipped_robots() -> list[str]:
    """Names of the shipped URDFs (file stems), e.g. ``human_five_link``."""
    return sorted(p.stem for p in shipped_urdf_dir().glob("*.urdf"))


def resolve_urdf(name_or_path: str | os.PathLike) -> Path:
    """A URDF path from a path or a shipped robot's name (``human_five_link``, ``human``)."""
    path = Path(name_or_path)
    if path.suffix.lower() == ".urdf" or path.exists() or os.sep in str(name_or_path):
        if not path.is_file():
            raise RobotModelError(
                f"URDF file not found: {path} (give a path or one of {', '.join(shipped_robots())})"
            )
        return path
    names = shipped_robots()
    matches = [n for n in names if n == str(name_or_path)] or [
        n for n in names if n.startswith(str(name_or_path))
    ]
    if len(matches) != 1:
        raise RobotModelError(
            f"unknown robot {str(name_or_path)!r}: give a URDF path or one of {', '.join(names)}"
        )
    return shipped_urdf_dir() / f"{matches[0]}.urdf"


def joint_axis(joint: pin.JointModel) -> np.ndarray | None:
    """The rotation axis (joint frame) of a 1-DOF revolute joint, else None."""
    kind = joint.shortname()
    if kind in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return np.eye(3)["XYZ".index(kind[-1])]
    if kind == "JointModelRevoluteUnaligned":
        return np.asarray(joint.extract().axis, dtype=float)
    return None


def _load_body(urdf: Path) -> pin.Model:
    """The URDF under a pitch (RY) root joint, with errors turned into one line."""
    try:
        text = urdf.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotModelError(f"cannot read URDF {urdf}: {exc}") from None
    try:  # parse in Python first: urdfdom prints its own errors to the C stderr
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise RobotModelError(f"{urdf} is not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise RobotModelError(f"{urdf} is not a URDF: its root element is <{root.tag}>")
    try:
        return pin.buildModelFromXML(text, pin.JointModelRY(), "base_pitch")
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError with long texts
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotModelError(f"{urdf} could not be parsed as a URDF: {first}") from None


def _free_model(body: pin.Model) -> pin.Model:
    """PX and PZ joints in front of the pitch-rooted URDF model: the 7-DOF flight model."""
    base = pin.Model()
    jx = base.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "base_x")
    jz = base.addJoint(jx, pin.JointModelPZ(), pin.SE3.Identity(), "base_z")
    frame = base.addFrame(
        pin.Frame("base_z_frame", jz, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME)
    )
    return pin.appendModel(base, body, frame, pin.SE3.Identity())


# ---- the name mapping ------------------------------------------------------------------


def mapping_path_for(urdf: str | os.PathLike) -> Path:
    """The default mapping file of a URDF: ``<urdf stem>.map.json`` beside it."""
    path = Path(urdf)
    return path.with_name(path.stem + MAPPING_SUFFIX)


def _registered_mappings() -> dict[str, str]:
    """The mappings registered by :func:`register_mapping` ({URDF path: mapping file})."""
    text = os.environ.get(MAPPINGS_ENV, "")
    try:
        table = json.loads(text) if text else {}
    except ValueError:
        return {}
    return {str(k): str(v) for k, v in table.items()} if isinstance(table, dict) else {}


def register_mapping(urdf: str | os.PathLike, mapping: str | os.PathLike) -> Path:
    """Use the mapping file ``mapping`` for every later ``Robot(urdf)`` without one.

    The registration lives in the environment variable ``PLANAR_BIPED_ROBOT_MAPS`` so that
    worker processes (a parallel sweep) inherit it. The mapping is validated now.

    Returns:
        The resolved URDF path the mapping applies to.

    Raises:
        RobotModelError: If the URDF or the mapping file is missing or malformed.
    """
    path = resolve_urdf(urdf).resolve()
    file = Path(mapping)
    read_mapping(file)
    table = _registered_mappings()
    table[str(path)] = str(file.resolve())
    os.environ[MAPPINGS_ENV] = json.dumps(table)
    return path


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
            doc = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise RobotModelError(f"{label} not found") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise RobotModelError(f"cannot read {label}: {exc}") from None
        except ValueError as exc:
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
        if not all(isinstance(v, str) and v for v in entry.values()):
            raise RobotModelError(f"{label}: leg {k}: names must be non-empty strings")
        out.append(dict(entry))
    return out, label


# ---- legs and feet from the tree -------------------------------------------------------


def _distance_from_joint(model: pin.Model, frame: int) -> float:
    """Distance [m] of a frame from the origin of the joint it moves with."""
    return float(np.linalg.norm(model.frames[frame].placement.translation))


def _find_foot(
    model: pin.Model, knee: int, name: str, wanted: str | None = None, label: str = "mapping"
) -> tuple[int, str]:
    """The foot frame of a shank and the rule that found it.

    Rules, in order: (1) the frame the mapping names (a link or frame moving with the knee);
    (2) the only leaf frame on the shank (a frame moving with the knee that no other frame
    hangs from, not at the knee itself: a massless link on a fixed joint at the sole); (3) of
    several leaves, the only one named like a foot (foot, sole, toe, ankle, contact);
    (4) of several (named) leaves, the one farthest from the knee. Equally far: ambiguous.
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
            "sole (or name the foot in a mapping)"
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
            continuous = "Unbounded" in kind or kind in ("RUBX", "RUBY", "RUBZ")
            hint = " (a 'continuous' joint: make it 'revolute' with limits)" if continuous else ""
            hint = hint or _JOINT_HINTS.get(kind, "")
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


def _find_legs(
    model: pin.Model,
    urdf: Path,
    mapping: list[dict[str, str]] | None = None,
    label: str = "mapping",
) -> tuple[Leg, Leg]:
    """Two chains root -> hip -> knee -> foot, every joint revolute about +-y."""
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
        foot, rule = _find_foot(model, knee, model.names[knee], wanted, label)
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


class Robot:
    """The 7-DOF free model of a planar five-link biped and what the gaits need from it.

    All positions are world (x, z) in [m], velocities in [m/s] or [rad/s]; q and v follow
    :attr:`coordinates`. Methods take q (7,) and v (7,) arrays.

    ``mapping`` (a JSON file or a dict, see the module docstring) names the legs' joints and
    feet where the tree is ambiguous; without it a mapping registered for the URDF
    (:func:`register_mapping`) or ``<urdf stem>.map.json`` beside the URDF is used if present.
    :attr:`mapping_source` says which one was used (None: none).
    """

    def __init__(
        self,
        urdf: str | os.PathLike,
        name: str | None = None,
        *,
        mapping: str | os.PathLike | dict | None = None,
    ) -> None:
        self.urdf_path = resolve_urdf(urdf)
        self.urdf_sha256 = hashlib.sha256(self.urdf_path.read_bytes()).hexdigest()
        self.name = name or self.urdf_path.stem
        body = _load_body(self.urdf_path)
        self.model = _free_model(body)
        self.data = self.model.createData()
        self.mapping_source: str | None = None  # where the name mapping came from, if any
        if mapping is None:
            registered = _registered_mappings().get(str(self.urdf_path.resolve()))
            beside = mapping_path_for(self.urdf_path)
            mapping = registered or (beside if beside.is_file() else None)
        try:
            legs_map, label = (None, "") if mapping is None else read_mapping(mapping)
            if mapping is not None:
                self.mapping_source = label.removeprefix("mapping ")
            self.legs = _find_legs(self.model, self.urdf_path, legs_map, label)
        except RobotModelError as exc:
            message = str(exc)
            if self.urdf_path.name not in message:
                message = f"{self.urdf_path.name}: {message}"
            raise RobotModelError(message) from None
        self.mass = float(pin.computeTotalMass(self.model))
        if not np.isfinite(self.mass) or self.mass <= 0.0:
            raise RobotModelError(f"{self.urdf_path.name} has no mass: give its links <inertial>")
        names = [self.model.names[self.model.getJointId("base_pitch") + 1 + k] for k in range(4)]
        self.joint_names: tuple[str, ...] = tuple(names)
        self.coordinates: tuple[str, ...] = BASE_COORDINATES + self.joint_names
        self.gravity_acceleration = float(-self.model.gravity.linear[2])
        self._swap = self._swap_matrix()
        self._check_segments()

    # ---- structure -------------------------------------------------------------------
    def _swap_matrix(self) -> np.ndarray:
        """Leg relabelling of q or v: hips and knees exchanged, base unchanged (7x7)."""
        P = np.zeros((7, 7))
        for k in range(3):
            P[k, k] = 1.0
        a, b = self.legs
        for ia, sa, ib, sb in (
            (a.hip_index, a.hip_sign, b.hip_index, b.hip_sign),
            (a.knee_index, a.knee_sign, b.knee_index, b.knee_sign),
        ):
            P[ia, ib] = sa * sb
            P[ib, ia] = sa * sb
        return P

    @property
    def swap_matrix(self) -> np.ndarray:
        """The 7x7 leg-swap (relabelling) matrix; an involution."""
        return self._swap.copy()

    def swap_legs(self, x: np.ndarray) -> np.ndarray:
        """Relabel q or v so that leg 0 and leg 1 exchange roles (the base is unchanged)."""
        return self._swap @ np.asarray(x, dtype=float)

    def _check_segments(self) -> None:
        for leg, (thigh, shank) in zip(self.legs, self.segment_lengths(), strict=True):
            if thigh <= 1e-6 or shank <= 1e-6:
                raise RobotModelError(
                    f"leg {leg.hip}/{leg.knee}: zero-length thigh or shank "
                    f"({thigh:.3g} m, {shank:.3g} m)"
                )

    def segment_lengths(self, q: np.ndarray | None = None) -> list[tuple[float, float]]:
        """Per leg (hip -> knee, knee -> foot) distances in the x-z plane [m]."""
        q = np.zeros(7) if q is None else q
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        out = []
        for leg in self.legs:
            hip = self.data.oMi[self.model.getJointId(leg.hip)].translation[PLANAR_ROWS]
            knee = self.data.oMi[self.model.getJointId(leg.knee)].translation[PLANAR_ROWS]
            foot = self.data.oMf[leg.foot_frame_id].translation[PLANAR_ROWS]
            out.append((float(np.linalg.norm(knee - hip)), float(np.linalg.norm(foot - knee))))
        return out

    def body_masses(self) -> dict[str, float]:
        """Mass [kg] carried by each moving joint's body (the root as ``trunk``)."""
        out = {}
        for j in range(self.model.getJointId("base_pitch"), self.model.njoints):
            key = "trunk" if self.model.names[j] == "base_pitch" else self.model.names[j]
            out[key] = float(self.model.inertias[j].mass)
        return out

    # ---- dynamics (Pinocchio is the reference) ---------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) (7x7) [kg, kg m, kg m^2]."""
        return pin.crba(self.model, self.data, np.asarray(q, dtype=float)).copy()

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """h(q, v) = C(q, v) v + g(q) (7,) [N, N m]."""
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity g(q) = dV/dq (7,) [N, N m]."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics M a + h (7,) [N, N m]."""
        return pin.rnea(self.model, self.data, q, v, a).copy()

    def foot_position(self, q: np.ndarray, leg: int) -> np.ndarray:
        """World (x, z) of a leg's foot point [m]."""
        pin.forwardKinematics(self.model, self.data, q)
        fid = self.legs[leg].foot_frame_id
        return pin.updateFramePlacement(self.model, self.data, fid).translation[PLANAR_ROWS].copy()

    def foot_jacobian(self, q: np.ndarray, leg: int) -> np.ndarray:
        """d(foot x, z)/dq (2x7), world-aligned."""
        fid = self.legs[leg].foot_frame_id
        J = pin.computeFrameJacobian(self.model, self.data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        return J[PLANAR_ROWS].copy()

    def foot_velocity(self, q: np.ndarray, v: np.ndarray, leg: int) -> np.ndarray:
        """World (x, z) velocity of a foot [m/s]."""
        return self.foot_jacobian(q, leg) @ v

    def foot_drift(self, q: np.ndarray, v: np.ndarray, leg: int) -> np.ndarray:
        """J-dot v of a foot (2,) [m/s^2]: its acceleration when a = 0."""
        pin.forwardKinematics(self.model, self.data, q, v, np.zeros(7))
        fid = self.legs[leg].foot_frame_id
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)
        return acc.linear[PLANAR_ROWS].copy()

    def com(self, q: np.ndarray) -> np.ndarray:
        """World (x, z) of the centre of mass [m]."""
        return pin.centerOfMass(self.model, self.data, q)[PLANAR_ROWS].copy()

    def com_velocity(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """World (x, z) velocity of the centre of mass [m/s]."""
        pin.centerOfMass(self.model, self.data, q, v)
        return self.data.vcom[0][PLANAR_ROWS].copy()

    def angular_momentum(self, q: np.ndarray, v: np.ndarray, point: np.ndarray) -> float:
        """y angular momentum about a world point (x, z) [kg m^2/s]: sum of (z p_x - x p_z)."""
        pin.computeCentroidalMomentum(self.model, self.data, q, v)
        h_g = self.data.hg
        com = self.data.com[0][PLANAR_ROWS]
        r = com - np.asarray(point, dtype=float)
        p = h_g.linear[PLANAR_ROWS]
        return float(h_g.angular[1] + r[1] * p[0] - r[0] * p[1])

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic energy 1/2 v^T M v [J]."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy m g z_com [J] (zero at z = 0)."""
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    def summary(self) -> str:
        """A few lines for ``check-robot``: mass, segments, legs and feet."""
        lines = [f"robot {self.name}: {self.urdf_path}", f"  total mass {self.mass:.3f} kg"]
        masses = self.body_masses()
        pitch = self.model.getJointId("base_pitch")
        root = next(
            f.name
            for f in self.model.frames
            if f.parentJoint == pitch and f.type == pin.FrameType.BODY
        )
        lines.append(f"  trunk (root link {root!r}) {masses['trunk']:.3f} kg")
        if self.mapping_source is not None:
            lines.append(f"  names from {self.mapping_source}")
        for k, (leg, (thigh, shank)) in enumerate(
            zip(self.legs, self.segment_lengths(), strict=True)
        ):
            lines.append(
                f"  leg {k}: hip {leg.hip!r} (axis {'+' if leg.hip_sign > 0 else '-'}y), "
                f"knee {leg.knee!r} (axis {'+' if leg.knee_sign > 0 else '-'}y), "
                f"foot {leg.foot!r} ({leg.foot_rule}); thigh {thigh:.4f} m "
                f"{masses[leg.hip]:.3f} kg, shank {shank:.4f} m {masses[leg.knee]:.3f} kg"
            )
        lines.append(f"  coordinates {', '.join(self.coordinates)}")
        return "\n".join(lines)


def load_robot(
    urdf: str | os.PathLike = "human_five_link",
    *,
    mapping: str | os.PathLike | dict | None = None,
) -> Robot:
    """Load a URDF (path or shipped name) as a planar five-link biped (``mapping``: see Robot)."""
    return Robot(urdf, mapping=mapping)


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
