"""The compiled kernels against their NumPy / pinocchio twins on random inputs."""

import numpy as np
import pinocchio as pin
import pytest

from controllers import kernels
from controllers.dynamics import RobotDynamics
from controllers.qp import gram


@pytest.mark.parametrize("angle", [0.0, 1e-7, 1e-3, 0.5, 2.0, np.pi - 1e-3, np.pi - 1e-6, np.pi])
def test_log3_equals_pinocchio(angle):
    rng = np.random.default_rng(int(angle * 1e6) % 1000)
    for _ in range(20):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        rotation = pin.exp3(angle * axis)
        ours = kernels.log3(rotation)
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
    kernels.gram(H0, c0, A, w2, b, *out[1])
    np.testing.assert_allclose(out[1][0], out[0][0], rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(out[1][1], out[0][1], rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(out[1][0], out[1][0].T)


def test_compiled_dynamics_equal_the_numpy_ones(robot, stand_state):
    q, v = stand_state
    v = v + np.random.default_rng(1).normal(0, 0.3, v.size)
    reference, compiled = (RobotDynamics(robot.pin_model, robot.foot_radius, c) for c in (False, True))
    for dyn in (reference, compiled):
        dyn.update(q, v)
    for name in ("foot_jac", "foot_drift", "ee_jac", "ee_drift", "ee_pos", "mass_matrix", "bias"):
        np.testing.assert_allclose(getattr(compiled, name), getattr(reference, name), rtol=1e-13, atol=1e-13,
                                   err_msg=name)
