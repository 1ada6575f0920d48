"""The generated model: sizes, names, limits, and MuJoCo and pinocchio agreeing on the dynamics."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from controllers.state import BASE_ANG_V, BASE_LIN_V, JOINTS_V, mujoco_to_pinocchio, pinocchio_to_mujoco
from quadmanip_gym.sim.mjcf import EE_SITE, FORCE_SENSOR, TORQUE_SENSOR


def test_sizes_names_limits(robot):
    m = robot.mj_model
    assert (m.nq, m.nv, m.nu) == (26, 25, 19)
    assert 93.0 <= m.body_mass.sum() <= 97.5
    for name in (*robot.foot_sites, EE_SITE):
        m.site(name)
    m.sensor(FORCE_SENSOR), m.sensor(TORQUE_SENSOR)
    limits = m.actuator_ctrlrange[:, 1]
    np.testing.assert_allclose(limits, [150.0] * 12 + [39.0] * 4 + [9.0] * 3)
    np.testing.assert_allclose(m.actuator_ctrlrange[:, 0], -limits)
    # Actuator i drives velocity DoF 6 + i: ctrl order is the joints_v order.
    np.testing.assert_array_equal(m.jnt_dofadr[m.actuator_trnid[:, 0]], np.arange(6, 25))
    assert m.geom("floor").friction[0] == pytest.approx(0.8)


def test_exported_xml_round_trips(robot, tmp_path):
    path = tmp_path / "m.xml"
    path.write_text(robot.xml)
    m = mujoco.MjModel.from_xml_path(str(path))
    assert (m.nv, m.nu) == (25, 19)
    assert np.isclose(m.body_mass.sum(), robot.mj_model.body_mass.sum())


def random_state(model, rng):
    qpos = np.zeros(model.nq)
    qpos[:3] = rng.uniform(-1, 1, 3)
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    for j in range(1, model.njnt):
        lo, hi = model.jnt_range[j] if model.jnt_limited[j] else (-np.pi, np.pi)
        qpos[model.jnt_qposadr[j]] = rng.uniform(lo, hi)
    return qpos, rng.normal(size=model.nv)


def test_state_conversion_round_trip(robot):
    rng = np.random.default_rng(0)
    qpos, qvel = random_state(robot.mj_model, rng)
    q, v = mujoco_to_pinocchio(qpos, qvel)
    np.testing.assert_allclose(q[3:7], qpos[[4, 5, 6, 3]])
    back_qpos, back_qvel = pinocchio_to_mujoco(q, v)
    np.testing.assert_allclose(back_qpos, qpos, atol=1e-15)
    np.testing.assert_allclose(back_qvel, qvel, atol=1e-14)


def close(actual, expected, rtol=1e-8):
    scale = max(np.max(np.abs(expected)), 1.0)
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=rtol * scale)


@pytest.mark.parametrize("name, seed", [("robot", s) for s in range(20)] + [("b1_robot", s) for s in range(10)])
def test_mujoco_and_pinocchio_agree(name, seed, request):
    """M(q), h(q, u), site positions and Jacobians at random states, after the convention change (both robots)."""
    robot = request.getfixturevalue(name)
    m, pm = robot.mj_model, robot.pin_model
    d, pd = mujoco.MjData(m), pm.createData()
    qpos, qvel = random_state(m, np.random.default_rng(seed))
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m, d)
    q, v = mujoco_to_pinocchio(qpos, qvel)
    pin.computeAllTerms(pm, pd, q, v)
    pin.updateFramePlacements(pm, pd)

    rotation = d.xmat[m.body("trunk").id].reshape(3, 3)
    t = np.eye(m.nv)  # qvel = T v
    t[BASE_LIN_V, BASE_LIN_V] = rotation
    m_mj = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, m_mj)
    close(t.T @ m_mj @ t, pd.M)
    # MuJoCo's base acceleration is d/dt of the world velocity: qacc = T vdot + drift.
    drift = np.zeros(m.nv)
    drift[BASE_LIN_V] = rotation @ np.cross(v[BASE_ANG_V], v[BASE_LIN_V])
    close(t.T @ (d.qfrc_bias + m_mj @ drift), pd.nle)

    for name in (*robot.foot_sites, EE_SITE):
        sid, fid = m.site(name).id, pm.getFrameId(name)
        close(pd.oMf[fid].translation, d.site_xpos[sid])
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, jacr, sid)
        jac = pin.getFrameJacobian(pm, pd, fid, pin.LOCAL_WORLD_ALIGNED)
        close(jacp @ t, jac[:3])
        close(jacr @ t, jac[3:])


def test_the_gen3s_drives_carry_their_rotor_inertia_in_both_models(robot):
    """The config's armature on every arm joint, in MuJoCo's model and pinocchio's (whose mass matrices agree:
    test_mujoco_and_pinocchio_agree)."""
    arm = robot.config.arm.armature
    assert arm > 0
    dofs = [robot.mj_model.joint(n).dofadr[0] for n in robot.config.arm_joints]
    np.testing.assert_array_equal(robot.mj_model.dof_armature[dofs], arm)
    np.testing.assert_array_equal(robot.pin_model.armature[JOINTS_V][-len(dofs):], arm)
    np.testing.assert_array_equal(robot.mj_model.dof_armature[6:-len(dofs)], 0.0)  # the legs' hydraulics: none


def test_visual_meshes_change_the_looks_not_the_physics(robot, robot_config, controller_params, nominal_impedance):
    from quadmanip_gym.sim.closed_loop import ClosedLoop
    from quadmanip_gym.sim.robot import build_robot

    m = robot.mj_model
    meshes = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    assert m.nmesh == 4 and len(meshes) == 13  # trunk + 4 legs x (hip, upper, lower)
    assert all(m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0 and m.geom_group[g] <= 2 for g in meshes)
    hidden = [g for g in range(m.ngeom) if m.geom_group[g] > 2]
    assert hidden and all(m.geom_contype[g] != 0 for g in hidden)  # the primitives under the meshes still collide
    plain = build_robot(robot_config.model_copy(update={"visual_meshes": False}))
    assert plain.mj_model.nmesh == 0
    push = np.array([30.0, -20.0, 10.0])
    states = []
    for r in (robot, plain):
        loop = ClosedLoop(r, controller_params, nominal_impedance, settle=0.1)
        loop.reset()
        for _ in range(300):
            loop.tick(push)
        states.append(np.r_[loop.sim.data.qpos, loop.sim.data.qvel])
    np.testing.assert_array_equal(states[0], states[1])
