"""Rigid-body quantities the controller needs each tick, from one pinocchio pass.

Velocities follow pinocchio's convention (controllers.state): u = [base linear
(body frame); base angular (body frame); leg joints; arm joints] (controllers.state.IndexMap). Point
Jacobians and drifts are LOCAL_WORLD_ALIGNED: J u is the world-frame velocity of
the point and `drift` = Jdot u its classical (world) acceleration at zero u_dot.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from controllers.kernels import motion as motion_kernels
from controllers.params import JointFriction
from controllers.state import RobotLayout


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors, in Python floats (np.cross's call overhead dominates at this size)."""
    (a0, a1, a2), (b0, b1, b2) = a.tolist(), b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


class RobotDynamics:
    """M(q), h(q, u), foot and EE kinematics of the pinocchio model, refreshed by `update`.

    Sphere feet roll: the point that does not slip is the sphere's lowest point,
    foot centre + d with d = -r z (world). Its velocity is v_c + w x d, so its
    Jacobian is J_lin - [d]x J_ang, and since d stays fixed in the world while the
    sphere rolls its acceleration is a_c + alpha x d (no centripetal term).

    Args:
        model: pinocchio model parsed from the generated MJCF.
        layout: its joint layout, foot and EE frames and foot radius.
        compiled: compute the feet's and the EE's points with one kernel (motion_kernels.frame_points) from
            pinocchio's joint Jacobians and joint motions, filling preallocated arrays in place; otherwise with
            pinocchio's frame functions and NumPy (the reference implementation).
    """

    def __init__(self, model: pin.Model, layout: RobotLayout, compiled: bool = False):
        if layout.index.nv != model.nv:
            raise ValueError(f"the layout's {layout.index} does not fit a model with nv {model.nv}")
        self.model, self.index = model, layout.index
        self.data = data = model.createData()
        self.foot_radius = float(layout.foot_radius)
        self.ee_frame = model.getFrameId(layout.ee_frame)
        self.foot_frames = [model.getFrameId(f) for f in layout.foot_frames]
        nv, nf = model.nv, len(self.foot_frames)
        # Live views into pinocchio's data (its arrays are allocated once; every pass refreshes them in place).
        self.mass_matrix = data.M  # M(q), full symmetric
        self.bias = data.nle  # h(q, u): Coriolis, centrifugal, gravity and joint damping [N, N m]
        self.base_rotation, self.base_pos = data.oMi[1].rotation, data.oMi[1].translation  # base to world
        self.com = data.com[0]  # centre of mass [m, world] (computeAllTerms fills it)
        self._damping = model.damping.copy() if np.any(model.damping) else None  # viscous [N m s/rad]
        self._friction = None  # (c, b, velocity scale) per v entry: the joint friction h includes (`set_friction`)
        self.foot_jac = np.zeros((3 * nf, nv))  # contact points, world-aligned
        self.foot_drift = np.zeros(3 * nf)
        self.ee_jac = np.zeros((3, nv))
        self.ee_drift = np.zeros(3)
        self.compiled = compiled
        self._points = self._points_numba if compiled else self._points_numpy  # the path, chosen once
        if compiled:  # motion_kernels.frame_points reads each frame's parent joint straight from pinocchio's data
            frames = [*self.foot_frames, self.ee_frame]
            joints = [model.frames[f].parentJoint for f in frames]
            self._views = tuple(tuple(view(j) for j in joints) for view in (
                lambda j: data.oMi[j].rotation, lambda j: data.oMi[j].translation,
                lambda j: data.v[j].vector, lambda j: data.a[j].vector))
            self._offsets = np.array([model.frames[f].placement.translation for f in frames])  # in the joint frame
            self._support = np.zeros((len(frames), nv), dtype=np.bool_)
            for k, joint in enumerate(joints):
                for j in model.supports[joint][1:]:  # the joints from the base out to this one
                    self._support[k, model.joints[j].idx_v : model.joints[j].idx_v + model.joints[j].nv] = True
            self._contact_points = np.zeros((nf, 3))
            self.ee_pos = np.zeros(3)
        else:
            self.ee_pos = data.oMf[self.ee_frame].translation
        self.set_ground_normal(None)

    def set_ground_normal(self, normal: np.ndarray | None) -> None:
        """The feet touch ground with this unit normal [world] (None: the flat floor's z) from the next update on:
        a sphere rests on a plane at d = -r n from its centre (on a tilted plane not its lowest point)."""
        n = np.array([0.0, 0.0, 1.0]) if normal is None else np.asarray(normal, dtype=float)
        self._offset = d = -self.foot_radius * n  # [m, world] a foot's contact point from its centre
        # (3, 6) map from a foot centre's [linear; angular] motion to its contact point's linear motion:
        # [I, -[d]x], i.e. v_lin + w x d (the NumPy path's).
        self._to_contact = np.array([[1.0, 0, 0, 0, d[2], -d[1]], [0, 1.0, 0, -d[2], 0, d[0]],
                                     [0, 0, 1.0, d[1], -d[0], 0]])

    def set_friction(self, friction: JointFriction | None) -> None:
        """Include this joint friction in h from the next update on (None: none)."""
        self._friction = None
        if friction is not None:
            index, coulomb, viscous = self.index, np.zeros(self.model.nv), np.zeros(self.model.nv)
            coulomb[index.legs_v], viscous[index.legs_v] = friction.legs_coulomb_nm, friction.legs_viscous_nms
            coulomb[index.arm_v], viscous[index.arm_v] = friction.arm_coulomb_nm, friction.arm_viscous_nms
            if coulomb.any() or viscous.any():
                self._friction = (coulomb, viscous, friction.velocity_scale)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Recompute everything at (q, v) in one computeAllTerms pass."""
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, v)  # also leaves data.a at zero u_dot (the drifts)
        if self._damping is not None:  # nle leaves out the joints' viscous damping, which MuJoCo applies
            self.bias += self._damping * v
        if self._friction is not None:
            coulomb, viscous, scale = self._friction
            self.bias += coulomb * np.tanh(v / scale) + viscous * v
        self._points(model, data)

    def _points_numba(self, model: pin.Model, data: pin.Data) -> None:
        """The feet's and the EE's points in one kernel (the twin of `_points_numpy`)."""
        rotations, translations, velocities, accelerations = self._views
        motion_kernels.frame_points(data.J, rotations, translations, velocities, accelerations, self._offsets,
                                    self._support, self._offset, self.foot_jac, self.foot_drift,
                                    self._contact_points, self.ee_jac, self.ee_drift, self.ee_pos)

    def _points_numpy(self, model: pin.Model, data: pin.Data) -> None:
        """The feet's contact-point Jacobians and drifts, the EE's Jacobian and drift (pinocchio, the reference)."""
        pin.updateFramePlacements(model, data)
        world = pin.LOCAL_WORLD_ALIGNED
        jac = np.array([pin.getFrameJacobian(model, data, f, world) for f in self.foot_frames])  # (4, 6, nv)
        acc = np.array([pin.getFrameClassicalAcceleration(model, data, f, world).vector for f in self.foot_frames])
        self.foot_jac = (self._to_contact @ jac).reshape(-1, model.nv)  # J_lin - [d]x J_ang per foot
        self.foot_drift = (acc @ self._to_contact.T).reshape(-1)  # a_lin + alpha x d per foot
        self.ee_jac = np.ascontiguousarray(pin.getFrameJacobian(model, data, self.ee_frame, world)[:3])
        self.ee_drift = pin.getFrameClassicalAcceleration(model, data, self.ee_frame, world).linear

    def contact_point(self, leg: int) -> np.ndarray:
        """Contact point of one foot [m, world] at the last update: the sphere's bottom (on a tilted ground: where
        it touches, `set_ground_normal`)."""
        if self.compiled:
            return self._contact_points[leg].copy()
        return self.data.oMf[self.foot_frames[leg]].translation + self._offset

    @property
    def contact_points(self) -> np.ndarray:
        """(4, 3) contact points (sphere bottoms) [m, world] at the last update (computed on demand)."""
        return np.array([self.contact_point(leg) for leg in range(len(self.foot_frames))])

    @property
    def contact_points_view(self) -> np.ndarray:
        """(4, 3) contact points [m, world] at the last update: the compiled path's own buffer (read, do not keep)."""
        return self._contact_points if self.compiled else self.contact_points

    def base_world_velocity(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(linear, angular) base velocity [m/s, rad/s] in the world frame."""
        return self.base_rotation @ v[:3], self.base_rotation @ v[3:6]
