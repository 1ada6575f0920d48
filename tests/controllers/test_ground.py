"""The ground as the feet find it: the plane, its slope over a step, the tilt between planes, rotated pyramids, and
what the feet tell a tuner (GroundSense)."""

import numpy as np
import pytest

from controllers.ground import GroundEstimate, GroundSense, plane_normal, plane_through, tilt_between
from controllers.ingredients import FrictionPyramids


def _on_plane(coeffs, xy):
    c, gx, gy = coeffs
    return np.column_stack([xy, c + gx * xy[:, 0] + gy * xy[:, 1]])


FEET_XY = np.array([[0.37, 0.2], [-0.37, 0.2], [0.37, -0.2], [-0.37, -0.2]])


def test_the_plane_through_points_on_a_plane_is_that_plane():
    coeffs = np.array([0.1, 0.27, -0.05])
    np.testing.assert_allclose(plane_through(_on_plane(coeffs, FEET_XY)), coeffs, atol=1e-12)


def test_touchdowns_move_the_plane_and_footholds_follow_its_slope():
    est = GroundEstimate(0.001, smoothing=0.3)
    est.reset(_on_plane((0.0, 0.0, 0.0), FEET_XY))
    assert est.rise(np.zeros(3), np.array([1.0, 0.0, 0.0])) == 0.0
    slope = np.array([0.0, np.tan(np.radians(10.0)), 0.0])
    for step in range(3):  # three touch-downs per foot on a 10 deg slope replace the flat history
        for leg in range(4):
            est.touchdown(leg, _on_plane(slope, FEET_XY + [0.1 * step, 0.0])[leg])
    np.testing.assert_allclose(est.coeffs, slope, atol=1e-12)
    assert est.unevenness == pytest.approx(0.0, abs=1e-12)  # a slope is even ground
    assert est.rise(np.zeros(3), np.array([0.3, 0.0, 0.0])) == pytest.approx(0.3 * slope[1])
    np.testing.assert_allclose(est.smoothed, 0.0)  # the smoothed copy lags ...
    for _ in range(3000):
        est.step()
    np.testing.assert_allclose(est.smoothed, slope, atol=1e-4 * slope[1])  # ... by its time constant (10 of them)
    est.touchdown(0, est.points[0, 0] + [0.0, 0.0, 0.06])  # one of the 12 touch-downs 6 cm higher: uneven
    points = est.points.reshape(-1, 3)
    residual = points[:, 2] - (est.coeffs[0] + points[:, :2] @ est.coeffs[1:])
    assert est.unevenness == pytest.approx(np.sqrt(np.mean(residual**2)), rel=1e-9) and est.unevenness > 0.01


def test_the_ground_sense_reads_unevenness_tilt_and_slide_from_the_feet():
    sense, stance, swing = GroundSense(0.001, memory=8, smoothing=0.05), (True,) * 4, (False, True, True, False)
    slope = (0.0, np.tan(np.radians(10.0)), 0.0)
    sense.reset(_on_plane(slope, FEET_XY), stance)  # t = 0: four feet in stance on a 10 deg slope
    unevenness, tilt, slide = sense.features()
    assert unevenness == pytest.approx(0.0, abs=1e-12) and tilt == pytest.approx(np.radians(10.0)) and slide == 0.0
    bumpy = _on_plane(slope, FEET_XY + [0.3, 0.0]) + [[0, 0, 0.02], [0, 0, -0.02], [0, 0, -0.02], [0, 0, 0.02]]
    for pattern in (swing, stance):  # the LF and RH feet lift and land 2 cm above the slope
        sense.tick(pattern, pattern, bumpy, np.zeros(12))
    assert sense.count == 6 and sense.features()[0] > 0.005
    assert sense.features()[1] == pytest.approx(np.radians(10.0), abs=0.02)
    velocity = np.tile([0.3, 0.4, 0.1], 4)  # every planted foot slides 0.5 m/s horizontally (vertical: none)
    for _ in range(500):  # ten time constants
        sense.tick(stance, (True, False, True, True), bumpy, velocity)
    assert sense.features()[2] == pytest.approx(0.5, rel=1e-4)
    sense.tick(swing, (False,) * 4, bumpy, velocity)  # nothing planted: nothing slides
    assert sense.features()[2] < 0.5
    sense.reset(bumpy, swing)  # only the two feet in stance at t = 0 are known: too few for a plane
    assert sense.features() == (0.0, 0.0, 0.0)


def test_the_tilt_between_two_planes_turns_one_normal_into_the_other():
    n0, n1 = plane_normal(np.zeros(3)), plane_normal(np.array([0.0, 0.2, -0.1]))
    r = tilt_between(n0, n1)
    np.testing.assert_allclose(r @ n0, n1, atol=1e-12)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    np.testing.assert_array_equal(tilt_between(n0, n0), np.eye(3))


def test_pyramids_about_a_normal_are_inscribed_in_the_cone_and_the_flat_floors_are_not():
    flat, tilted = FrictionPyramids(0.7, 5.0, 1500.0), FrictionPyramids(0.7, 5.0, 1500.0)
    corner = 100.0 * np.array([0.7 / np.sqrt(2.0), 0.7 / np.sqrt(2.0), 1.0])  # |f_t| = mu f_z, diagonally
    assert np.max(flat._faces() @ corner) < 0  # the flat floor's pyramid allows sqrt(2) mu at a corner
    tilted.set_normal(np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(tilted._faces(), flat._faces() * [1, 1, 1 / np.sqrt(2.0)])
    assert np.max(tilted._faces() @ corner) == pytest.approx(0.0, abs=1e-9)  # mu at most, in every direction
    n = plane_normal(np.array([0.0, np.tan(np.radians(15.0)), 0.0]))
    tilted.set_normal(n)
    faces = tilted._faces()
    t1 = np.array([1.0, 0.0, 0.0]) - n[0] * n
    t1 /= np.linalg.norm(t1)
    for t in (t1, np.cross(n, t1)):  # the ground's two tangents
        on_face = 100.0 * (n + 0.7 / np.sqrt(2.0) * t)  # |f_t| = mu / sqrt(2) f_n along a tangent: a face
        assert np.max(faces @ on_face) == pytest.approx(0.0, abs=1e-9)
        assert np.max(faces @ (on_face + 5.0 * t)) > 0  # beyond it: outside
    assert np.all(faces @ (100.0 * n) < 0)  # along the normal: well inside
