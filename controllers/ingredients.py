"""The QP's ingredients (eqs. 5-22): the base wrench and arm costs, the regularisation, the base
dynamics, the feet's tasks, friction and torque limits (joint limits: controllers.joint_limits). Each follows controllers.qp's protocol
(`rows`, `setup`, `update`, optionally `update_compiled`, its numba twin in controllers.kernels.qp_rows).
"""

from __future__ import annotations

import numpy as np

from controllers.kernels import qp_rows
from controllers.qp import INF, Ingredient, Rows
from controllers.state import BASE_ANG_V, BASE_LIN_V, BASE_V, JOINTS_V


class BaseWrenchCost(Ingredient):
    """|| M_b^des xdd_b - F_b^d ||^2 + || I_b wdot_b - T_b^d ||^2 (inertia shaping of the base).

    The base's classical acceleration in the world is R (u_dot_lin + w x v_lin) and
    its angular acceleration R wdot (pinocchio's base velocities are in the body frame).
    `mass` and `inertia` [kg, kg m^2] per world axis are set by the controller.
    """

    def __init__(self, linear_weight: float, angular_weight: float):
        self.weights = np.r_[[linear_weight] * 3, [angular_weight] * 3]
        self.mass, self.inertia = np.ones(3), np.ones(3)

    def rows(self, layout):
        return Rows(cost=6)

    def setup(self, layout, block):
        block.w[:] = self.weights

    def update(self, tick, layout, block):
        r = tick.dyn.base_rotation
        linear = self.mass[:, None] * r
        block.A[:3, BASE_LIN_V] = linear
        block.A[3:, BASE_ANG_V] = self.inertia[:, None] * r
        block.b[:3] = tick.force_des - linear @ tick.coriolis
        block.b[3:] = tick.torque_des

    def update_compiled(self, tick, layout, block):
        qp_rows.base_wrench_rows(tick.dyn.base_rotation, self.mass, self.inertia, tick.coriolis, tick.force_des,
                                 tick.torque_des, block.A, block.b)


class ArmAccelerationCost(Ingredient):
    """|| qdd_a - qdd_a^d ||^2 with qdd_a^d of eq. 8, linear in u_dot.

    qdd_a^d = J^# (a_e^des - J_e,base u_dot_base - Jdot_e u) + N qdd_a^p, with the full
    floating-base EE Jacobian, so the base's own motion is compensated exactly (no
    measured base acceleration, no lag).
    """

    def __init__(self, weight: float, arm_v: slice):
        self.weight, self.arm_v = float(weight), arm_v  # arm_v: the arm's slice of u (controllers.state.IndexMap)

    def rows(self, layout):
        return Rows(cost=self.arm_v.stop - self.arm_v.start)

    def setup(self, layout, block):
        block.w[:] = self.weight
        block.A[:, self.arm_v] = np.eye(block.A.shape[0])

    def update(self, tick, layout, block):
        dyn = tick.dyn
        block.A[:, BASE_V] = tick.pinv @ dyn.ee_jac[:, BASE_V]
        block.b[:] = tick.pinv @ (tick.ee_acc_des - dyn.ee_drift) + tick.null_posture_acc

    def update_compiled(self, tick, layout, block):
        dyn = tick.dyn
        qp_rows.arm_rows(tick.pinv, dyn.ee_jac, tick.ee_acc_des, dyn.ee_drift, tick.null_posture_acc, block.A, block.b)


class Regularization(Ingredient):
    """|| xi - xi_ref ||^2_{Q_r}: a diagonal on accelerations, forces and swing slacks (static).

    The forces are pulled towards a reference, the robot's weight shared evenly by the
    stance feet, not towards zero: a pull towards zero competes with carrying the
    weight and biases the base (1e-6 on newtons cost millimetres), while the
    reference only settles the internal forces that the tasks leave free, which
    would otherwise be set by solver tolerance. A swing foot's force (full form only) goes to zero.
    """

    static = True

    def __init__(self, acceleration: float, force: float, swing_slack: float, weight: float):
        self.acceleration, self.force, self.swing_slack = float(acceleration), float(force), float(swing_slack)
        self.weight = float(weight)  # [N]

    def rows(self, layout):
        return Rows(cost=layout.n)

    def setup(self, layout, block):
        block.A[:] = np.eye(layout.n)
        block.w[layout.acc], block.w[layout.force], block.w[layout.slack] = self.acceleration, self.force, self.swing_slack
        block.b[layout.normal_columns] = self.weight / max(len(layout.stance_feet), 1)


class DynamicsConsistency(Ingredient):
    """The 6 unactuated base rows of eq. 1 (eq. 10): M_b u_dot - J_st,b^T F = -h_b + J_e,b^T F_e."""

    def rows(self, layout):
        return Rows(equality=6)

    def update(self, tick, layout, block):
        dyn = tick.dyn
        block.eq_A[:, layout.acc] = dyn.mass_matrix[BASE_V]
        block.eq_A[:, layout.stance_force_columns] = -dyn.foot_jac[layout.stance_rows][:, BASE_V].T
        block.eq_b[:] = -dyn.bias[BASE_V] + dyn.ee_jac[:, BASE_V].T @ tick.ee_force

    def update_compiled(self, tick, layout, block):
        dyn = tick.dyn
        qp_rows.base_dynamics_rows(dyn.mass_matrix, dyn.bias, dyn.foot_jac, dyn.ee_jac, tick.ee_force,
                                   layout.stance_rows, layout.stance_force_columns, block.eq_A, block.eq_b)


class FootTasks(Ingredient):
    """Stance feet do not accelerate (eqs. 11-13); swing feet follow a_sw^des up to a slack (eqs. 14-15, 27-28)."""

    def rows(self, layout):
        return Rows(equality=3 * layout.n_feet)

    def setup(self, layout, block):
        swing_rows = np.flatnonzero(~layout.stance_row_mask)
        block.eq_A[swing_rows, layout.slack] = -np.eye(swing_rows.size)  # -s_i on the swing feet's rows

    def update(self, tick, layout, block):
        dyn = tick.dyn
        block.eq_A[:, layout.acc] = dyn.foot_jac
        block.eq_b[:] = np.where(layout.stance_row_mask, 0.0, tick.swing_acc_des) - dyn.foot_drift

    def update_compiled(self, tick, layout, block):
        dyn = tick.dyn
        qp_rows.foot_rows(dyn.foot_jac, dyn.foot_drift, tick.swing_acc_des, layout.stance_row_mask, block.eq_A, block.eq_b)


class FrictionPyramids(Ingredient):
    """Square pyramids |f_x|, |f_y| <= mu f_z per foot with a force column (eq. 16); f_z in [f_min, f_max] on
    stance feet as bounds (static)."""

    static = True
    faces = np.array([[1.0, 0.0, -1.0], [-1.0, 0.0, -1.0], [0.0, 1.0, -1.0], [0.0, -1.0, -1.0]])  # x mu on z

    def __init__(self, mu: float, f_min: float, f_max: float):
        self.mu, self.f_min, self.f_max = float(mu), float(f_min), float(f_max)
        self.normal: np.ndarray | None = None  # the ground's normal (None: the world's z, a flat floor)

    def set_normal(self, normal: np.ndarray | None) -> None:
        """Pyramids about this unit normal [world] from the next `setup` on, inscribed in the cone of mu: |f.t_i| <=
        mu / sqrt(2) f.n for two tangents t_i (t_1 the world's x projected on the ground), so that no corner asks for
        more than mu (the flat floor's pyramid, |f_x|, |f_y| <= mu f_z, reaches sqrt(2) mu at its corners); f_z keeps
        its bounds (on slopes up to 15 deg, f.n >= 0.97 f_z). None: the flat floor's pyramid."""
        self.normal = None if normal is None else np.asarray(normal, dtype=float).copy()

    def rows(self, layout):
        return Rows(inequality=4 * len(layout.force_feet), bounds=True)

    def _faces(self) -> np.ndarray:
        if self.normal is None:
            return self.faces * np.array([1.0, 1.0, self.mu])
        n = self.normal
        t1 = np.array([1.0, 0.0, 0.0]) - n[0] * n
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        return np.array([t1, -t1, t2, -t2]) - self.mu / np.sqrt(2.0) * n

    def setup(self, layout, block):
        faces = self._faces()
        for k in range(len(layout.force_feet)):
            block.G[4 * k : 4 * k + 4, layout.force.start + 3 * k : layout.force.start + 3 * k + 3] = faces
        block.g_lo[:], block.g_hi[:] = -INF, 0.0
        block.lo[layout.normal_columns], block.hi[layout.normal_columns] = self.f_min, self.f_max


class TorqueLimits(Ingredient):
    """tau_min <= M_j u_dot + h_j - J_st,j^T F - J_e,j^T F_e <= tau_max (eq. 22)."""

    def __init__(self, tau_max: np.ndarray):
        self.tau_max = np.asarray(tau_max, dtype=float)
        self.offset = np.zeros(self.tau_max.size)  # h_j - J_e,j^T F_e: the torque at xi = 0
        self._neg_tau_max = -self.tau_max

    def rows(self, layout):
        return Rows(inequality=self.tau_max.size)

    def update(self, tick, layout, block):
        dyn, G = tick.dyn, block.G
        G[:, layout.acc] = dyn.mass_matrix[JOINTS_V]
        G[:, layout.stance_force_columns] = -dyn.foot_jac[layout.stance_rows][:, JOINTS_V].T
        np.subtract(dyn.bias[JOINTS_V], tick.ee_force @ dyn.ee_jac[:, JOINTS_V], out=self.offset)
        np.subtract(self._neg_tau_max, self.offset, out=block.g_lo)
        np.subtract(self.tau_max, self.offset, out=block.g_hi)

    def update_compiled(self, tick, layout, block):
        dyn = tick.dyn
        qp_rows.torque_rows(dyn.mass_matrix, dyn.bias, dyn.foot_jac, dyn.ee_jac, tick.ee_force, layout.stance_rows,
                            layout.stance_force_columns, self.tau_max, block.G, block.g_lo, block.g_hi, self.offset)
