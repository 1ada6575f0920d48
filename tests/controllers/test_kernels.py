"""The compiled kernels against their NumPy / pinocchio twins on random inputs."""

import numpy as np
import pinocchio as pin
import pytest

from controllers.dynamics import RobotDynamics
from controllers.gait import swing_reference
from controllers.kernels import gait as gait_kernels
from controllers.kernels import motion as motion_kernels
from controllers.kernels import qp_rows
from controllers.qp import gram


@pytest.mark.parametrize("angle", [0.0, 1e-7, 1e-3, 0.5, 2.0, np.pi - 1e-3, np.pi - 1e-6, np.pi])
def test_log3_equals_pinocchio(angle):
    rng = np.random.default_rng(int(angle * 1e6) % 1000)
    for _ in range(20):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        rotation = pin.exp3(angle * axis)
        ours = motion_kernels.log3(rotation)
        np.testing.assert_allclose(pin.exp3(ours), rotation, atol=1e-12)
        if angle < np.pi:  # at pi itself, w and -w are the same rotation and either is right
            np.testing.assert_allclose(ours, pin.log3(rotation), atol=1e-9 if angle > 3 else 1e-12)


def test_gram_equals_the_numpy_stacking():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(13, 37)) * (rng.random((13, 37)) < 0.4)  # sparse rows, as the costs' are
    w2, b = rng.uniform(0.1, 10, 13), rng.normal(size=13)
    H0 = np.diag(rng.uniform(0, 1, 37))
    c0 = rng.normal(size=37)
    out = [(np.zeros((37, 37)), np.zeros(37)) for _ in range(2)]
    gram(H0, c0, A, w2, b, *out[0])
    qp_rows.gram(H0, c0, A, w2, b, *out[1])
    np.testing.assert_allclose(out[1][0], out[0][0], rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(out[1][1], out[0][1], rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(out[1][0], out[1][0].T)


@pytest.mark.parametrize("normal", [None, (0.2, -0.1, 0.97)], ids=["flat", "tilted_ground"])
def test_compiled_dynamics_equal_the_numpy_ones(robot, stand_state, normal):
    """motion_kernels.frame_points against pinocchio's frame functions, on states with a tilted, turned base (on a
    tilted ground, the feet's contact points where their spheres touch it)."""
    rng = np.random.default_rng(1)
    reference, compiled = (RobotDynamics(robot.pin_model, robot.layout, c) for c in (False, True))
    if normal is not None:
        for dyn in (reference, compiled):
            dyn.set_ground_normal(np.array(normal) / np.linalg.norm(normal))
    for _ in range(5):
        q, v = stand_state[0].copy(), stand_state[1] + rng.normal(0, 0.3, stand_state[1].size)
        q[:3] += rng.normal(0, 0.1, 3)
        q[3:7] = rng.normal(0, 1, 4) + np.array([0, 0, 0, 3.0])  # x, y, z, w: within ~40 deg of upright
        q[3:7] /= np.linalg.norm(q[3:7])
        q[7:] += rng.normal(0, 0.2, q.size - 7)
        for dyn in (reference, compiled):
            dyn.update(q, v)
        for name in ("foot_jac", "foot_drift", "contact_points", "ee_jac", "ee_drift", "ee_pos", "mass_matrix", "bias",
                     "base_rotation", "base_pos", "com"):
            np.testing.assert_allclose(getattr(compiled, name), getattr(reference, name), rtol=1e-12, atol=1e-12,
                                       err_msg=name)
        assert np.abs(compiled.foot_drift).max() > 0.1  # the drifts are not trivially zero at these speeds
    if normal is not None:  # each contact point lies a radius from its sphere's centre, against the normal
        n = np.array(normal) / np.linalg.norm(normal)
        centres = np.array([reference.data.oMf[f].translation for f in reference.foot_frames])
        np.testing.assert_allclose(compiled.contact_points, centres - robot.foot_radius * n, atol=1e-12)


@pytest.mark.parametrize("lift", [0.0, 0.25])
@pytest.mark.parametrize("s", [0.0, 0.1, 0.5, 0.93, 1.0, 1.2])
def test_swing_accelerations_equal_the_numpy_swing_pd(s, lift):
    rng = np.random.default_rng(5)
    liftoff, foothold = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    contact_points, foot_jac, v = rng.normal(size=(4, 3)), rng.normal(size=(12, 25)), rng.normal(size=25)
    height, duration, speed, kp, kd = 0.08, 0.25, 0.3, 400.0, 40.0
    swinging = np.array([True, False, False, True])
    elapsed = np.full(4, s * duration)
    acc = np.full((4, 3), np.nan)
    legs = gait_kernels.Legs(np.zeros(4, dtype=bool), np.zeros(4), foothold, liftoff, foothold, swinging, elapsed, acc)
    shape = gait_kernels.SwingShape(height, duration, 0.0, speed, kp, kd, lift)
    gait_kernels.swing_accelerations(legs, shape, contact_points, foot_jac, v)
    for leg in range(4):
        if not swinging[leg]:
            np.testing.assert_array_equal(acc[leg], 0.0)
            continue
        if s <= 1.0:
            ref_pos, ref_vel, ref_acc = swing_reference(liftoff[leg], foothold[leg], height, s, duration, lift)
        else:  # late touch-down: straight down below the foothold at `speed`
            ref_pos = foothold[leg] - [0.0, 0.0, speed * (elapsed[leg] - duration)]
            ref_vel, ref_acc = np.array([0.0, 0.0, -speed]), np.zeros(3)
        vel = foot_jac[3 * leg : 3 * leg + 3] @ v
        expected = ref_acc + kp * (ref_pos - contact_points[leg]) + kd * (ref_vel - vel)
        np.testing.assert_allclose(acc[leg], expected, rtol=1e-12, atol=1e-9)
