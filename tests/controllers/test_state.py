"""The rotation helpers (controllers.state) and the hot path's small-vector helpers against NumPy and MuJoCo."""

import mujoco
import numpy as np
import pytest

from controllers.dynamics import cross
from controllers.references import det3
from controllers.state import quat_wxyz_to_matrix, yaw_angle, yaw_matrix


@pytest.mark.parametrize("seed", range(5))
def test_the_rotation_helper_equals_mujocos_and_normalises(seed):
    quat = np.random.default_rng(seed).normal(size=4)
    expected = np.zeros(9)
    mujoco.mju_quat2Mat(expected, quat / np.linalg.norm(quat))
    np.testing.assert_allclose(quat_wxyz_to_matrix(3.0 * quat), expected.reshape(3, 3), atol=1e-14)


@pytest.mark.parametrize("yaw", [-3.0, -0.4, 0.0, 1.2, 3.1])
def test_yaw_of_a_tilted_rotation_and_the_yaw_matrix(yaw):
    tilt = quat_wxyz_to_matrix([np.cos(0.1), np.sin(0.1), 0.0, 0.0])  # 0.2 rad about x: the heading is unchanged
    rotation = yaw_matrix(yaw) @ tilt
    assert yaw_angle(rotation) == pytest.approx(yaw, abs=1e-12)
    np.testing.assert_allclose(yaw_matrix(yaw), quat_wxyz_to_matrix([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]),
                               atol=1e-14)


@pytest.mark.parametrize("seed", range(5))
def test_cross_and_det3_equal_numpys(seed):
    rng = np.random.default_rng(seed)
    a, b, m = rng.normal(size=3), rng.normal(size=3), rng.normal(size=(3, 3))
    np.testing.assert_allclose(cross(a, b), np.cross(a, b), rtol=1e-14, atol=1e-15)
    assert det3(m) == pytest.approx(np.linalg.det(m), rel=1e-12)
