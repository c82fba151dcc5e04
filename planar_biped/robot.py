"""A planar five-link biped loaded from a URDF into Pinocchio.

Coordinates (DESIGN.md, contract): world x forward, y to the robot's left, z up; motion in
the x-z plane; every rotation is about +y (a positive pitch tilts the trunk forward). The free
(flight) model has ``q = v = [x, z, pitch, joints...]`` where (x, z, pitch) is the pose of the
URDF's root link frame, built as PX, PZ and RY joints followed by the URDF tree (not
``JointModelPlanar``, whose q holds cos/sin). The four joints keep the URDF's order, which is
Pinocchio's depth-first order of the tree.

The legs, their hip and knee joints and their point feet are found from the tree: two chains
root -> hip -> knee -> foot frame, every joint revolute about +-y.
"""

from __future__ import annotations

import hashlib
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from planar_biped.errors import RobotModelError

PLANAR_ROWS = [0, 2]  # x and z rows of a 3D linear quantity
BASE_COORDINATES = ("x", "z", "pitch")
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


def _joint_axis(joint: pin.JointModel) -> np.ndarray | None:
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


def _find_foot(model: pin.Model, knee: int, name: str) -> int:
    """The foot frame of a shank: a leaf frame on the knee's body, named like a foot if several."""
    frames = list(model.frames)
    is_parent = {f.parentFrame for f in frames}
    leaves = [
        i
        for i, f in enumerate(frames)
        if f.parentJoint == knee and i not in is_parent and f.type != pin.FrameType.JOINT
    ]
    named = [i for i in leaves if any(w in frames[i].name.lower() for w in FOOT_WORDS)]
    candidates = named or leaves
    if not candidates:
        raise RobotModelError(
            f"no foot frame below knee {name!r}: add a fixed joint to a massless link at the sole"
        )
    if len(candidates) > 1:
        # several leaf frames: the point farthest from the knee is the sole
        dist = np.array([np.linalg.norm(frames[i].placement.translation) for i in candidates])
        if np.sum(np.isclose(dist, dist.max())) > 1:
            names = ", ".join(frames[i].name for i in candidates)
            raise RobotModelError(
                f"ambiguous foot frames below knee {name!r}: {names}; name one of them *_foot"
            )
        candidates = [candidates[int(np.argmax(dist))]]
    return candidates[0]


def _find_legs(model: pin.Model, urdf: Path) -> tuple[Leg, Leg]:
    """Two chains root -> hip -> knee -> foot, every joint revolute about +-y."""
    pitch = model.getJointId("base_pitch")
    joints = list(range(pitch + 1, model.njoints))
    signs: dict[int, float] = {}
    for j in joints:
        jm = model.joints[j]
        axis = _joint_axis(jm)
        if axis is None:
            kind = jm.shortname().replace("JointModel", "")
            continuous = "Unbounded" in kind or kind in ("RUBX", "RUBY", "RUBZ")
            hint = " (a 'continuous' joint: make it 'revolute' with limits)" if continuous else ""
            raise RobotModelError(
                f"joint {model.names[j]!r} is {kind}{hint}; a planar biped needs 4 revolute "
                "joints about +-y"
            )
        rotation = np.eye(3)
        k = j
        while k > 0:
            rotation = model.jointPlacements[k].rotation @ rotation
            k = model.parents[k]
        world_axis = rotation @ axis
        if not np.allclose(np.abs(world_axis), [0.0, 1.0, 0.0], atol=1e-9):
            raise RobotModelError(
                f"joint {model.names[j]!r} rotates about {np.round(world_axis, 3).tolist()} "
                "in the world, not about +-y: the robot is not planar in x-z"
            )
        signs[j] = float(np.sign(world_axis[1]))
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
    legs = []
    for hip in hips:
        knees = [j for j in joints if model.parents[j] == hip]
        if len(knees) != 1 or any(model.parents[j] == knees[0] for j in joints):
            raise RobotModelError(
                f"leg at hip {model.names[hip]!r} is not a chain hip -> knee -> foot "
                "of two revolute joints"
            )
        knee = knees[0]
        foot = _find_foot(model, knee, model.names[knee])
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
            )
        )
    return legs[0], legs[1]


class Robot:
    """The 7-DOF free model of a planar five-link biped and what the gaits need from it.

    All positions are world (x, z) in [m], velocities in [m/s] or [rad/s]; q and v follow
    :attr:`coordinates`. Methods take q (7,) and v (7,) arrays.
    """

    def __init__(self, urdf: str | os.PathLike, name: str | None = None) -> None:
        self.urdf_path = resolve_urdf(urdf)
        self.urdf_sha256 = hashlib.sha256(self.urdf_path.read_bytes()).hexdigest()
        self.name = name or self.urdf_path.stem
        body = _load_body(self.urdf_path)
        self.model = _free_model(body)
        self.data = self.model.createData()
        try:
            self.legs = _find_legs(self.model, self.urdf_path)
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
        lines.append(f"  trunk (root link) {masses['trunk']:.3f} kg")
        for k, (leg, (thigh, shank)) in enumerate(
            zip(self.legs, self.segment_lengths(), strict=True)
        ):
            lines.append(
                f"  leg {k}: hip {leg.hip!r} (axis {'+' if leg.hip_sign > 0 else '-'}y), "
                f"knee {leg.knee!r} (axis {'+' if leg.knee_sign > 0 else '-'}y), "
                f"foot {leg.foot!r}; thigh {thigh:.4f} m {masses[leg.hip]:.3f} kg, "
                f"shank {shank:.4f} m {masses[leg.knee]:.3f} kg"
            )
        lines.append(f"  coordinates {', '.join(self.coordinates)}")
        return "\n".join(lines)


def load_robot(urdf: str | os.PathLike = "human_five_link") -> Robot:
    """Load a URDF (path or shipped name) as a planar five-link biped."""
    return Robot(urdf)
