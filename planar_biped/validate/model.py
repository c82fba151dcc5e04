"""The biped in MuJoCo, built from the gait file's URDF text with ``mujoco.MjSpec``.

Nothing is written by hand: the URDF is read by MuJoCo's own parser (fixed links kept, so that
the feet exist as bodies), and attached to a planar root, a body with slide-x, slide-z and
hinge-y joints (the package's PX, PZ, RY; world x forward, z up, rotations about +y). Added
to it: a motor at each URDF joint (gear 1, no torque limit: |u| is reported against the
URDF's effort limits instead), a contact sphere of radius ``r`` [m] at each foot point, and a
floor plane lowered by ``r``, so that a foot touches the floor when its point is at z = 0.
Only the feet collide, with the floor; the URDF's own geometry is discarded.

Every quantity here is in the package's coordinates ``q = [x, z, pitch, joints...]`` (the
joint order of the gait file), whatever order MuJoCo gives its degrees of freedom.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planar_biped.model.robot import Robot
from planar_biped.validate.engine import require_mujoco

PREFIX = "urdf_"  # names of the attached URDF's bodies and joints in the MuJoCo model
ROOT_JOINTS = ("PX", "PZ", "RY")


@dataclass(frozen=True)
class ContactSettings:
    """MuJoCo's contact and integration settings, all explicit (DESIGN.md: report their
    convergence). ``timestep`` [s]; ``solref`` the contact's time constant [s] with damping
    ratio ``damping`` (MuJoCo's default 0.02 s gives another gait); ``solimp`` MuJoCo's
    impedance (d0, d_width, width [m], midpoint, power); ``radius`` of the foot spheres [m];
    ``mu`` the Coulomb friction coefficient (None: the gait's); elliptic cone, condim 3."""

    timestep: float = 2e-4
    solref: float = 5e-4
    damping: float = 1.0
    solimp: tuple[float, ...] = (0.9, 0.95, 0.001, 0.5, 2.0)
    radius: float = 1e-3
    mu: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "timestep": self.timestep,
            "solref": [self.solref, self.damping],
            "solimp": list(self.solimp),
            "radius": self.radius,
            "mu": self.mu,
            "cone": "elliptic",
            "condim": 3,
        }


def _with_mujoco_compiler(urdf_text: str) -> str:
    """The URDF with ``<mujoco><compiler fusestatic="false"/></mujoco>`` inside ``<robot>``
    (keep the fixed links, the feet among them; drop the visual geometry)."""
    start = urdf_text.find("<robot")
    if start < 0:
        from planar_biped.errors import RobotModelError

        raise RobotModelError("the gait's urdf_text has no <robot> element")
    end = urdf_text.index(">", start) + 1
    tag = '<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>'
    return urdf_text[:end] + tag + urdf_text[end:]


def _foot_points(robot: Robot) -> list[tuple[str, np.ndarray]]:
    """(knee joint name, foot point in the knee joint's frame [m]) for each leg."""
    out = []
    for leg in robot.legs:
        frame = robot.model.frames[leg.foot_frame_id]
        out.append((robot.model.names[frame.parentJoint], frame.placement.translation.copy()))
    return out


def _scale_bodies(spec: Any, scales: dict[str, float]) -> None:
    """Multiply the mass and rotational inertia of the named URDF links by their factors."""
    bodies = {b.name: b for b in spec.bodies}
    for link, factor in scales.items():
        body = bodies.get(PREFIX + link)
        if body is None:
            from planar_biped.errors import BadInput

            raise BadInput(f"mass error: the URDF has no link {link!r}")
        body.mass = body.mass * factor
        body.inertia = np.asarray(body.inertia) * factor
        body.fullinertia = np.asarray(body.fullinertia) * factor


def build_spec(
    urdf_text: str, robot: Robot, contact: ContactSettings, mass_scale: dict[str, float]
) -> Any:
    """The MjSpec: planar root + the URDF (attached) + motors, foot spheres and floor."""
    mujoco = require_mujoco()
    child = mujoco.MjSpec.from_string(_with_mujoco_compiler(urdf_text))
    for geom in child.geoms:  # collision geometry of the URDF, if any: it does not collide
        geom.contype = geom.conaffinity = 0
    spec = mujoco.MjSpec()
    spec.modelname = f"{robot.name}_planar"
    spec.option.timestep = contact.timestep
    spec.option.gravity = [0.0, 0.0, -robot.gravity_acceleration]
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    base = spec.worldbody.add_body(name="planar_root")
    slide, hinge = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE
    for name, kind, axis in zip(
        ROOT_JOINTS, (slide, slide, hinge), ([1, 0, 0], [0, 0, 1], [0, 1, 0]), strict=True
    ):
        base.add_joint(name=name, type=kind, axis=axis)
    base.add_site(name="attach").attach_body(child.worldbody.first_body(), PREFIX, "")
    _scale_bodies(spec, mass_scale)
    mu = contact.mu
    surface = {
        "condim": 3,
        "friction": [mu, 0.0, 0.0],
        "solref": [contact.solref, contact.damping],
        "solimp": list(contact.solimp),
    }
    bodies = {b.name: b for b in spec.bodies}
    joints_body = {j.name: j.parent for j in spec.joints}
    for k, (knee, point) in enumerate(_foot_points(robot)):
        body = joints_body.get(PREFIX + knee) or bodies[PREFIX + knee]
        body.add_site(name=f"foot{k}", pos=point)
        body.add_geom(
            name=f"foot{k}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[contact.radius, 0, 0],
            pos=point,
            mass=0.0,
            density=0.0,
            contype=1,
            conaffinity=0,
            **surface,
        )
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0, 0, 1],
        pos=[0, 0, -contact.radius],
        contype=0,
        conaffinity=1,
        **surface,
    )
    for joint in robot.joint_names:
        spec.add_actuator(name=joint, target=PREFIX + joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    for joint in spec.joints:
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE  # Pinocchio has no joint limits
    return spec


@dataclass
class MujocoBiped:
    """A compiled MuJoCo model of the biped and one MjData, in the package's coordinates.

    ``index[k]`` is MuJoCo's dof (= qpos, all joints 1-DOF) of package coordinate k;
    ``actuator[j]`` MuJoCo's actuator of joint j (``coordinates[3 + j]``).
    """

    model: Any
    data: Any
    robot: Robot
    contact: ContactSettings
    index: np.ndarray
    actuator: np.ndarray
    foot_site: np.ndarray
    foot_geom: np.ndarray
    foot_body: np.ndarray
    mass_scale: dict[str, float] = field(default_factory=dict)

    # ---- state -------------------------------------------------------------------------
    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Put q (7,) [m, rad] and v (7,) [m/s, rad/s] into the MjData (no forward pass)."""
        self.data.qpos[self.index] = q
        self.data.qvel[self.index] = v

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of the MjData in package coordinates."""
        return self.data.qpos[self.index].copy(), self.data.qvel[self.index].copy()

    def set_torques(self, u: np.ndarray) -> None:
        """Joint torques u (4,) [N m] into the motors."""
        self.data.ctrl[self.actuator] = u

    # ---- dynamics at the MjData's state (after :meth:`update`) ---------------------------
    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Kinematics, composite inertia and bias forces at (q, v), no contact or solver."""
        mujoco = require_mujoco()
        self.set_state(q, v)
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_crb(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_rne(m, d, 0, d.qfrc_bias)

    def kinematics(self, q: np.ndarray) -> None:
        """Positions only (feet, sites) at q; cheaper than :meth:`update`."""
        mujoco = require_mujoco()
        self.data.qpos[self.index] = q
        mujoco.mj_kinematics(self.model, self.data)

    def mass_matrix(self) -> np.ndarray:
        """M (7x7) [kg, kg m, kg m^2] at the updated state."""
        mujoco = require_mujoco()
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, full)
        return full[np.ix_(self.index, self.index)]

    def bias(self) -> np.ndarray:
        """C(q, v) v + g(q) (7,) [N, N m] at the updated state."""
        return self.data.qfrc_bias[self.index].copy()

    def foot_position(self, leg: int) -> np.ndarray:
        """World (x, z) of a foot point [m] (kinematics must be current)."""
        return self.data.site_xpos[self.foot_site[leg]][[0, 2]].copy()

    def foot_jacobian(self, leg: int) -> np.ndarray:
        """d(foot x, z)/dq (2x7), world frame, at the updated state."""
        mujoco = require_mujoco()
        jac = np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, self.data, jac, None, self.foot_site[leg])
        return jac[[0, 2]][:, self.index]

    def foot_drift(self, leg: int) -> np.ndarray:
        """J-dot v (2,) [m/s^2] of a foot point, at the updated state."""
        mujoco = require_mujoco()
        jac = np.zeros((3, self.model.nv))
        point = self.data.site_xpos[self.foot_site[leg]]
        mujoco.mj_jacDot(self.model, self.data, jac, None, point, self.foot_body[leg])
        return (jac @ self.data.qvel)[[0, 2]]


def build_biped(
    urdf_text: str,
    robot: Robot,
    contact: ContactSettings | None = None,
    *,
    mass_scale: dict[str, float] | None = None,
) -> MujocoBiped:
    """Compile the MuJoCo model of ``urdf_text`` with ``robot``'s legs, feet and gravity.

    ``mass_scale`` maps URDF link names to factors on their mass and inertia (a plant error;
    the nominal model has none). ``contact.mu`` None is an error here: give the gait's mu.
    """
    mujoco = require_mujoco()
    contact = contact or ContactSettings()
    if contact.mu is None:
        raise ValueError("ContactSettings.mu must be set (the gait's friction coefficient)")
    spec = build_spec(urdf_text, robot, contact, dict(mass_scale or {}))
    model = spec.compile()
    names = [PREFIX + n if n not in ROOT_JOINTS else n for n in (*ROOT_JOINTS, *robot.joint_names)]
    index = np.array([model.dof_jntid.tolist().index(model.joint(n).id) for n in names])
    return MujocoBiped(
        model=model,
        data=mujoco.MjData(model),
        robot=robot,
        contact=contact,
        index=index,
        actuator=np.array([model.actuator(n).id for n in robot.joint_names]),
        foot_site=np.array([model.site(f"foot{k}").id for k in range(2)]),
        foot_geom=np.array([model.geom(f"foot{k}").id for k in range(2)]),
        foot_body=np.array([model.site_bodyid[model.site(f"foot{k}").id] for k in range(2)]),
        mass_scale=dict(mass_scale or {}),
    )


def root_link(urdf_text: str) -> str:
    """The URDF's root link: the one link no joint has as its child."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(urdf_text.encode("utf-8"))
    children = {j.find("child").get("link") for j in root.iter("joint")}
    links = [link.get("name") for link in root.iter("link") if link.get("name") not in children]
    return links[0]
