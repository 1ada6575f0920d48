"""The trot's kernels: the swing feet's PD and the per-leg loop of a tick (twin: controllers.gait.TrotGait.update)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controllers.kernels import jit


class SwingShape(NamedTuple):
    """A swing's settings (floats): apex height [m], duration [s], the longest late touch-down [s], the descent
    speed below the foothold then [m/s], the swing PD's gains [1/s^2, 1/s], and the share of the swing the foot
    rises before it moves (and comes down after it stops) horizontally."""

    height: float
    duration: float
    max_delay: float
    touchdown_speed: float
    kp: float
    kd: float
    lift: float


class Legs(NamedTuple):
    """The four legs' gait state, arrays the kernels update in place (lf, lh, rf, rh)."""

    in_stance: np.ndarray  # (4,) bool
    swing_start: np.ndarray  # (4,) [s]
    planned_foothold: np.ndarray  # (4, 3) chosen at lift-off, before the lean [m, world]
    liftoff: np.ndarray  # (4, 3) [m, world]
    foothold: np.ndarray  # (4, 3) [m, world]
    swinging: np.ndarray  # (4,) bool, out: in swing this tick
    elapsed: np.ndarray  # (4,) out: seconds into each swing
    acc: np.ndarray  # (4, 3) out: desired contact-point accelerations [m/s^2, world]


@jit
def swing_accelerations(legs, shape, contact_points, foot_jac, v):
    """The swing feet's desired contact-point accelerations `legs.acc` (4, 3) [m/s^2, world], zero on the other
    feet: the PD of controllers.gait.TrotGait.update around `swing_reference` (late touch-down: descending at
    `shape.touchdown_speed` below the foothold), at `legs.elapsed` seconds into each swing."""
    swinging, elapsed, liftoff, foothold, acc = legs.swinging, legs.elapsed, legs.liftoff, legs.foothold, legs.acc
    height, duration, touchdown_speed, kp, kd = shape.height, shape.duration, shape.touchdown_speed, shape.kp, shape.kd
    acc[:, :] = 0.0
    rate = 1.0 / duration
    span = 1.0 - 2.0 * shape.lift
    rate_h = 1.0 / (duration * span)
    ref_pos, ref_vel, ref_acc = np.empty(3), np.empty(3), np.empty(3)
    for leg in range(4):
        if not swinging[leg]:
            continue
        s = elapsed[leg] / duration
        if s <= 1.0:
            s = max(s, 0.0)
            b = 10 * s**3 - 15 * s**4 + 6 * s**5  # _blend and _bump of controllers.gait
            db = 30 * s**2 - 60 * s**3 + 30 * s**4
            ddb = 60 * s - 180 * s**2 + 120 * s**3
            h = 64 * s**3 * (1 - s) ** 3
            dh = 192 * s**2 * (1 - s) ** 2 * (1 - 2 * s)
            ddh = 192 * (2 * s * (1 - s) ** 2 * (1 - 2 * s) - 2 * s**2 * (1 - s) * (1 - 2 * s) - 2 * s**2 * (1 - s) ** 2)
            sh = min(max((s - shape.lift) / span, 0.0), 1.0)  # horizontal travel over [lift, 1 - lift]
            bh = 10 * sh**3 - 15 * sh**4 + 6 * sh**5
            dbh = 30 * sh**2 - 60 * sh**3 + 30 * sh**4
            ddbh = 60 * sh - 180 * sh**2 + 120 * sh**3
            vel_scale, acc_scale = db * rate, ddb * rate * rate
            vel_h, acc_h = dbh * rate_h, ddbh * rate_h * rate_h
            for i in range(2):
                d = foothold[leg, i] - liftoff[leg, i]
                ref_pos[i] = liftoff[leg, i] + d * bh
                ref_vel[i] = d * vel_h
                ref_acc[i] = d * acc_h
            d = foothold[leg, 2] - liftoff[leg, 2]
            ref_pos[2] = liftoff[leg, 2] + d * b
            ref_vel[2] = d * vel_scale
            ref_acc[2] = d * acc_scale
            ref_pos[2] += height * h
            ref_vel[2] += height * dh * rate
            ref_acc[2] += height * ddh * rate * rate
        else:
            ref_pos[:] = foothold[leg]
            ref_pos[2] -= touchdown_speed * (elapsed[leg] - duration)
            ref_vel[:] = 0.0
            ref_vel[2] = -touchdown_speed
            ref_acc[:] = 0.0
        for i in range(3):
            vel = 0.0
            row = 3 * leg + i
            for j in range(v.size):
                vel += foot_jac[row, j] * v[j]
            acc[leg, i] = ref_acc[i] + kp * (ref_pos[i] - contact_points[leg, i]) + kd * (ref_vel[i] - vel)

@jit
def gait_swings(legs, shape, t, touching, retarget, lean, contact_points, foot_jac, v):
    """controllers.gait.TrotGait.update's per-leg loop once the tick's lift-offs are done: each swing foot's
    foothold follows the lean (`retarget`), a swing foot that touched down past half its swing, or is late beyond
    `shape.max_delay`, stands (`legs.in_stance` is updated), and the others get their swing PD
    (`swing_accelerations`). Returns whether any foot swings (`legs.acc` is then filled)."""
    in_stance, swing_start, planned_foothold = legs.in_stance, legs.swing_start, legs.planned_foothold
    foothold = legs.foothold
    swinging, elapsed, duration, max_delay = legs.swinging, legs.elapsed, shape.duration, shape.max_delay
    any_swinging = False
    for leg in range(4):
        swinging[leg] = False
        if in_stance[leg]:
            continue
        if retarget:
            foothold[leg, 0] = planned_foothold[leg, 0] + lean[0]
            foothold[leg, 1] = planned_foothold[leg, 1] + lean[1]
        into_swing = t - swing_start[leg]
        s = into_swing / duration
        if (touching[leg] and s > 0.5) or (s > 1.0 and into_swing - duration > max_delay):
            in_stance[leg] = True
            continue
        swinging[leg], elapsed[leg], any_swinging = True, into_swing, True
    if any_swinging:
        swing_accelerations(legs, shape, contact_points, foot_jac, v)
    return any_swinging
