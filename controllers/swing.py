"""A swing foot's reference: position, velocity and acceleration from lift-off to foothold, smooth and at rest at
both ends (controllers.gait's swings; its compiled twin: controllers.kernels.gait.swing_accelerations)."""

from __future__ import annotations

import numpy as np


def _blend(s: float) -> tuple[float, float, float]:
    """Quintic 0 -> 1 with zero velocity and acceleration at both ends: value, d/ds, d2/ds2."""
    return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4, 60 * s - 180 * s**2 + 120 * s**3


def _bump(s: float) -> tuple[float, float, float]:
    """64 s^3 (1 - s)^3: 0 at both ends with zero velocity and acceleration, 1 at s = 1/2."""
    return (
        64 * s**3 * (1 - s) ** 3,
        192 * s**2 * (1 - s) ** 2 * (1 - 2 * s),
        192 * (2 * s * (1 - s) ** 2 * (1 - 2 * s) - 2 * s**2 * (1 - s) * (1 - 2 * s) - 2 * s**2 * (1 - s) ** 2),
    )


def swing_reference(
    start: np.ndarray, end: np.ndarray, height: float, s: float, duration: float, lift: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration [m, m/s, m/s^2] of a swing from `start` to `end` at progress s in [0, 1].

    Vertical travel follows the quintic blend over the whole swing, and the apex `height` above the straight line
    is added by the bump. Horizontal travel follows the blend over s in [lift, 1 - lift]: with `lift` > 0 the foot
    rises before it moves and comes down after (over a step's edge, not into it). All three are smooth and at rest
    at both ends.
    """
    s = min(max(float(s), 0.0), 1.0)  # Python floats: numpy scalars and 3-vectors cost more than the math
    b, db, ddb = _blend(s)
    h, dh, ddh = _bump(s)
    span = 1.0 - 2.0 * lift
    bh, dbh, ddbh = _blend(min(max((s - lift) / span, 0.0), 1.0))
    rate, rate_h = 1.0 / duration, 1.0 / (duration * span)
    (x0, y0, z0), (x1, y1, z1) = start.tolist(), end.tolist()
    dx, dy, dz = x1 - x0, y1 - y0, z1 - z0
    vel_h, acc_h = dbh * rate_h, ddbh * rate_h * rate_h
    pos = np.array([x0 + dx * bh, y0 + dy * bh, z0 + dz * b + height * h])
    vel = np.array([dx * vel_h, dy * vel_h, dz * (db * rate) + height * dh * rate])
    acc = np.array([dx * acc_h, dy * acc_h, dz * (ddb * rate * rate) + height * ddh * rate * rate])
    return pos, vel, acc
