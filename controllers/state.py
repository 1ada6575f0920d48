"""State conventions between MuJoCo (qpos, qvel) and pinocchio (q, v), in one place.

Both models come from the same generated MJCF, so joints are in the same order:
base (free joint), legs lf, lh, rf, rh x (haa, hfe, kfe), arm joints 1-7.
Two things differ:

* the base quaternion: MuJoCo stores (w, x, y, z), pinocchio (x, y, z, w);
* the base velocity: MuJoCo's free joint has [linear in world; angular in body],
  pinocchio's free-flyer [linear in body; angular in body], so
  v[:3] = R^T qvel[:3] with R the base orientation (body to world).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

LEGS = ("lf", "lh", "rf", "rh")
ARM_DOF = 7


class IndexMap:
    """Named slices into q/qpos (configuration) and v/qvel/u (velocity) of the HyQ + Gen3 model."""

    nq = 7 + 3 * len(LEGS) + ARM_DOF
    nv = 6 + 3 * len(LEGS) + ARM_DOF
    base_pos_q = slice(0, 3)
    base_quat_q = slice(3, 7)
    legs_q = slice(7, 19)
    arm_q = slice(19, 26)
    joints_q = slice(7, 26)
    base_v = slice(0, 6)
    base_lin_v = slice(0, 3)
    base_ang_v = slice(3, 6)
    legs_v = slice(6, 18)
    arm_v = slice(18, 25)
    joints_v = slice(6, 25)  # the actuated DoF, in actuator (ctrl) order


INDEX = IndexMap()


def quat_wxyz_to_matrix(quat_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion (w, x, y, z), normalised first (pinocchio's conversion).

    The project's one rotation helper off the hot path; the simulator's per-tick conversion of its own
    state stays MuJoCo's in-place `mju_quat2Mat` (quadmanip_gym.sim.simulation), which is cheaper per call.
    """
    w, x, y, z = np.asarray(quat_wxyz, dtype=float)
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


def matrix_to_quat_wxyz(rotation: np.ndarray) -> list[float]:
    """Quaternion (w, x, y, z) of a rotation matrix (pinocchio's conversion): MuJoCo's order."""
    x, y, z, w = pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs()
    return [float(w), float(x), float(y), float(z)]


def yaw_angle(rotation: np.ndarray) -> float:
    """Heading [rad] of a rotation matrix: the angle of its x axis in the world's horizontal plane."""
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


def yaw_matrix(yaw: float) -> np.ndarray:
    """The rotation by `yaw` [rad] about the world's z axis."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def mujoco_to_pinocchio(
    qpos: np.ndarray, qvel: np.ndarray, base_rotation: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) of MuJoCo -> (q, v) of pinocchio.

    `base_rotation` (body to world) may be passed when the caller has it already.
    """
    q = qpos.copy()
    q[3:6], q[6] = qpos[4:7], qpos[3]
    v = qvel.copy()
    rotation = quat_wxyz_to_matrix(qpos[3:7]) if base_rotation is None else base_rotation
    v[:3] = rotation.T.dot(qvel[:3])
    return q, v


def pinocchio_to_mujoco(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) of pinocchio -> (qpos, qvel) of MuJoCo."""
    qpos = np.array(q, dtype=float)
    qpos[3:7] = q[[6, 3, 4, 5]]
    qvel = np.array(v, dtype=float)
    qvel[:3] = quat_wxyz_to_matrix(qpos[3:7]) @ v[:3]
    return qpos, qvel
