"""The compiled hot path: numba kernels for the controller's per-tick numeric glue.

Each kernel fills preallocated arrays in place and is the compiled twin of a NumPy
method that stays the reference implementation (`hot_path: reference` in
configs/controller.yaml). Tests check the pairs equal: tests/controllers/test_kernels.py (log3, stacking,
dynamics), test_qp.py (every ingredient's rows against their formula on both paths, joint limits) and
tests/quadmanip_gym/test_hot_path.py (whole ticks on recorded closed-loop states).
Python calls a kernel once per ingredient, instead of ~130 small NumPy calls a tick.

Kernels are compiled on first use and cached on disk by numba (`cache=True`), so
only the first run on a machine pays the compile; `WholeBodyImpedanceController`
warms them when it is built. No fastmath: results equal NumPy's to rounding.
"""

from __future__ import annotations

import numba
import numpy as np

from controllers.state import INDEX

_jit = numba.njit(cache=True, nogil=True)

BASE_V = INDEX.base_v.stop  # 6: the unactuated rows and columns come first
ARM0, ARM1 = INDEX.arm_v.start, INDEX.arm_v.stop


@_jit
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


@_jit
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


@_jit
def _matvec(matrix, vector):
    """matrix @ vector by loops (BLAS calls cost more than the arithmetic at these sizes)."""
    out = np.zeros(matrix.shape[0])
    for i in range(matrix.shape[0]):
        for j in range(matrix.shape[1]):
            out[i] += matrix[i, j] * vector[j]
    return out


@_jit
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

    n_arm = ARM1 - ARM0
    jac_arm = np.empty((3, n_arm))
    for i in range(3):
        for j in range(n_arm):
            jac_arm[i, j] = ee_jac[i, ARM0 + j]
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
        posture[j] = settings[0] * (arm_posture[j] - q_arm[j]) - settings[1] * v[ARM0 + j]
    jac_posture = _matvec(jac_arm, posture)
    for j in range(n_arm):  # N qdd^p = qdd^p - J# (J qdd^p)
        null_posture = posture[j]
        for i in range(3):
            out[12 + 3 * j + i] = pinv_t[i, j]
            null_posture -= pinv_t[i, j] * jac_posture[i]
        out[12 + 3 * n_arm + j] = null_posture


@_jit
def contact_points(frame_jac, frame_acc, radius, foot_jac, foot_drift):
    """RobotDynamics' map of each foot frame's (6, nv) Jacobian and classical acceleration to its contact point,
    the sphere's lowest point (d = -r z): J_lin - [d]x J_ang and a_lin + alpha x d, into (3 n_feet, nv), (3 n_feet)."""
    for k in range(frame_jac.shape[0]):
        for j in range(frame_jac.shape[2]):
            foot_jac[3 * k, j] = frame_jac[k, 0, j] - radius * frame_jac[k, 4, j]
            foot_jac[3 * k + 1, j] = frame_jac[k, 1, j] + radius * frame_jac[k, 3, j]
            foot_jac[3 * k + 2, j] = frame_jac[k, 2, j]
        foot_drift[3 * k] = frame_acc[k, 0] - radius * frame_acc[k, 4]
        foot_drift[3 * k + 1] = frame_acc[k, 1] + radius * frame_acc[k, 3]
        foot_drift[3 * k + 2] = frame_acc[k, 2]


@_jit
def base_wrench_rows(base_rotation, mass3, inertia3, coriolis, force_des, torque_des, A, b):
    """BaseWrenchCost.update."""
    for i in range(3):
        for j in range(3):
            A[i, j] = mass3[i] * base_rotation[i, j]
            A[3 + i, 3 + j] = inertia3[i] * base_rotation[i, j]
    for i in range(3):
        b[i] = force_des[i] - (A[i, 0] * coriolis[0] + A[i, 1] * coriolis[1] + A[i, 2] * coriolis[2])
        b[3 + i] = torque_des[i]


@_jit
def arm_rows(pinv, ee_jac, ee_acc_des, ee_drift, null_posture_acc, A, b):
    """ArmAccelerationCost.update."""
    for r in range(pinv.shape[0]):
        for j in range(BASE_V):
            A[r, j] = pinv[r, 0] * ee_jac[0, j] + pinv[r, 1] * ee_jac[1, j] + pinv[r, 2] * ee_jac[2, j]
        b[r] = (pinv[r, 0] * (ee_acc_des[0] - ee_drift[0]) + pinv[r, 1] * (ee_acc_des[1] - ee_drift[1])
                + pinv[r, 2] * (ee_acc_des[2] - ee_drift[2])) + null_posture_acc[r]


@_jit
def base_dynamics_rows(mass_matrix, bias, foot_jac, ee_jac, ee_force, stance_rows, force_columns, A, b):
    """DynamicsConsistency.update."""
    nv = mass_matrix.shape[1]
    for i in range(BASE_V):
        for j in range(nv):
            A[i, j] = mass_matrix[i, j]
        b[i] = -bias[i] + ee_jac[0, i] * ee_force[0] + ee_jac[1, i] * ee_force[1] + ee_jac[2, i] * ee_force[2]
        for k in range(stance_rows.size):
            A[i, force_columns[k]] = -foot_jac[stance_rows[k], i]


@_jit
def foot_rows(foot_jac, foot_drift, swing_acc_des, stance_row_mask, A, b):
    """FootTasks.update (the slack columns are set once per pattern)."""
    nv = foot_jac.shape[1]
    for i in range(foot_jac.shape[0]):
        for j in range(nv):
            A[i, j] = foot_jac[i, j]
        b[i] = (0.0 if stance_row_mask[i] else swing_acc_des[i]) - foot_drift[i]


@_jit
def torque_rows(mass_matrix, bias, foot_jac, ee_jac, ee_force, stance_rows, force_columns, tau_max, G, lo, hi, offset):
    """TorqueLimits.update."""
    nv = mass_matrix.shape[1]
    for r in range(G.shape[0]):
        i = BASE_V + r
        for j in range(nv):
            G[r, j] = mass_matrix[i, j]
        for k in range(stance_rows.size):
            G[r, force_columns[k]] = -foot_jac[stance_rows[k], i]
        offset[r] = bias[i] - (ee_force[0] * ee_jac[0, i] + ee_force[1] * ee_jac[1, i] + ee_force[2] * ee_jac[2, i])
        lo[r] = -tau_max[r] - offset[r]
        hi[r] = tau_max[r] - offset[r]


@_jit
def joint_limit_bounds(q, v, limits, dt, horizon, margin, lo, hi, speed_lo, speed_hi):
    """JointLimits.limit; limits: rows q_min, q_max, qd_max (inf: no speed limit), the range's centre and its
    half width less the margin. Returns position_active."""
    q_min, q_max, qd_max, centre, free = limits[0], limits[1], limits[2], limits[3], limits[4]
    n = q.size
    for i in range(n):
        lo[i] = (-qd_max[i] - v[i]) / dt
        hi[i] = (qd_max[i] - v[i]) / dt
    active = False
    for i in range(n):
        if abs(q[i] - centre[i]) + abs(v[i]) * horizon > free[i]:
            active = True
            break
    if not active:
        return False
    for i in range(n):
        speed_lo[i], speed_hi[i] = lo[i], hi[i]
        reach = abs(v[i]) * horizon + margin
        step = dt * v[i]
        room_lo, room_hi = q[i] - q_min[i], q_max[i] - q[i]
        if room_lo < reach:
            lo[i] = max(lo[i], (-room_lo - step) / (dt * dt))
        if room_hi < reach:
            hi[i] = min(hi[i], (room_hi - step) / (dt * dt))
        lo[i] = min(lo[i], speed_hi[i])  # the speed limit wins
        hi[i] = max(hi[i], speed_lo[i])
    return True


@_jit
def gram(H0, c0, A, w2, b, H, c):
    """H = H0 + A' diag(w2) A and c = c0 - A' diag(w2) b over each row's nonzeros only (the costs' stacking)."""
    n = H.shape[0]
    H[:, :] = H0
    c[:] = c0
    nonzero = np.empty(n, dtype=np.int64)
    for k in range(A.shape[0]):
        m = 0
        for i in range(n):
            if A[k, i] != 0.0:
                nonzero[m] = i
                m += 1
        for p in range(m):
            i = nonzero[p]
            wa = w2[k] * A[k, i]
            c[i] -= wa * b[k]
            for r in range(p, m):
                j = nonzero[r]
                H[i, j] += wa * A[k, j]
    for i in range(n):
        for j in range(i + 1, n):
            H[j, i] = H[i, j]


@_jit
def solution_outputs(x, G, offset, tau_max, saturation, stance_rows, force_columns, base_rotation, base_mass,
                     coriolis, torques, forces, applied):
    """The controller's outputs at a solution: joint torques of eq. 26 (clipped to tau_max), ground forces
    (zero on swing feet) and M_b^des xdd_b; returns whether a torque reached `saturation`."""
    saturated = False
    for r in range(G.shape[0]):
        total = offset[r]
        for j in range(G.shape[1]):
            total += G[r, j] * x[j]
        if abs(total) >= saturation[r]:
            saturated = True
        torques[r] = total
    if saturated:
        for r in range(G.shape[0]):
            torques[r] = min(max(torques[r], -tau_max[r]), tau_max[r])
    forces[:] = 0.0
    for k in range(stance_rows.size):
        forces[stance_rows[k]] = x[force_columns[k]]
    for i in range(3):
        applied[i] = base_mass[i] * (base_rotation[i, 0] * (x[0] + coriolis[0]) + base_rotation[i, 1] * (x[1] + coriolis[1])
                                     + base_rotation[i, 2] * (x[2] + coriolis[2]))
    return saturated


@_jit
def swing_accelerations(swinging, elapsed, liftoff, foothold, height, duration, touchdown_speed, kp, kd, foot_pos,
                        foot_jac, v, acc):
    """The swing feet's desired contact-point accelerations (4, 3) [m/s^2, world], zero on the other feet: the
    PD of controllers.gait.TrotGait.update around `swing_reference` (late touch-down: descending at
    `touchdown_speed` below the foothold), at `elapsed` seconds into each swing."""
    acc[:, :] = 0.0
    rate = 1.0 / duration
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
            vel_scale, acc_scale = db * rate, ddb * rate * rate
            for i in range(3):
                d = foothold[leg, i] - liftoff[leg, i]
                ref_pos[i] = liftoff[leg, i] + d * b
                ref_vel[i] = d * vel_scale
                ref_acc[i] = d * acc_scale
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
            acc[leg, i] = ref_acc[i] + kp * (ref_pos[i] - foot_pos[leg, i]) + kd * (ref_vel[i] - vel)
