"""A planar five-link biped loaded from a URDF into Pinocchio: its dynamics and kinematics.

Coordinates (the package's contract, ``docs/architecture.md``): world x forward, y to the
robot's left, z up; motion in the x-z plane; every rotation is about +y (a positive pitch tilts
the trunk forward). ``q = v = [x, z, pitch, joints...]`` (:mod:`planar_biped.model.topology`),
the four joints in the URDF's order (Pinocchio's depth-first order of the tree). Pinocchio is
the reference for every quantity here; the CasADi mirror of :mod:`planar_biped.model.symbolic`
is tested against it.

:class:`RobotSpec` is the hashable description of a robot (URDF and name mapping) that the
optimizer, its caches and the sweep workers pass around; :meth:`RobotSpec.load` builds the
:class:`Robot` (once per process and spec).
"""

from __future__ import annotations

import hashlib
import json
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from planar_biped.errors import RobotModelError
from planar_biped.files import read_input, read_input_text
from planar_biped.model.mapping import mapping_path_for, parse_point_foot, read_mapping
from planar_biped.model.shipped import resolve_urdf
from planar_biped.model.topology import add_point_foot, find_legs, free_model, load_body
from planar_biped.model.urdf_checks import JointLimits, joint_limits

PLANAR_ROWS = [0, 2]  # x and z rows of a 3D linear quantity
BASE_COORDINATES = ("x", "z", "pitch")


class Robot:
    """The 7-DOF free model of a planar five-link biped and what the gaits need from it.

    All positions are world (x, z) in [m], velocities in [m/s] or [rad/s]; q and v follow
    :attr:`coordinates`. Methods take q (7,) and v (7,) arrays.

    ``mapping`` (a JSON file or a dict, :mod:`planar_biped.model.mapping`) names the legs'
    joints and feet where the tree is ambiguous; without it ``<urdf stem>.map.json`` beside the
    URDF is used if present.
    :attr:`mapping_source` says which one was used (None: none).

    :attr:`standing` (7,) is the standing configuration found from the geometry
    (:meth:`_standing_pose`). The URDF's joint limits are constraints of every gait:
    :attr:`position_limits` (4 x 2, [rad], the joints in q order, +-inf where there is none)
    and :attr:`effort_limits` (4, [N m], inf where there is none).
    """

    def __init__(
        self,
        urdf: str | os.PathLike,
        name: str | None = None,
        *,
        mapping: str | os.PathLike | dict | None = None,
    ) -> None:
        self.urdf_path = resolve_urdf(urdf)
        text = read_input_text(self.urdf_path, "URDF", error=RobotModelError)
        data = text.encode("utf-8")  # the file's bytes (UTF-8 round-trips exactly)
        self.urdf_text = text  # [the URDF itself, as it travels in gait files]
        self.urdf_sha256 = hashlib.sha256(data).hexdigest()
        self.name = name or self.urdf_path.stem
        self.model = free_model(load_body(text, self.urdf_path.name))
        root = ET.fromstring(text)
        self.data = self.model.createData()
        self.mapping_source: str | None = None  # where the name mapping came from, if any
        if mapping is None:
            beside = mapping_path_for(self.urdf_path)
            mapping = beside if beside.is_file() else None
        try:
            legs_map, label = (None, "") if mapping is None else read_mapping(mapping)
            if mapping is not None:
                self.mapping_source = label.removeprefix("mapping ")
            for entry in legs_map or []:
                point = parse_point_foot(entry.get("foot", ""))
                if point is not None and not self.model.existFrame(entry["foot"]):
                    add_point_foot(self.model, entry["foot"], *point, label)
            self.data = self.model.createData()
            self.legs = find_legs(self.model, self.urdf_path, legs_map, label, suggest=root)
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
        self._check_bodies()
        limits = joint_limits(root, self.urdf_path.name)
        self.joint_limits: tuple[JointLimits, ...] = tuple(limits[n] for n in names)
        self.position_limits = np.array([[lim.lower, lim.upper] for lim in self.joint_limits])
        self.effort_limits = np.array([lim.effort for lim in self.joint_limits])
        self.coordinates: tuple[str, ...] = BASE_COORDINATES + self.joint_names
        self.gravity_acceleration = float(-self.model.gravity.linear[2])
        self._swap = self._swap_matrix()
        self._check_segments()
        self.standing = self._standing_pose()
        self.foot_notes = self._foot_shapes(root)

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

    def _standing_pose(self) -> np.ndarray:
        """q (7,) of standing, from the geometry: the trunk upright (its centre of mass above
        the hips' midpoint), thighs and shanks straight down, base at the origin.

        Whatever the URDF's zero pose (legs pointing up or sideways, the torso along any
        axis), the gaits' initial guesses, design bounds and the phase variable's range are
        taken relative to this pose. Each link's direction at q = 0 is rounded to the nearest
        axis (a multiple of pi/2): a leaning torso or an ankle offset is the design, not a
        rotated frame; for a URDF standing at q = 0 the pose is q = 0.
        """
        pin.forwardKinematics(self.model, self.data, np.zeros(7))
        pin.updateFramePlacements(self.model, self.data)
        pitch_joint = self.model.getJointId("base_pitch")

        def axis_angle(d: np.ndarray, up: bool = False) -> float:
            """Rotation about +y [rad] from straight down (up) to d, to the nearest axis."""
            angle = np.arctan2(d[0], d[1]) if up else np.arctan2(-d[0], -d[1])
            return float(np.pi / 2 * np.round(angle / (np.pi / 2)))

        stand = np.zeros(7)
        joints = {
            leg.hip: [
                self.data.oMi[self.model.getJointId(leg.hip)].translation[PLANAR_ROWS],
                self.data.oMi[self.model.getJointId(leg.knee)].translation[PLANAR_ROWS],
                self.data.oMf[leg.foot_frame_id].translation[PLANAR_ROWS],
            ]
            for leg in self.legs
        }
        middle = np.mean([points[0] for points in joints.values()], axis=0)
        trunk = self.model.inertias[pitch_joint].lever[PLANAR_ROWS] - middle
        if np.linalg.norm(trunk) > 1e-9:  # pitch rotates every link about +y
            stand[2] = -axis_angle(trunk, up=True)
        for leg in self.legs:
            hip, knee, foot = joints[leg.hip]
            thigh, shank = axis_angle(knee - hip), axis_angle(foot - knee)
            stand[leg.hip_index] = -leg.hip_sign * (thigh + stand[2])
            stand[leg.knee_index] = leg.knee_sign * float(np.angle(np.exp(1j * (thigh - shank))))
        return stand + 0.0  # no negative zeros

    def _foot_shapes(self, root: ET.Element) -> list[str]:
        """Notes for check-robot on collision spheres at the feet: contact is at the frame."""
        notes = []
        for leg in self.legs:
            link = next((lk for lk in root.iter("link") if lk.get("name") == leg.foot), None)
            spheres = [] if link is None else link.findall("collision/geometry/sphere")
            for sphere in spheres:
                notes.append(
                    f"foot {leg.foot!r} carries a collision sphere (radius "
                    f"{float(sphere.get('radius', '0')):g} m): contact is at the foot frame, "
                    "not at the sphere's bottom; put the frame at the sole for contact there"
                )
        return notes

    def _check_bodies(self) -> None:
        """RobotModelError for a moving body (trunk, thigh, shank) without mass or whose
        joint-space inertia is not positive definite (some motion would cost no energy)."""
        for key, mass in self.body_masses().items():
            if not mass > 0.0:
                what = "the trunk (root link)" if key == "trunk" else f"the body of joint {key!r}"
                raise RobotModelError(
                    f"{self.urdf_path.name}: {what} has mass {mass:g} kg; every moving link "
                    "needs a positive mass in its <inertial>"
                )
        q = np.zeros(7)
        moments = np.linalg.eigvalsh(self.mass_matrix(q))
        if moments.min() <= 1e-12 * max(moments.max(), 1.0):
            raise RobotModelError(
                f"{self.urdf_path.name}: the mass matrix at q = 0 is not positive definite "
                f"(eigenvalues down to {moments.min():.3g}): give every moving link inertia"
            )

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
        if np.any(self.standing != 0.0):
            pose = ", ".join(
                f"{name} {value:+.4g}"
                for name, value in zip(self.coordinates[2:], self.standing[2:], strict=True)
            )
            lines.append(f"  q = 0 is not standing; standing (from the geometry) at {pose} rad")
        lines += [f"  note: {note}" for note in self.foot_notes]
        lines.append("  joint limits (constraints of every gait):")
        for name, lim in zip(self.joint_names, self.joint_limits, strict=True):
            if lim.has_position_limits:
                position = f"position [{lim.lower:g}, {lim.upper:g}] rad"
            else:
                why = "continuous joint" if lim.kind == "continuous" else "none given"
                position = f"position unlimited ({why})"
            effort = f"effort {lim.effort:g} N m" if np.isfinite(lim.effort) else "effort unlimited"
            lines.append(f"    {name}: {position}, {effort}")
        return "\n".join(lines)


def load_robot(
    urdf: str | os.PathLike = "human_five_link",
    *,
    mapping: str | os.PathLike | dict | None = None,
) -> Robot:
    """Load a URDF (path or shipped name) as a planar five-link biped (``mapping``: see Robot)."""
    return Robot(urdf, mapping=mapping)


@dataclass(frozen=True)
class RobotSpec:
    """A robot as the optimizer sees it: the URDF as given and its name mapping (hashable).

    ``urdf`` is a path or a shipped name; ``mapping`` the canonical JSON text of a mapping
    (:mod:`planar_biped.model.mapping`) or None for the URDF's own (``<stem>.map.json``
    beside it, or the tree alone). Picklable, so sweep workers rebuild the same robot.
    """

    urdf: str
    mapping: str | None = None

    @classmethod
    def of(
        cls, urdf: str | os.PathLike | RobotSpec, mapping: str | os.PathLike | dict | None = None
    ) -> RobotSpec:
        """A spec from a URDF (path or name) and a mapping file or dict (validated now)."""
        if isinstance(urdf, RobotSpec):
            return urdf if mapping is None else cls.of(urdf.urdf, mapping)
        if mapping is None:
            return cls(str(urdf))
        legs, _ = read_mapping(mapping)
        return cls(str(urdf), json.dumps({"legs": legs}, sort_keys=True))

    def load(self) -> Robot:
        """The robot (cached per process and URDF content)."""
        path = resolve_urdf(self.urdf)
        digest = hashlib.sha256(read_input(path, "URDF", error=RobotModelError)).hexdigest()
        return _load(self, digest)


@lru_cache(maxsize=16)
def _load(spec: RobotSpec, _sha256: str) -> Robot:
    mapping = None if spec.mapping is None else json.loads(spec.mapping)
    return Robot(spec.urdf, mapping=mapping)
