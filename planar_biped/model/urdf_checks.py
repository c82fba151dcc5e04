"""What a URDF says before Pinocchio reads it: its depth, joint limits, mimic joints, inertia.

URDFs as other tools write them: a ``continuous`` joint is a revolute joint without limits,
and so is a ``revolute`` one without ``<limit>``; a ``<mimic>`` joint is refused (a coupled
joint is not one of four independent actuated joints). :func:`joint_limits` reads the position
[rad] and effort [N m] limits that the gait NLPs keep as constraints; a missing or
non-positive ``effort`` and ``lower``/``upper`` both absent mean no limit.
:func:`check_depth` refuses XML nested deeper than :data:`MAX_XML_DEPTH` and a chain of more
than :data:`MAX_CHAIN_LINKS` links (Pinocchio's URDF reader recurses along a chain and
overflows the C stack on 10000 links). :func:`check_inertials` refuses what is wrong in the
plane of motion (a negative or NaN mass, a non-finite inertia, a negative moment about the
axis of motion y, or a zero one where the tensor is no rigid body's) and notes a tensor no
rigid body has in 3D (FROST's RABBIT gives its links only iyy): the planar model uses iyy
alone.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planar_biped.errors import RobotModelError

INERTIA_TOLERANCE = 1e-6  # relative to the largest moment: slack of the inertia tests (rounding)
MAX_XML_DEPTH = 100  # elements nested in a URDF (robot/link/visual/geometry/mesh is 5)
MAX_CHAIN_LINKS = 500  # links on the longest chain from the root (a humanoid has about 15)
NO_LIMIT = '<limit lower="-1e30" upper="1e30" effort="0" velocity="0"/>'  # for urdfdom


@dataclass(frozen=True)
class JointLimits:
    """A URDF joint's limits: position [rad] (+-inf: none) and effort [N m] (inf: none)."""

    lower: float = -np.inf
    upper: float = np.inf
    effort: float = np.inf
    kind: str = "revolute"  # the URDF joint type as written

    @property
    def has_position_limits(self) -> bool:
        return bool(np.isfinite(self.lower) or np.isfinite(self.upper))


def _number(element: ET.Element, key: str, label: str) -> float | None:
    text = element.get(key)
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        raise RobotModelError(f"{label}: {key}={text!r} is not a number") from None


def joint_limits(root: ET.Element, label: str) -> dict[str, JointLimits]:
    """The limits of every revolute or continuous joint of a parsed URDF, by joint name."""
    out: dict[str, JointLimits] = {}
    for joint in root.iter("joint"):
        kind, name = joint.get("type", ""), joint.get("name", "")
        if kind not in ("revolute", "continuous"):
            continue
        limit = joint.find("limit")
        if kind == "continuous" or limit is None:
            out[name] = JointLimits(kind=kind)
            continue
        where = f"{label}: joint {name!r} <limit>"
        lower, upper = _number(limit, "lower", where), _number(limit, "upper", where)
        effort = _number(limit, "effort", where)
        if lower is None and upper is None:  # the URDF default 0, 0 would lock the joint
            lower, upper = -np.inf, np.inf
        lower = 0.0 if lower is None else lower
        upper = 0.0 if upper is None else upper
        if not lower < upper:
            raise RobotModelError(
                f"{where}: lower {lower} is not below upper {upper} (the joint could not move)"
            )
        effort = np.inf if effort is None or effort <= 0 else effort
        out[name] = JointLimits(lower, upper, effort, kind)
    return out


def prepare(root: ET.Element, label: str) -> str:
    """The URDF text for Pinocchio: mimic refused, continuous joints and revolute joints
    without <limit> as revolute joints with an unbounded <limit> (our limits: joint_limits)."""
    for joint in root.iter("joint"):
        name = joint.get("name", "")
        mimic = joint.find("mimic")
        if mimic is not None:
            raise RobotModelError(
                f"{label}: joint {name!r} mimics {mimic.get('joint')!r}; a planar five-link "
                "biped has 4 independent actuated joints: remove the <mimic> (or the joint)"
            )
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            for old in joint.findall("limit"):
                joint.remove(old)
            joint.append(ET.fromstring(NO_LIMIT))
        elif joint.get("type") == "revolute" and joint.find("limit") is None:
            joint.append(ET.fromstring(NO_LIMIT))
    return ET.tostring(root, encoding="unicode")


def check_depth(root: ET.Element, label: str) -> None:
    """RobotModelError when the XML nests deeper than :data:`MAX_XML_DEPTH` elements or a
    chain of joints holds more than :data:`MAX_CHAIN_LINKS` links, or the joints form a loop.
    Both walks are iterative (the URDF is not trusted with the Python or C stack)."""
    stack = [(root, 1)]
    while stack:
        element, depth = stack.pop()
        if depth > MAX_XML_DEPTH:
            raise RobotModelError(
                f"{label}: XML elements nested more than {MAX_XML_DEPTH} deep (at <{element.tag}>)"
                "; a URDF needs a handful of levels"
            )
        stack.extend((child, depth + 1) for child in element)
    parent_of = {}
    for joint in root.findall("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is not None and child is not None:
            parent_of[child.get("link", "")] = parent.get("link", "")
    links_above: dict[str, int] = {}  # link -> links on its chain from the root, itself included
    for link in parent_of:
        chain, seen = [], set()
        while link in parent_of and link not in links_above:
            if link in seen:
                raise RobotModelError(f"{label}: the joints form a loop through link {link!r}")
            seen.add(link)
            chain.append(link)
            link = parent_of[link]
        base = links_above.get(link, 1)  # 1: the root link itself
        for k, name in enumerate(reversed(chain)):
            links_above[name] = base + k + 1
        if base + len(chain) > MAX_CHAIN_LINKS:
            raise RobotModelError(
                f"{label}: a chain of {base + len(chain)} links from the root (at most "
                f"{MAX_CHAIN_LINKS}); a planar biped has 3 links on each leg's chain"
            )


def check_inertials(root: ET.Element, label: str) -> list[str]:
    """RobotModelError for a link whose <inertial> is wrong in the plane of motion; the notes
    (one line each) on tensors that are only planar.

    Refused: a mass that is negative or not finite, an inertia entry that is not finite, a
    negative moment about the axis of motion ``iyy`` [kg m^2] (of the tensor turned by the
    <inertial> origin's rpy), and a zero one on a link with mass whose tensor is no rigid
    body's (a point mass, all zero, and a rod along y are). A tensor that is not positive
    semi-definite or breaks the triangle inequality (no rigid body has it in 3D; FROST's RABBIT
    writes ixx = izz = 0) but has iyy > 0 is used as given: the planar dynamics use iyy alone.
    """
    only_planar = []
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        where = f"{label}: link {link.get('name', '')!r}"
        mass_el = inertial.find("mass")
        mass = 0.0 if mass_el is None else _number(mass_el, "value", where) or 0.0
        if not np.isfinite(mass) or mass < 0:
            raise RobotModelError(f"{where} has mass {mass} kg: a mass must be >= 0")
        tensor = inertial.find("inertia")
        if tensor is None:
            continue
        inertia = _turned_inertia(inertial, tensor, where)
        if not np.all(np.isfinite(inertia)):
            raise RobotModelError(f"{where}: its inertia is not finite")
        iyy = float(inertia[1, 1])
        slack = INERTIA_TOLERANCE * max(float(np.abs(inertia).max()), 1e-9)  # [kg m^2]
        if iyy < -slack:
            raise RobotModelError(
                f"{where}: its moment about the axis of motion iyy is {iyy:g} kg m^2; a moment "
                "of inertia is never negative"
            )
        if _rigid_in_3d(inertia):  # a point mass (all 0) or a rod along y (iyy 0) included
            continue
        if mass > 0 and iyy <= slack:
            raise RobotModelError(
                f"{where}: its moment about the axis of motion iyy is {iyy:g} kg m^2 and its other "
                "moments are no rigid body's; give the link's in-plane moment as iyy"
            )
        only_planar.append(link.get("name", ""))
    if not only_planar:
        return []
    names = ", ".join(repr(name) for name in only_planar)
    return [
        f"{label}: link{'s' if len(only_planar) > 1 else ''} {names}: an inertia tensor no "
        "rigid body has in 3D; the planar model uses its moment about y (iyy) alone, as given"
    ]


_noted: set[str] = set()  # the notes printed by this process


def note_once(notes: list[str]) -> None:
    """Each note as one line on stderr (``planar-biped: note: ...``), once per process."""
    for text in notes:
        if text not in _noted:
            _noted.add(text)
            print(f"planar-biped: note: {text}", file=sys.stderr)


def _turned_inertia(inertial: ET.Element, tensor: ET.Element, where: str) -> np.ndarray:
    """The <inertia> tensor [kg m^2] in the link's axes (turned by the origin's rpy)."""
    v = {k: _number(tensor, k, where) or 0.0 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array(
        [
            [v["ixx"], v["ixy"], v["ixz"]],
            [v["ixy"], v["iyy"], v["iyz"]],
            [v["ixz"], v["iyz"], v["izz"]],
        ]
    )
    origin = inertial.find("origin")
    text = "0 0 0" if origin is None else origin.get("rpy", "0 0 0")
    try:
        rpy = [float(c) for c in text.split()]
        rotation = pin.rpy.rpyToMatrix(*rpy) if len(rpy) == 3 else None
    except (ValueError, TypeError):
        rotation = None
    if rotation is None or not np.all(np.isfinite(rotation)):
        raise RobotModelError(f"{where}: its <inertial> origin rpy={text!r} is not 3 numbers")
    return rotation @ inertia @ rotation.T


def _rigid_in_3d(inertia: np.ndarray) -> bool:
    """Whether a rigid body can have this tensor: positive semi-definite principal moments
    that satisfy the triangle inequality (within INERTIA_TOLERANCE)."""
    moments = np.linalg.eigvalsh(inertia)
    slack = INERTIA_TOLERANCE * max(float(np.abs(moments).max()), 1e-9)  # [kg m^2]
    a, b, c = moments
    return bool(moments.min() >= -slack and a + b >= c - slack)
