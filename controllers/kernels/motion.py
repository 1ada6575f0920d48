"""The motion kernels: the template's references with log3 and the damped pseudo-inverse (twin:
controllers.references.TemplateReferences), the feet's and the EE's point kinematics (twin:
controllers.dynamics)."""

from __future__ import annotations

import numpy as np

from controllers.kernels import jit


@jit
def log3(rotation):
    """The rotation vector of a rotation matrix (pinocchio's log3), theta in [0, pi]."""
    trace = rotation[0, 0] + rotation[1, 1] + rotation[2, 2]
    cos_theta = min(max(0.5 * (trace - 1.0), -1.0), 1.0)
    out = np.empty(3)  # vee(R - R^T) = 2 sin(theta) a
    out[0] = rotation[2, 1] - rotation[1, 2]
    out[1] = rotation[0, 2] - rotation[2, 0]
    out[2] = rotation[1, 0] - rotation[0, 1]
    theta = np.arctan2(0.5 * np.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2), cos_theta)  # accurate near 0 and pi
    if theta < 1e-4:  # theta / (2 sin theta) = 1/2 + theta^2 / 12 + O(theta^4)
        out *= 0.5 + theta * theta / 12.0
    elif np.pi - theta < 1e-4:  # near pi the skew part vanishes: R + R^T = 2 cos I + 2 (1 - cos) a a^T
        k = 0
        for i in range(1, 3):
            if rotation[i, i] > rotation[k, k]:
                k = i
        axis_k = np.sqrt(max((rotation[k, k] - cos_theta) / (1.0 - cos_theta), 0.0))
        if out[k] < 0.0:  # the skew part's sign still tells the axis from its opposite below pi
            axis_k = -axis_k
        skew = out.copy()
        for i in range(3):
            axis = axis_k if i == k else (rotation[i, k] + rotation[k, i]) / (2.0 * (1.0 - cos_theta) * axis_k)
            out[i] = theta * axis
        if skew[0] * out[0] + skew[1] * out[1] + skew[2] * out[2] < 0.0:
            out *= -1.0
    else:
        out *= theta / (2.0 * np.sin(theta))
    return out

@jit
def _solve_spd3(matrix, rhs):
    """matrix^-1 rhs for a 3x3 symmetric positive definite matrix, by Cholesky (rhs: 3 x k)."""
    l00 = np.sqrt(matrix[0, 0])
    l10 = matrix[1, 0] / l00
    l20 = matrix[2, 0] / l00
    l11 = np.sqrt(matrix[1, 1] - l10 * l10)
    l21 = (matrix[2, 1] - l20 * l10) / l11
    l22 = np.sqrt(matrix[2, 2] - l20 * l20 - l21 * l21)
    out = np.empty_like(rhs)
    for k in range(rhs.shape[1]):
        y0 = rhs[0, k] / l00
        y1 = (rhs[1, k] - l10 * y0) / l11
        y2 = (rhs[2, k] - l20 * y0 - l21 * y1) / l22
        out[2, k] = y2 / l22
        out[1, k] = (y1 - l21 * out[2, k]) / l11
        out[0, k] = (y0 - l10 * out[1, k] - l20 * out[2, k]) / l00
    return out

@jit
def _matvec(matrix, vector):
    """matrix @ vector by loops (BLAS calls cost more than the arithmetic at these sizes)."""
    out = np.zeros(matrix.shape[0])
    for i in range(matrix.shape[0]):
        for j in range(matrix.shape[1]):
            out[i] += matrix[i, j] * vector[j]
    return out

@jit
def references(v, q_arm, base_pos, base_rotation, ee_pos, ee_jac, arm_mass_matrix, anchor, base_rotation_des,
               arm_posture, gains, settings, ee_force, out):
    """The template's references (eqs. 5-9); twin of the controller's NumPy stage.

    anchor: rows x_b^d, xd_b^d, x_be^d, and the template base's position and velocity [m, m/s, world]; gains:
    rows K_b, D_b, K_e, D_e, M_e, K_r, D_r per world axis; settings: posture K_p, D_p, largest pinv damping,
    manipulability threshold, 1 if kinematic, 1 if the EE spring is anchored to the template's base.
    out: F_b^d (3), T_b^d (3), a_e^des (3), w x v_lin (3), J# (7 x 3, row-major), N qdd_a^p (7).
    """
    base_vel = _matvec(base_rotation, v[0:3])
    base_omega = _matvec(base_rotation, v[3:6])
    ee_vel = _matvec(ee_jac, v)
    template_anchor = settings[5] > 0.5
    for i in range(3):
        spring_base_pos = anchor[3, i] if template_anchor else base_pos[i]
        spring_base_vel = anchor[4, i] if template_anchor else base_vel[i]
        offset_err = (ee_pos[i] - spring_base_pos) - anchor[2, i]
        spring = gains[2, i] * offset_err + gains[3, i] * (ee_vel[i] - spring_base_vel)
        out[i] = gains[0, i] * (anchor[0, i] - base_pos[i]) + gains[1, i] * (anchor[1, i] - base_vel[i]) + spring
        out[6 + i] = (ee_force[i] - spring) / gains[4, i]
    error_rotation = np.zeros((3, 3))  # R^d R^T
    for i in range(3):
        for j in range(3):
            for k in range(3):
                error_rotation[i, j] += base_rotation_des[i, k] * base_rotation[j, k]
    rot_err = log3(error_rotation)
    for i in range(3):
        out[3 + i] = gains[5, i] * rot_err[i] - gains[6, i] * base_omega[i]
    out[9] = v[4] * v[2] - v[5] * v[1]
    out[10] = v[5] * v[0] - v[3] * v[2]
    out[11] = v[3] * v[1] - v[4] * v[0]

    n_arm = q_arm.shape[0]
    arm0 = v.shape[0] - n_arm  # the arm's joints come last in v (controllers.state.IndexMap)
    jac_arm = np.empty((3, n_arm))
    for i in range(3):
        for j in range(n_arm):
            jac_arm[i, j] = ee_jac[i, arm0 + j]
    if settings[4] > 0.5:  # W = I: J# = J^T (J J^T + l^2 I)^-1
        weighted_t = jac_arm.copy()  # (W^-1 J^T)^T
    else:  # W = M_a
        weighted_t = np.linalg.solve(np.ascontiguousarray(arm_mass_matrix), np.ascontiguousarray(jac_arm.T)).T.copy()
    gram3 = np.zeros((3, 3))
    jjt = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for k in range(n_arm):
                gram3[i, j] += jac_arm[i, k] * weighted_t[j, k]
                jjt[i, j] += jac_arm[i, k] * jac_arm[j, k]
    det = (jjt[0, 0] * (jjt[1, 1] * jjt[2, 2] - jjt[1, 2] * jjt[2, 1])
           - jjt[0, 1] * (jjt[1, 0] * jjt[2, 2] - jjt[1, 2] * jjt[2, 0])
           + jjt[0, 2] * (jjt[1, 0] * jjt[2, 1] - jjt[1, 1] * jjt[2, 0]))
    ratio = min(np.sqrt(max(det, 0.0)) / settings[3], 1.0)
    damping2 = (settings[2] * (1.0 - ratio)) ** 2
    for i in range(3):
        gram3[i, i] += damping2
    pinv_t = _solve_spd3(gram3, weighted_t)  # (3, 7)
    posture = np.empty(n_arm)
    for j in range(n_arm):
        posture[j] = settings[0] * (arm_posture[j] - q_arm[j]) - settings[1] * v[arm0 + j]
    jac_posture = _matvec(jac_arm, posture)
    for j in range(n_arm):  # N qdd^p = qdd^p - J# (J qdd^p)
        null_posture = posture[j]
        for i in range(3):
            out[12 + 3 * j + i] = pinv_t[i, j]
            null_posture -= pinv_t[i, j] * jac_posture[i]
        out[12 + 3 * n_arm + j] = null_posture

@jit
def _point_motion(rotation, translation, velocity, acceleration, offset, point):
    """A point fixed `offset` (joint frame) from a joint's origin: its world position into point[0:3], its
    classical acceleration at zero u_dot into point[3:6] and the joint's angular one into point[6:9] (world
    axes). velocity and acceleration are the joint's spatial motion in its own frame, [linear; angular].
    Classical: a + alpha x r + w x (v + w x r), then rotated to the world."""
    w0, w1, w2 = velocity[3], velocity[4], velocity[5]
    r0, r1, r2 = offset[0], offset[1], offset[2]
    v0 = velocity[0] + w1 * r2 - w2 * r1  # v + w x r
    v1 = velocity[1] + w2 * r0 - w0 * r2
    v2 = velocity[2] + w0 * r1 - w1 * r0
    al0, al1, al2 = acceleration[3], acceleration[4], acceleration[5]
    a0 = acceleration[0] + al1 * r2 - al2 * r1 + w1 * v2 - w2 * v1
    a1 = acceleration[1] + al2 * r0 - al0 * r2 + w2 * v0 - w0 * v2
    a2 = acceleration[2] + al0 * r1 - al1 * r0 + w0 * v1 - w1 * v0
    for i in range(3):
        point[i] = translation[i] + rotation[i, 0] * r0 + rotation[i, 1] * r1 + rotation[i, 2] * r2
        point[3 + i] = rotation[i, 0] * a0 + rotation[i, 1] * a1 + rotation[i, 2] * a2
        point[6 + i] = rotation[i, 0] * al0 + rotation[i, 1] * al1 + rotation[i, 2] * al2

@jit
def frame_points(joint_jac, rotations, translations, velocities, accelerations, offsets, support, contact_offset,
                 foot_jac, foot_drift, contact_points, ee_jac, ee_drift, ee_pos):
    """RobotDynamics' point kinematics from one pinocchio pass (the compiled twin of its getFrameJacobian /
    getFrameClassicalAcceleration calls): frames 0-3 are the feet, mapped to their contact points (frame + d with
    d = contact_offset: -r z, the sphere's lowest point, or -r n on a ground of normal n; J_lin - [d]x J_ang,
    a + alpha x d), frame 4 the EE.

    joint_jac is pinocchio's data.J (world, at the origin); a frame's LOCAL_WORLD_ALIGNED linear Jacobian at
    world point p is J_lin + J_ang x p on the columns that support its joint (`support`, frames x nv).
    The per-frame tuples are live views of each frame's parent joint in data.oMi, data.v and data.a."""
    point = np.empty(9)
    n_feet = contact_points.shape[0]
    for k in range(n_feet + 1):
        _point_motion(rotations[k], translations[k], velocities[k], accelerations[k], offsets[k], point)
        p0, p1, p2 = point[0], point[1], point[2]
        if k < n_feet:  # the contact point, where the sphere touches the ground
            d0, d1, d2 = contact_offset[0], contact_offset[1], contact_offset[2]
            p0, p1, p2 = p0 + d0, p1 + d1, p2 + d2
            contact_points[k, 0], contact_points[k, 1], contact_points[k, 2] = p0, p1, p2
            foot_drift[3 * k] = point[3] + point[7] * d2 - point[8] * d1
            foot_drift[3 * k + 1] = point[4] + point[8] * d0 - point[6] * d2
            foot_drift[3 * k + 2] = point[5] + point[6] * d1 - point[7] * d0
            jac, row = foot_jac, 3 * k
        else:
            for i in range(3):
                ee_pos[i] = point[i]
                ee_drift[i] = point[3 + i]
            jac, row = ee_jac, 0
        for j in range(joint_jac.shape[1]):
            if support[k, j]:
                x0, x1, x2 = joint_jac[3, j], joint_jac[4, j], joint_jac[5, j]
                jac[row, j] = joint_jac[0, j] + x1 * p2 - x2 * p1
                jac[row + 1, j] = joint_jac[1, j] + x2 * p0 - x0 * p2
                jac[row + 2, j] = joint_jac[2, j] + x0 * p1 - x1 * p0
            else:
                jac[row, j] = jac[row + 1, j] = jac[row + 2, j] = 0.0
