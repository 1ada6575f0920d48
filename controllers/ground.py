"""The ground as the feet found it: what a legged robot without a map knows of the terrain.

Each foot's last `HISTORY` touch-down points (at reset: where each foot stands) and the least-squares plane through
them, z = c + gx x + gy y. The gait's footholds follow its slope from their lift-off; the friction pyramids, the base template's
anchor height and the trunk's reference tilt follow a smoothed copy of it (time constant `smoothing`), so that a
touch-down on a step moves the references gradually rather than in one tick.

The template itself stays in the world frame, gravity-aligned, as in the paper: the plane moves where the
template is anchored (the base's desired height and orientation), not the directions it renders along.

`GroundSense` is what the feet tell a tuner of the ground, on every floor (the flat one too): how uneven the last
touch-downs lie about their plane, the plane's tilt and how fast the planted feet slide, all as the robot measures
them (its kinematics at its state estimate). It steers nothing; the env's observation carries it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

HISTORY = 3  # touch-downs per foot in the plane: on rough ground one step's height is noise


def plane_through(points: np.ndarray) -> np.ndarray:
    """(3,) coefficients (c, gx, gy) of the least-squares plane z = c + gx x + gy y through (n >= 3, 3) points."""
    a = np.column_stack([np.ones(len(points)), points[:, 0], points[:, 1]])
    return np.linalg.lstsq(a, points[:, 2], rcond=None)[0]


def plane_normal(coeffs: np.ndarray) -> np.ndarray:
    """(3,) the upward unit normal of the plane z = c + gx x + gy y."""
    n = np.array([-coeffs[1], -coeffs[2], 1.0])
    return n / np.linalg.norm(n)


def _rms_about(points: np.ndarray, coeffs: np.ndarray) -> float:
    """[m] the RMS height of (n, 3) points about the plane z = c + gx x + gy y."""
    residual = points[:, 2] - (coeffs[0] + points[:, :2] @ coeffs[1:])
    return float(np.sqrt(np.mean(residual**2)))


def tilt_between(normal_from: np.ndarray, normal_to: np.ndarray) -> np.ndarray:
    """(3, 3) the smallest rotation that turns one unit normal into the other (pinocchio's FromTwoVectors)."""
    return pin.Quaternion.FromTwoVectors(normal_from, normal_to).matrix()


class GroundEstimate:
    """The ground plane through the feet's last touch-downs, and its smoothed copy for the references.

    Args:
        control_period: [s] between two `step` calls.
        smoothing: [s] the smoothed plane's time constant.
    """

    def __init__(self, control_period: float, smoothing: float = 0.3, history: int = HISTORY):
        self._rate = min(float(control_period) / float(smoothing), 1.0)
        self.points = np.zeros((history, 4, 3))  # each foot's last `history` touch-downs [m, world]
        self.coeffs = np.zeros(3)  # (c, gx, gy) through the touch-downs
        self.smoothed = np.zeros(3)
        self.unevenness = 0.0  # [m] the RMS height of the touch-downs about that plane

    def reset(self, contact_points: np.ndarray) -> None:
        """Every foot standing where it is (the plane at t = 0, smoothed and raw alike)."""
        self.points[:] = contact_points
        self.coeffs[:] = plane_through(self.points[0])
        self.smoothed[:] = self.coeffs
        self.unevenness = _rms_about(self.points[0], self.coeffs)

    def touchdown(self, leg: int, point: np.ndarray) -> None:
        """A foot landed at `point` [m, world]: the plane through the feet's last touch-downs."""
        self.points[1:, leg] = self.points[:-1, leg].copy()
        self.points[0, leg] = point
        points = self.points.reshape(-1, 3)
        self.coeffs[:] = plane_through(points)
        self.unevenness = _rms_about(points, self.coeffs)

    def step(self) -> None:
        """One control period of the smoothed plane's first-order lag."""
        self.smoothed += self._rate * (self.coeffs - self.smoothed)

    def height(self, x: float, y: float, coeffs: np.ndarray | None = None) -> float:
        """The plane's height [m] at world (x, y) (the touch-downs' plane, or the given coefficients)."""
        c, gx, gy = self.coeffs if coeffs is None else coeffs
        return float(c + gx * x + gy * y)

    def rise(self, start: np.ndarray, end: np.ndarray) -> float:
        """How far the touch-downs' plane rises from `start` to `end` [m, world] (a foothold's height over its
        lift-off: on rough ground the lift-off height is the better local guess, the plane gives the trend)."""
        return float(self.coeffs[1] * (end[0] - start[0]) + self.coeffs[2] * (end[1] - start[1]))


class GroundFollower:
    """Keeps a controller on the ground its feet find: the feet's contact points and friction pyramids about the
    plane's normal; walking, also the gait's footholds and the base template's anchor.

    Args:
        controller: the WholeBodyImpedanceController.
        gait: its TrotGait (its footholds follow the touch-downs' plane), or None: a stance on the plane at reset.
        control_period, smoothing: [s] (GroundEstimate's).
        normal_step: [rad] the pyramids are rebuilt when the smoothed normal has turned this far from theirs.
    """

    def __init__(self, controller, gait, control_period: float, smoothing: float, normal_step: float = 0.005):
        self.controller, self.gait = controller, gait
        self.estimate = GroundEstimate(control_period, smoothing)
        if gait is not None:
            gait.ground = self.estimate
        self._cos_step = np.cos(normal_step)
        self._stance = (True, True, True, True)

    def reset(self, contact_points: np.ndarray, stance: tuple[bool, ...] = (True,) * 4) -> None:
        """At t = 0: the plane under the feet, and the anchor it carries from here (its height and tilt). A foot in
        swing (t = 0 mid-trot, after a warm-up) counts where it lifted off, the ground it last stood on: its point in
        the air would tilt and raise the plane and read as uneven ground."""
        points = np.array(contact_points, dtype=float)
        for leg in range(4):
            if not stance[leg]:
                points[leg] = self.gait.liftoff[leg]
        self.estimate.reset(points)
        anchor = self.controller.anchor
        self._start_rotation = anchor.base_rotation.copy()
        self._start_height = self.estimate.height(anchor.base_pos[0], anchor.base_pos[1])  # the ground under it
        self._start_normal = self._normal = plane_normal(self.estimate.smoothed)  # the pyramids' normal, t = 0's
        self.controller.set_ground_normal(self._normal)
        self._stance = tuple(stance)

    def tick(self, stance: tuple[bool, ...], contact_points: np.ndarray, base_pos: np.ndarray, base_vel: np.ndarray
             ) -> None:
        """After the gait's update: feet that touched down this tick, the smoothed plane, then (walking) the anchor at
        the walk's `base_pos` / `base_vel` [m, m/s, world] raised and tilted with the plane since t = 0."""
        est = self.estimate
        for leg in range(4):
            if stance[leg] and not self._stance[leg]:
                est.touchdown(leg, contact_points[leg])
        self._stance = stance
        est.step()
        normal = plane_normal(est.smoothed)
        if normal @ self._normal < self._cos_step:
            self._normal = normal
            self.controller.set_ground_normal(normal)
        if not np.any(base_vel):  # in place the ground under the robot is the one at t = 0: the anchor stays (on
            return                # rough ground a touch-down moves the plane, not the ground the robot stands on)
        pos = np.array(base_pos, dtype=float)
        pos[2] += est.height(pos[0], pos[1], est.smoothed) - self._start_height  # the same height above the ground
        vel = np.array(base_vel, dtype=float)
        vel[2] += est.smoothed[1] * vel[0] + est.smoothed[2] * vel[1]
        anchor = self.controller.anchor
        self.controller.set_anchor(anchor._replace(base_pos=pos, base_vel=vel,
                                                   base_rotation=tilt_between(self._start_normal, normal)
                                                   @ self._start_rotation))


class GroundSense:
    """The ground as the robot measures it with its feet, for a tuner: `features()` = (unevenness [m], tilt [rad],
    slide [m/s]).

    unevenness: the RMS height of the last `memory` touch-downs (at t = 0: the feet then in stance) about their
    least-squares plane (0 until 4 are known); tilt: that plane's angle from the horizontal; slide: the planted feet's
    mean horizontal contact-point speed (rolling moves none), smoothed over `smoothing` [s].
    """

    def __init__(self, control_period: float, memory: int = 8, smoothing: float = 0.5):
        self._rate = min(float(control_period) / float(smoothing), 1.0)
        self.points = np.zeros((memory, 3))  # a ring of touch-down points [m, world]
        self.count, self.slide, self._stance = 0, 0.0, (True,) * 4

    def reset(self, contact_points: np.ndarray, stance: tuple[bool, ...]) -> None:
        """t = 0: the feet in stance are the first touch-downs; nothing has slid."""
        self.count, self.slide, self._stance = 0, 0.0, tuple(stance)
        for leg in range(4):
            if stance[leg]:
                self._add(contact_points[leg])

    def tick(self, stance: tuple[bool, ...], planted: tuple[bool, ...], contact_points: np.ndarray,
             contact_velocity: np.ndarray) -> None:
        """One control period: feet that entered stance touched down at their contact points [m, world]; the
        `planted` feet's (12,) contact-point velocity [m/s, world] is their slide."""
        if stance != self._stance:  # (most ticks: no foot changed)
            for leg in range(4):
                if stance[leg] and not self._stance[leg]:
                    self._add(contact_points[leg])
            self._stance = stance
        n = sum(planted)
        speed = float(np.hypot(contact_velocity[0::3], contact_velocity[1::3]) @ planted) / n if n else 0.0
        self.slide += self._rate * (speed - self.slide)

    def features(self) -> tuple[float, float, float]:
        """(unevenness [m], tilt [rad], slide [m/s]) as of now."""
        if self.count < 4:
            return 0.0, 0.0, self.slide
        points = self.points[: min(self.count, len(self.points))]
        coeffs = plane_through(points)
        tilt = float(np.arccos(np.clip(plane_normal(coeffs)[2], -1.0, 1.0)))
        return _rms_about(points, coeffs), tilt, self.slide

    def _add(self, point: np.ndarray) -> None:
        self.points[self.count % len(self.points)] = point
        self.count += 1
