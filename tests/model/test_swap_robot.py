"""Swapping the robot (DESIGN.md): foreign URDFs, name mappings, RABBIT and reduced humanoids.

The acceptance case is a five-link URDF "written by someone else": other names, the root
link frame at the chest 0.3 m above the hips, knees about -y (flexion is negative q), a
massless IMU link on the torso and a marker on a thigh, with the 80 kg human's numbers. It
must pass ``check-robot``, have exactly the shipped human's physics, and give a converged
walking gait that passes the independent plain-Pinocchio check (and the full-order
simulation). The 3D humanoids (example-robot-data's human and Talos) are reduced with
``planar_biped.model.reduce``; the planar URDF's dynamics are compared with the full model with
the other joints locked, built here from plain Pinocchio calls.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from support.independent import check_gait_file
from support.states import HUMAN_URDF, random_q, random_v

from planar_biped.cli import main
from planar_biped.errors import BadInput, RobotModelError
from planar_biped.model.anthropometry import winter_segments
from planar_biped.model.mapping import mapping_path_for
from planar_biped.model.robot import Robot

REPO = Path(__file__).resolve().parents[2]
TALOS_PLANAR = REPO / "models" / "urdf" / "talos_planar.urdf"
CHEST = 0.3  # [m] the foreign robot's root frame above its hips
DYNAMICS_TOLERANCE = 1e-9  # planar URDF (12 digits) vs the locked full model, M and h


@pytest.fixture(autouse=True)
def _clean_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    """No traceback requests and no mapping registered by an earlier ``--map``."""
    monkeypatch.delenv("PLANAR_BIPED_DEBUG", raising=False)
    monkeypatch.setenv("PLANAR_BIPED_ROBOT_MAPS", "")  # restored after each test


# ---- a URDF written by someone else ---------------------------------------------------------


def _inertial(mass: float, z: float, iyy: float) -> str:
    return (
        f'<inertial><origin xyz="0 0 {z!r}" rpy="0 0 0"/><mass value="{mass!r}"/>'
        f'<inertia ixx="{iyy!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{0.2 * iyy!r}"/>'
        "</inertial>"
    )


def foreign_urdf(*, base_link: bool = False, shin_markers: bool = False) -> str:
    """The human's five links under other names and conventions (see the module docstring).

    ``base_link``: a massless root link ``base_link`` with the torso on a fixed joint below
    it; ``shin_markers``: two unnamed massless marker links equally far from each knee,
    besides the sole, so that the sole is ambiguous without its foot-like name.
    """
    table = winter_segments(1.8, 80.0)
    trunk, thigh, shank = table.trunk, table.thigh, table.shank
    parts = ['<?xml version="1.0"?>', '<robot name="someone_elses_biped">']
    if base_link:
        parts += [
            '<link name="base_link"/>',
            '<joint name="base_to_torso" type="fixed"><parent link="base_link"/>'
            '<child link="torso_link"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>',
        ]
    parts += [
        '<link name="torso_link">',
        _inertial(trunk.mass, trunk.com - CHEST, trunk.inertia),
        '<visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.15 0.3 0.5"/>'
        "</geometry></visual>",
        "</link>",
        '<joint name="imu_joint" type="fixed"><parent link="torso_link"/><child link="imu_link"/>'
        '<origin xyz="0.05 0 0.1" rpy="0.1 0.3 -0.2"/></joint>',
        '<link name="imu_link"/>',
    ]
    for side, y in (("L", 0.09), ("R", -0.09)):
        parts += [
            f'<joint name="{side}_HipPitch" type="revolute"><parent link="torso_link"/>'
            f'<child link="{side}_Thigh"/><origin xyz="0 {y} {-CHEST}" rpy="0 0 0"/>'
            '<axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="300" velocity="20"/>'
            "</joint>",
            f'<link name="{side}_Thigh">{_inertial(thigh.mass, -thigh.com, thigh.inertia)}</link>',
            f'<joint name="{side}_ThighMarkerJoint" type="fixed"><parent link="{side}_Thigh"/>'
            f'<child link="{side}_ThighMarker"/><origin xyz="0.06 0 -0.2"/></joint>',
            f'<link name="{side}_ThighMarker"/>',
            f'<joint name="{side}_Knee" type="revolute"><parent link="{side}_Thigh"/>'
            f'<child link="{side}_Shin"/><origin xyz="0 0 {-thigh.length!r}" rpy="0 0 0"/>'
            '<axis xyz="0 -1 0"/><limit lower="-2.6" upper="0" effort="300" velocity="20"/>'
            "</joint>",
            f'<link name="{side}_Shin">{_inertial(shank.mass, -shank.com, shank.inertia)}'
            '<visual><origin xyz="0 0 -0.25"/><geometry><cylinder radius="0.04" length="0.5"/>'
            "</geometry></visual></link>",
            f'<joint name="{side}_SoleJoint" type="fixed"><parent link="{side}_Shin"/>'
            f'<child link="{side}_sole"/><origin xyz="0 0 {-shank.length!r}"/></joint>',
            f'<link name="{side}_sole"/>',
        ]
        if shin_markers:
            for k, x in ((1, 0.05), (2, -0.05)):
                parts += [
                    f'<joint name="{side}_ShinMarker{k}Joint" type="fixed">'
                    f'<parent link="{side}_Shin"/><child link="{side}_ShinMarker{k}"/>'
                    f'<origin xyz="{x} 0 -0.3"/></joint>',
                    f'<link name="{side}_ShinMarker{k}"/>',
                ]
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


@pytest.fixture(scope="module")
def foreign_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("foreign") / "someone_elses_biped.urdf"
    path.write_text(foreign_urdf())
    return path


def test_foreign_urdf_passes_check_robot(
    foreign_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """The foreign URDF is usable: exit 0; legs, -y knees and the foot rule are reported."""
    assert main(["check-robot", str(foreign_path)]) == 0
    out, err = capfd.readouterr()
    assert err == ""
    assert "80.000 kg" in out and "root link 'torso_link'" in out
    assert "hip 'L_HipPitch' (axis +y), knee 'L_Knee' (axis -y), foot 'L_sole'" in out
    assert "(the only leaf frame on the shank)" in out  # the thigh marker is not on a shank
    assert "ok:" in out


def test_foreign_legs_signs_and_coordinates(foreign_path: Path) -> None:
    """Legs from the tree in any naming: knee signs -1, hips +1, coordinates in URDF order."""
    robot = Robot(foreign_path)
    assert robot.coordinates == ("x", "z", "pitch", "L_HipPitch", "L_Knee", "R_HipPitch", "R_Knee")
    assert [(leg.hip_sign, leg.knee_sign) for leg in robot.legs] == [(1.0, -1.0), (1.0, -1.0)]
    assert [leg.foot for leg in robot.legs] == ["L_sole", "R_sole"]
    assert np.allclose(robot.segment_lengths(), [(0.441, 0.513)] * 2, rtol=0, atol=1e-12)
    swap = robot.swap_matrix
    assert np.allclose(swap @ swap, np.eye(7))


def _human_state_in_foreign_coordinates(q: np.ndarray, v: np.ndarray):
    """The same physical state for the foreign robot: root at the chest, knees negated."""
    pitch, rate = q[2], v[2]
    qf, vf = q.copy(), v.copy()
    qf[0] += CHEST * math.sin(pitch)  # +pitch tilts the trunk's top toward +x
    qf[1] += CHEST * math.cos(pitch)
    vf[0] += CHEST * math.cos(pitch) * rate
    vf[1] -= CHEST * math.sin(pitch) * rate
    qf[[4, 6]] *= -1.0
    vf[[4, 6]] *= -1.0
    return qf, vf


@pytest.mark.parametrize("base_link", [False, True], ids=["torso_root", "massless_base_link"])
def test_foreign_robot_has_the_human_physics(base_link: bool, tmp_path: Path) -> None:
    """Same state, same physics: energies, angular momentum, COM and feet equal the human's.

    Also with a massless ``base_link`` root and the torso on a fixed joint (Pinocchio merges
    it: the trunk mass is kept, not dropped on the universe).
    """
    path = tmp_path / "foreign.urdf"
    path.write_text(foreign_urdf(base_link=base_link))
    human, foreign = Robot(HUMAN_URDF), Robot(path)
    assert foreign.mass == pytest.approx(80.0, abs=1e-12)
    assert foreign.body_masses()["trunk"] == pytest.approx(54.24, abs=1e-12)
    rng = np.random.default_rng(11)
    for _ in range(10):
        q, v = random_q(rng), random_v(rng)
        qf, vf = _human_state_in_foreign_coordinates(q, v)
        assert foreign.kinetic_energy(qf, vf) == pytest.approx(human.kinetic_energy(q, v))
        assert foreign.potential_energy(qf) == pytest.approx(human.potential_energy(q))
        point = np.array([0.3, -0.1])
        assert foreign.angular_momentum(qf, vf, point) == pytest.approx(
            human.angular_momentum(q, v, point)
        )
        assert np.allclose(foreign.com(qf), human.com(q), atol=1e-12)
        for leg in (0, 1):
            assert np.allclose(foreign.foot_position(qf, leg), human.foot_position(q, leg))
            assert np.allclose(foreign.foot_velocity(qf, vf, leg), human.foot_velocity(q, v, leg))


@pytest.fixture(scope="module")
def foreign_gait(foreign_path: Path):
    from planar_biped.gaits.optimize import optimize_gait

    return optimize_gait("walking", 0.8, robot=str(foreign_path))


@pytest.mark.slow
def test_foreign_walking_converges_and_passes_the_independent_check(
    foreign_gait, tmp_path: Path
) -> None:
    """The acceptance test: walking at 0.8 m/s converges and the file checks with plain pin."""
    from planar_biped.gait import save_gait

    assert foreign_gait.converged
    assert foreign_gait.trajectory.legs == (("L_HipPitch", "L_Knee"), ("R_HipPitch", "R_Knee"))
    path = tmp_path / "foreign_walking.json"
    save_gait(foreign_gait, path)
    assert check_gait_file(path) == []
    knees = np.asarray(foreign_gait.trajectory.q)[:, [4, 6]]
    assert knees.max() <= 1e-9  # -y knees: flexion is negative q, never hyperextended


@pytest.mark.slow
def test_foreign_walking_equals_the_human_optimum(foreign_gait) -> None:
    """Renaming, moving the root frame and flipping knee axes change nothing physical: the
    optimal gait of the foreign URDF is the shipped human's (same cot, step, delta)."""
    from support.gaits import optimal_gait

    human = optimal_gait("walking", 0.8)
    for key in ("cot", "step_length", "delta"):
        assert foreign_gait.metrics[key] == pytest.approx(human.metrics[key], rel=1e-6), key
    # the peak torque is a maximum over the samples: IPOPT's tolerance 1e-8 leaves ~1e-6 of it
    assert foreign_gait.metrics["u_max"] == pytest.approx(human.metrics["u_max"], rel=1e-5)


@pytest.mark.slow
def test_foreign_simulation_reproduces_the_orbit(foreign_gait) -> None:
    """The full-order closed loop (-y knees included) reproduces the HZD orbit over 3 steps."""
    from planar_biped.sim.closed_loop import simulate

    result = simulate(foreign_gait, steps=3, eigenvalues=False)
    assert not result.failure, result.failure
    assert len(result.steps) == 3
    for step in result.steps:
        assert step.duration == pytest.approx(result.expected_duration, rel=1e-3)
        assert step.speed == pytest.approx(0.8, rel=1e-3)


# ---- ambiguous trees and the name mapping ---------------------------------------------------


def _mapping(feet=("L_sole", "R_sole"), legs=(("L_HipPitch", "L_Knee"), ("R_HipPitch", "R_Knee"))):
    return {
        "legs": [
            {"hip": hip, "knee": knee, "foot": foot}
            for (hip, knee), foot in zip(legs, feet, strict=True)
        ]
    }


@pytest.fixture
def markers_path(tmp_path: Path) -> Path:
    """Two unnamed markers equally far from the knee besides the sole, on each shank."""
    path = tmp_path / "markers.urdf"
    path.write_text(foreign_urdf(shin_markers=True).replace("_sole", "_Tip"))
    return path


def test_ambiguous_feet_are_refused_with_the_remedy(
    markers_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """Two markers and a tip, none named like a foot, tip farthest: the tip wins; markers
    alone (equally far) are ambiguous: one line naming the file and the mapping remedy."""
    robot = Robot(markers_path)  # the tip is the farthest leaf from the knee
    assert robot.legs[0].foot == "L_Tip" and "farthest" in robot.legs[0].foot_rule
    text = markers_path.read_text().replace(
        '<origin xyz="0 0 -0.513"/>', '<origin xyz="0 0 -0.1"/>'
    )
    tied = markers_path.with_name("tied.urdf")
    tied.write_text(
        text.replace('xyz="0.05 0 -0.3"', 'xyz="0.3 0 0"').replace(
            'xyz="-0.05 0 -0.3"', 'xyz="-0.3 0 0"'
        )
    )
    assert main(["check-robot", str(tied)]) == 2
    out, err = capfd.readouterr()
    assert out == "" and len(err.splitlines()) == 1
    assert "tied.urdf" in err and "ambiguous foot frames" in err and ".map.json" in err


def test_mapping_beside_the_urdf_names_the_feet(markers_path: Path) -> None:
    """``<stem>.map.json`` beside the URDF is used: the mapped marker is the foot."""
    mapping_path_for(markers_path).write_text(
        json.dumps(_mapping(feet=("L_ShinMarker1", "R_ShinMarker1")))
    )
    robot = Robot(markers_path)
    assert [leg.foot for leg in robot.legs] == ["L_ShinMarker1", "R_ShinMarker1"]
    assert robot.legs[0].foot_rule == "named by the mapping"
    assert robot.mapping_source == str(mapping_path_for(markers_path))
    assert "names from" in robot.summary()


def test_explicit_mapping_can_reorder_the_legs(markers_path: Path) -> None:
    """A mapping given to Robot (dict) wins, and its order is the legs' order."""
    robot = Robot(
        markers_path,
        mapping=_mapping(
            feet=("R_Tip", "L_Tip"),
            legs=(("R_HipPitch", "R_Knee"), ("L_HipPitch", "L_Knee")),
        ),
    )
    assert [leg.hip for leg in robot.legs] == ["R_HipPitch", "L_HipPitch"]
    assert (robot.legs[0].hip_index, robot.legs[1].hip_index) == (5, 3)
    assert robot.coordinates[3:] == ("L_HipPitch", "L_Knee", "R_HipPitch", "R_Knee")
    q = np.arange(7.0)
    assert np.allclose(robot.swap_legs(robot.swap_legs(q)), q)


def test_cli_map_option(markers_path: Path, tmp_path: Path, capfd) -> None:
    """``check-robot --map FILE``: the mapping file's names are used and reported."""
    mapping = tmp_path / "names.json"
    mapping.write_text(json.dumps(_mapping(feet=("L_ShinMarker2", "R_ShinMarker2"))))
    assert main(["check-robot", str(markers_path), "--map", str(mapping)]) == 0
    out, _ = capfd.readouterr()
    assert "foot 'L_ShinMarker2' (named by the mapping)" in out and "names.json" in out


def test_robot_spec_carries_the_mapping_to_worker_processes(
    markers_path: Path, tmp_path: Path
) -> None:
    """``--map`` of optimize/sweep becomes part of a hashable RobotSpec: pickled to a worker
    it rebuilds the same robot; no process-wide state (a plain ``Robot(urdf)`` ignores it)."""
    import pickle

    from planar_biped.model.robot import RobotSpec

    mapping = tmp_path / "names.json"
    mapping.write_text(json.dumps(_mapping(feet=("L_ShinMarker1", "R_ShinMarker1"))))
    spec = RobotSpec.of(markers_path, mapping)
    again = pickle.loads(pickle.dumps(spec))
    assert again == spec and hash(again) == hash(spec)
    assert again.load().legs[1].foot == "R_ShinMarker1"
    assert Robot(markers_path).legs[1].foot != "R_ShinMarker1"
    assert RobotSpec.of(markers_path) != spec


def test_gait_record_rebuilds_the_mapped_robot(markers_path: Path) -> None:
    """``legs_mapping(traj.legs, traj.feet)``: a gait file's record is itself a mapping."""
    from planar_biped.model.mapping import legs_mapping

    mapped = Robot(markers_path, mapping=_mapping(feet=("L_ShinMarker2", "R_ShinMarker2")))
    legs = [(leg.hip, leg.knee) for leg in mapped.legs]
    again = Robot(markers_path, mapping=legs_mapping(legs, [leg.foot for leg in mapped.legs]))
    assert again.legs == mapped.legs


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("{not json", "not valid JSON"),
        (json.dumps({"legs": [{"hip": "L_HipPitch"}]}), "1 legs listed, expected 2"),
        (json.dumps({"legs": [{"hip": "Nope"}, {"hip": "R_HipPitch"}]}), "is not a hip joint"),
        (json.dumps({"legs": [{"ankle": "x"}, {}]}), "unknown keys"),
        (json.dumps(_mapping(feet=("L_ThighMarker", "R_Tip"))), "is not on the shank"),
        (json.dumps(_mapping(feet=("Nowhere", "R_Tip"))), "is not a link or frame"),
        (
            json.dumps({"legs": [{"hip": "L_HipPitch"}, {"knee": "L_Knee"}]}),
            "both entries name the leg",
        ),
    ],
    ids=[
        "bad_json",
        "one_leg",
        "unknown_hip",
        "unknown_key",
        "foot_off_shank",
        "no_such_foot",
        "same_leg_twice",
    ],
)
def test_bad_mappings_exit_2_with_one_line(
    markers_path: Path, tmp_path: Path, content: str, expected: str, capfd
) -> None:
    """A broken mapping: exit 2, one line naming the mapping file and what is wrong."""
    mapping = tmp_path / "bad.map.json"
    mapping.write_text(content)
    assert main(["check-robot", str(markers_path), "--map", str(mapping)]) == 2
    out, err = capfd.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and "Traceback" not in err
    assert expected in err and "bad.map.json" in err


# ---- what is not a planar biped -------------------------------------------------------------


def _human() -> ET.Element:
    return ET.parse(HUMAN_URDF).getroot()


def _text(root: ET.Element) -> str:
    return ET.tostring(root, encoding="unicode")


def _floating_root() -> str:
    """A world link and a floating joint above the trunk (as a simulator URDF has)."""
    root = _human()
    root.insert(0, ET.fromstring('<link name="world"/>'))
    root.insert(
        1,
        ET.fromstring(
            '<joint name="floating_base" type="floating"><parent link="world"/>'
            '<child link="trunk"/></joint>'
        ),
    )
    return _text(root)


def _planar_root() -> str:
    return _floating_root().replace('type="floating"', 'type="planar"')


def _foot_at_knee() -> str:
    root = _human()
    for joint in root.findall("joint"):
        if joint.get("name") == "left_ankle":
            joint.find("origin").set("xyz", "0 0 0")
    return _text(root)


def _no_joints() -> str:
    return (
        '<?xml version="1.0"?><robot name="brick"><link name="brick"><inertial>'
        '<mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
        "</inertial></link></robot>"
    )


def _hip_about_z() -> str:
    root = _human()
    for joint in root.findall("joint"):
        if joint.get("name") == "right_hip":
            joint.find("axis").set("xyz", "0 0 1")
    return _text(root)


@pytest.mark.parametrize(
    ("maker", "expected"),
    [
        (_floating_root, "FreeFlyer (a 'floating' joint"),
        (_planar_root, "Planar (a 'planar' joint"),
        (_foot_at_knee, "no foot frame below knee 'left_knee'"),
        (_no_joints, "0 moving joints"),
        (_hip_about_z, "not about +-y"),
    ],
    ids=["floating_joint", "planar_joint", "foot_at_the_knee", "no_joints", "hip_about_z"],
)
def test_not_a_planar_biped_exits_2_with_what_was_found(
    tmp_path: Path, maker, expected: str, capfd
) -> None:
    """Exit 2, one line naming the file, what was found and what is expected."""
    path = tmp_path / f"{maker.__name__.strip('_')}.urdf"
    path.write_text(maker())
    assert main(["check-robot", str(path)]) == 2
    out, err = capfd.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and "Traceback" not in err
    assert path.name in err and expected in err


# ---- RABBIT ---------------------------------------------------------------------------------


@pytest.mark.slow
def test_rabbit_walking_converges_and_passes_the_independent_check(tmp_path: Path) -> None:
    """RABBIT (32 kg) walks at 0.8 m/s; the gait file passes the plain-Pinocchio check."""
    from support.gaits import optimal_gait

    from planar_biped.gait import save_gait

    gait = optimal_gait("walking", 0.8, "rabbit")
    assert gait.converged and gait.robot["mass"] == pytest.approx(32.0)
    path = tmp_path / "rabbit_walking.json"
    save_gait(gait, path)
    assert check_gait_file(path) == []


# ---- 3D humanoids reduced to five links ------------------------------------------------------


def _locked_full_model(urdf: Path, rotation: np.ndarray, kept: list[str]) -> pin.Model:
    """Plain Pinocchio: the fixed-base humanoid on a PX-PZ-RY base, all but ``kept`` locked."""
    full = pin.buildModelFromUrdf(str(urdf))
    base = pin.Model()
    jx = base.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "base_x")
    jz = base.addJoint(jx, pin.JointModelPZ(), pin.SE3.Identity(), "base_z")
    jp = base.addJoint(jz, pin.JointModelRY(), pin.SE3.Identity(), "base_pitch")
    frame = base.addFrame(pin.Frame("mount", jp, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    mounted = pin.appendModel(base, full, frame, pin.SE3(rotation, np.zeros(3)))
    keep = {"base_x", "base_z", "base_pitch", *kept}
    lock = [j for j in range(1, mounted.njoints) if mounted.names[j] not in keep]
    return pin.buildReducedModel(mounted, lock, pin.neutral(mounted))


HUMANOID_CASES = {
    "talos": (
        "talos_data/robots/talos_reduced.urdf",
        0.0,
        ["leg_left_3_joint", "leg_left_4_joint", "leg_right_3_joint", "leg_right_4_joint"],
        ("left_sole_link", "right_sole_link"),
    ),
    "human": (
        "human_description/robots/human.urdf",
        math.pi / 2,
        ["left_hip_Z", "left_knee_Z", "right_hip_Z", "right_knee_Z"],
        None,
    ),
}


@pytest.fixture(scope="module")
def erd_robots() -> Path:
    from planar_biped.model.reduce import example_robot_data_dir

    try:
        return example_robot_data_dir()
    except BadInput as exc:
        pytest.skip(str(exc))


@pytest.mark.parametrize("name", list(HUMANOID_CASES))
def test_planar_urdf_has_the_locked_full_model_dynamics(
    name: str, erd_robots: Path, tmp_path: Path
) -> None:
    """M and h on the kept DOFs at random (q, v): the full 3D model with the other joints
    locked at neutral equals the planar URDF loaded by Robot, to 1e-9; same total mass."""
    from planar_biped.model.reduce import reduce_humanoid

    relative, angle, kept, feet = HUMANOID_CASES[name]
    path = tmp_path / f"{name}_planar.urdf"
    reduce_humanoid(f"erd:{name}", out=path)
    locked = _locked_full_model(erd_robots / relative, pin.utils.rotate("x", angle), kept)
    data = locked.createData()
    robot = Robot(path)
    assert robot.coordinates[3:] == tuple(kept)
    assert robot.mass == pytest.approx(pin.computeTotalMass(locked), abs=1e-9)
    full_mass = pin.computeTotalMass(pin.buildModelFromUrdf(str(erd_robots / relative)))
    root_mass = pin.buildModelFromUrdf(str(erd_robots / relative)).inertias[0].mass
    assert robot.mass == pytest.approx(full_mass + root_mass, abs=1e-9)  # root link included
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-1.0, 1.0, 7)
        v = rng.uniform(-3.0, 3.0, 7)
        assert np.abs(robot.mass_matrix(q) - pin.crba(locked, data, q)).max() < DYNAMICS_TOLERANCE
        h = pin.nonLinearEffects(locked, data, q, v)
        assert np.abs(robot.nonlinear_effects(q, v) - h).max() < DYNAMICS_TOLERANCE
        if feet is not None:  # the sole frames of the full model are the planar feet
            for leg, frame in enumerate(feet):
                fid = locked.getFrameId(frame)
                J = pin.computeFrameJacobian(locked, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
                assert np.abs(robot.foot_jacobian(q, leg) - J[[0, 2]]).max() < 1e-9


@pytest.mark.parametrize("feet", [None, ("L_sole", "R_sole")], ids=["lowest_point", "given"])
def test_reducing_a_planar_urdf_changes_nothing(foreign_path: Path, tmp_path: Path, feet) -> None:
    """A five-link URDF is its own reduction: same M, h and feet (the -y knees kept as -y);
    without given feet the lowest point on the shank (the sole frame, below the shin's
    cylinder) is the foot."""
    from planar_biped.model.reduce import reduce_humanoid

    out = tmp_path / "again.urdf"
    reduce_humanoid(
        foreign_path,
        hips=("L_HipPitch", "R_HipPitch"),
        knees=("L_Knee", "R_Knee"),
        feet=feet,
        out=out,
    )
    before, after = Robot(foreign_path), Robot(out)
    assert after.coordinates == before.coordinates
    assert [leg.knee_sign for leg in after.legs] == [-1.0, -1.0]
    rng = np.random.default_rng(5)
    for _ in range(10):
        q, v = random_q(rng), random_v(rng)
        assert np.abs(after.mass_matrix(q) - before.mass_matrix(q)).max() < DYNAMICS_TOLERANCE
        h = before.nonlinear_effects(q, v)
        assert np.abs(after.nonlinear_effects(q, v) - h).max() < DYNAMICS_TOLERANCE
        for leg in (0, 1):
            assert np.allclose(
                after.foot_position(q, leg), before.foot_position(q, leg), atol=1e-11
            )


def test_human_feet_are_under_the_ankles_at_the_sole(erd_robots: Path, tmp_path: Path) -> None:
    """Human (y-up, mounted by Rx(pi/2)): hips about -y, knees about +y; the computed foot is
    straight under the ankle at the lowest point of the foot mesh, below the ankle frame."""
    from planar_biped.model.reduce import reduce_humanoid

    path = tmp_path / "human_planar.urdf"
    reduce_humanoid("erd:human", out=path)
    robot = Robot(path)
    assert [(leg.hip_sign, leg.knee_sign) for leg in robot.legs] == [(-1.0, 1.0), (-1.0, 1.0)]
    (thigh, shank), _ = robot.segment_lengths()
    assert thigh == pytest.approx(0.439, abs=1e-9)
    assert 0.44 < shank < 0.56  # ankle 0.44 m below the knee, sole a few cm lower
    assert robot.body_masses()["trunk"] == pytest.approx(47.272, abs=1e-9)


def test_shipped_talos_planar_is_reproducible(erd_robots: Path) -> None:
    """Regenerating the shipped talos_planar.urdf from example-robot-data gives the same file."""
    from planar_biped.model.reduce import shipped_text

    assert shipped_text("talos_planar") == TALOS_PLANAR.read_text()


def test_cli_reduce_writes_a_usable_urdf(erd_robots: Path, tmp_path: Path, capfd) -> None:
    """``planar-biped reduce URDF --hips --knees --feet --out``: exit 0, check-robot passes."""
    out = tmp_path / "talos5.urdf"
    urdf = erd_robots / HUMANOID_CASES["talos"][0]
    status = main(
        [
            "reduce",
            str(urdf),
            "--hips",
            "leg_left_3_joint,leg_right_3_joint",
            "--knees",
            "leg_left_4_joint,leg_right_4_joint",
            "--feet",
            "left_sole_link,right_sole_link",
            "--out",
            str(out),
        ]
    )
    stdout, err = capfd.readouterr()
    assert status == 0, err
    assert "90.272 kg" in stdout and f"wrote {out}" in stdout
    assert main(["check-robot", str(out)]) == 0


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (
            [
                "--hips",
                "leg_left_3,leg_right_3_joint",
                "--knees",
                "leg_left_4_joint,leg_right_4_joint",
            ],
            "did you mean",
        ),
        (
            [
                "--hips",
                "leg_left_2_joint,leg_right_2_joint",
                "--knees",
                "leg_left_4_joint,leg_right_4_joint",
            ],
            "not about +-y",
        ),
        (
            [
                "--hips",
                "leg_left_3_joint,leg_right_3_joint",
                "--knees",
                "leg_left_4_joint,leg_right_4_joint",
                "--feet",
                "left_sole_link,arm_left_7_link",
            ],
            "does not move with knee",
        ),
        (
            ["--hips", "leg_left_3_joint", "--knees", "leg_left_4_joint,leg_right_4_joint"],
            "needs two names",
        ),
        (["--knees", "leg_left_4_joint,leg_right_4_joint"], "give the sagittal hip"),
    ],
    ids=["unknown_joint", "hip_roll_not_sagittal", "foot_off_the_shank", "one_hip", "no_hips"],
)
def test_cli_reduce_errors_are_one_line(
    erd_robots: Path, tmp_path: Path, args: list[str], expected: str, capfd
) -> None:
    """Bad reduce input: exit 2, one line saying what is wrong."""
    urdf = erd_robots / HUMANOID_CASES["talos"][0]
    status = main(["reduce", str(urdf), *args, "--out", str(tmp_path / "x.urdf")])
    out, err = capfd.readouterr()
    assert status == 2 and out == "" and len(err.splitlines()) == 1, err
    assert expected in err
    assert not (tmp_path / "x.urdf").exists()


def test_y_up_human_without_mount_rotation_gets_a_hint(erd_robots: Path) -> None:
    """The y-up human mounted as is: the sagittal joints rotate about z; the error says so."""
    from planar_biped.model.reduce import reduce_humanoid

    urdf = erd_robots / HUMANOID_CASES["human"][0]
    with pytest.raises(RobotModelError, match="looks y-up"):
        reduce_humanoid(
            urdf, hips=("left_hip_Z", "right_hip_Z"), knees=("left_knee_Z", "right_knee_Z")
        )


@pytest.mark.slow
def test_reduced_human_walks_with_hips_about_minus_y(erd_robots: Path, tmp_path: Path) -> None:
    """The reduced example-robot-data human (hip axes -y, knees +y) walks at 0.8 m/s."""
    from planar_biped.gait import save_gait
    from planar_biped.gaits.optimize import optimize_gait
    from planar_biped.model.reduce import reduce_humanoid

    urdf = tmp_path / "human_planar.urdf"
    reduce_humanoid("erd:human", out=urdf)
    gait = optimize_gait("walking", 0.8, robot=str(urdf))
    path = tmp_path / "human_planar_walking.json"
    save_gait(gait, path)
    assert check_gait_file(path) == []


@pytest.mark.slow
def test_talos_planar_walking_converges_and_passes_the_independent_check(tmp_path: Path) -> None:
    """The shipped reduced Talos walks at 0.8 m/s; its gait file passes the plain-pin check."""
    from support.gaits import optimal_gait

    from planar_biped.gait import save_gait

    gait = optimal_gait("walking", 0.8, "talos_planar")
    assert gait.converged
    assert gait.robot["mass"] == pytest.approx(90.272192, abs=1e-6)
    path = tmp_path / "talos_walking.json"
    save_gait(gait, path)
    assert check_gait_file(path) == []
