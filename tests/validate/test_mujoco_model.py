"""The MuJoCo model built from a gait's URDF text against Pinocchio: physics vs physics.

MuJoCo's quantities are read with plain MuJoCo calls (``mj_forward``, ``mj_fullM``,
``qfrc_bias``, ``site_xpos``, ``mj_jacSite``); Pinocchio's come from the independent recipe in
``support.independent`` (a PX-PZ-RY free model rebuilt from the URDF file), not from the
package's Robot. A model whose URDF says another mass must be refused.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from support.gaits import optimal_gait
from support.independent import foot_jacobian, foot_xz, free_model
from support.states import HUMAN_URDF

mujoco = pytest.importorskip("mujoco")

from planar_biped.gait import robot_of, with_urdf_text  # noqa: E402
from planar_biped.validate import ModelMismatch, validate_gait  # noqa: E402
from planar_biped.validate.check import check_model  # noqa: E402
from planar_biped.validate.model import ContactSettings, build_biped  # noqa: E402

TOLERANCE = 1e-9  # relative; the two engines agree to ~1e-16


@pytest.fixture(scope="module")
def gait():
    """The optimal 2 m/s walking gait, with its URDF text as a gait file carries it."""
    return with_urdf_text(optimal_gait("walking", 2.0))


@pytest.fixture(scope="module")
def biped(gait):
    robot = robot_of(gait)
    return build_biped(gait.robot["urdf_text"], robot, ContactSettings(mu=gait.mu))


def _states(gait, n: int = 10, seed: int = 3):
    rng = np.random.default_rng(seed)
    traj = gait.trajectory
    out = [(traj.q[i], traj.v[i]) for i in range(0, len(traj.t), len(traj.t) // 5)]
    for _ in range(n):
        i = rng.integers(len(traj.t))
        out.append((traj.q[i] + rng.normal(0, 0.4, 7), rng.normal(0, 2.0, 7)))
    return out


def test_mass_matrix_bias_and_feet_agree_with_an_independent_pinocchio_model(gait, biped):
    """M(q), C(q, v) v + g(q), foot points and foot Jacobians: MuJoCo = Pinocchio to 1e-9."""
    model = free_model(HUMAN_URDF)
    data = model.createData()
    feet = [model.getFrameId(name) for name in gait.trajectory.feet]
    m, d, idx = biped.model, biped.data, biped.index
    assert mujoco.mj_getTotalmass(m) == pytest.approx(pin.computeTotalMass(model), rel=1e-12)
    for q, v in _states(gait):
        d.qpos[idx], d.qvel[idx] = q, v
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        M = pin.crba(model, data, q)
        h = pin.nonLinearEffects(model, data, q, v)
        assert np.abs(full[np.ix_(idx, idx)] - M).max() <= TOLERANCE * np.abs(M).max()
        assert np.abs(d.qfrc_bias[idx] - h).max() <= TOLERANCE * np.abs(h).max()
        for leg, frame in enumerate(feet):
            site = biped.foot_site[leg]
            np.testing.assert_allclose(
                d.site_xpos[site][[0, 2]], foot_xz(model, data, q, frame), atol=1e-12
            )
            jac = np.zeros((3, m.nv))
            mujoco.mj_jacSite(m, d, jac, None, site)
            np.testing.assert_allclose(
                jac[[0, 2]][:, idx], foot_jacobian(model, data, q, frame), atol=1e-12
            )


def test_foot_drift_agrees_with_a_finite_difference_of_the_foot_velocity(gait, biped):
    """J-dot v of the foot (used by the stance KKT) = d(J v)/dt along the motion, by central
    differences of MuJoCo's own Jacobian (no Pinocchio)."""
    q, v = gait.trajectory.q[40], gait.trajectory.v[40]
    h = 1e-6

    def foot_velocity(t: float) -> np.ndarray:
        biped.update(q + t * v, v)
        return biped.foot_jacobian(1) @ v

    fd = (foot_velocity(h) - foot_velocity(-h)) / (2 * h)
    biped.update(q, v)
    np.testing.assert_allclose(biped.foot_drift(1), fd, rtol=1e-6, atol=1e-6)


def test_the_foot_sphere_touches_the_floor_when_the_foot_point_is_at_zero_height(gait, biped):
    """Floor lowered by the sphere radius: contact distance 0 at the file's first sample."""
    q = np.array(gait.trajectory.q[0])
    biped.set_state(q, np.zeros(7))
    mujoco.mj_forward(biped.model, biped.data)
    dist = [biped.data.contact[i].dist for i in range(biped.data.ncon)]
    assert dist and min(abs(x) for x in dist) < 1e-9


def test_a_plant_mass_error_changes_the_plant_mass_and_only_the_trunk(gait):
    """mass_scale 1.05 on the trunk adds 5 % of its 54.24 kg to the plant."""
    robot = robot_of(gait)
    plant = build_biped(
        gait.robot["urdf_text"], robot, ContactSettings(mu=0.8), mass_scale={"trunk": 1.05}
    )
    assert mujoco.mj_getTotalmass(plant.model) == pytest.approx(80.0 + 0.05 * 54.24, rel=1e-12)


def test_a_model_with_a_wrong_mass_is_refused(gait):
    """A URDF text whose trunk is 1 kg heavier than the gait's robot: ModelMismatch, one line."""
    robot = robot_of(gait)
    text = gait.robot["urdf_text"].replace('<mass value="54.24"', '<mass value="55.24"')
    assert text != gait.robot["urdf_text"]
    wrong = build_biped(text, robot, ContactSettings(mu=0.8))
    with pytest.raises(ModelMismatch, match="mass") as err:
        check_model(wrong, robot, gait)
    assert "\n" not in str(err.value)


def test_validate_refuses_a_gait_whose_urdf_text_is_not_its_robot(gait):
    """validate_gait checks before it runs: the wrong model never simulates."""
    from dataclasses import replace

    text = gait.robot["urdf_text"].replace('<mass value="8"', '<mass value="8.5"')
    bad = replace(gait, robot={**gait.robot, "urdf_text": text})
    with pytest.raises(ModelMismatch):
        validate_gait(bad, robot=robot_of(gait), steps=1)
