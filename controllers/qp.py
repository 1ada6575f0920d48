"""The QP of eq. 4: one small class per ingredient, and a pure function that stacks them.

Decision variables xi = [u_dot (nv); F (3 per foot, world frame); s (3 per swing foot)].
The first two parts, the "core" columns, never change size: a swing foot's force has
no column in the dynamics and torque rows and free bounds, so the regularisation makes
it zero. Only the slacks follow the contact pattern, so there is one problem (and one
solver set up once) per pattern, and at most the 16 patterns of four legs.

The foot rows are equalities J_i u_dot + Jdot_i u - s_i = a_i^des, with a slack s_i
on a swing foot (penalised in Q_r) and none on a stance foot (a_i^des = 0: the contact
point does not accelerate, eqs. 11-13). Minimising |s|^2 under J u_dot + Jdot u - a^des
= s has the optimum of the paper's -s <= r <= s with s penalised (eqs. 14-15, 27-28),
with half the rows.

Every ingredient fills preallocated arrays over the core columns in `update`; the
assembler `assemble` only multiplies and stacks.
"""

from __future__ import annotations

import numpy as np

from controllers.dynamics import RobotDynamics
from controllers.state import INDEX

INF = np.inf
_LIMIT_MARGIN = 0.05  # [rad] joint-limit bounds are always active this close to a limit


class VariableMap:
    """Column slices of the decision vector for a given number of swing feet."""

    nv = INDEX.nv
    n_feet = 4
    acc = slice(0, INDEX.nv)
    force = slice(INDEX.nv, INDEX.nv + 12)
    n_core = INDEX.nv + 12  # u_dot and the forces

    def __init__(self, n_swing: int = 0):
        self.n_swing = n_swing
        self.slack = slice(self.n_core, self.n_core + 3 * n_swing)
        self.n = self.n_core + 3 * n_swing


VARS = VariableMap()  # the all-stance layout; ingredients use its core columns


class ContactState:
    """Masks and the variable layout of one stance pattern (legs lf, lh, rf, rh), built once per pattern."""

    _cache: dict[tuple[bool, ...], "ContactState"] = {}

    def __init__(self, stance: tuple[bool, ...]):
        self.key = stance
        self.stance = np.array(stance, dtype=bool)  # (4,)
        self.force_mask = np.repeat(self.stance, 3).astype(float)  # (12,) 1 on stance-foot force rows
        self.stance_rows = np.repeat(self.stance, 3)  # (12,) bool
        self.vars = VariableMap(int(np.count_nonzero(~self.stance)))
        self.slack_columns = -np.eye(12)[:, ~self.stance_rows]  # (12, 3 n_swing): -s_i on swing-foot rows
        self.normal_on = np.repeat(self.stance, 3) & np.tile([False, False, True], 4)  # (12,) f_z of stance feet
        self.all_stance = bool(self.stance.all())

    def select_forces(self, rows: np.ndarray) -> np.ndarray:
        """Zero the rows of swing feet in a (12, k) block of foot-force coefficients (as is in full stance)."""
        return rows if self.all_stance else rows * self.force_mask[:, None]

    @classmethod
    def of(cls, stance) -> "ContactState":
        """The (cached) state of a stance pattern, e.g. (True, False, False, True)."""
        state = cls._cache.get(stance) if isinstance(stance, tuple) else None
        if state is None:
            key = tuple(bool(s) for s in stance)
            state = cls._cache.get(key) or cls._cache.setdefault(key, cls(key))
        return state


class LeastSquaresCost:
    """A weighted residual || A xi - b ||^2_W with preallocated A (m x n), b (m), w (m)."""

    def __init__(self, rows: int, weights):
        self.A = np.zeros((rows, VARS.n_core))
        self.b = np.zeros(rows)
        self.w = np.broadcast_to(np.asarray(weights, dtype=float), (rows,)).copy()
        self.w2 = 2.0 * self.w  # the weights as they enter the 1/2 x'Hx form


class BaseWrenchCost(LeastSquaresCost):
    """|| M_b^des xdd_b - F_b^d ||^2 + || I_b wdot_b - T_b^d ||^2 (inertia shaping of the base).

    The base's classical acceleration in the world is R (u_dot_lin + w x v_lin) and
    its angular acceleration R wdot (pinocchio's base velocities are in the body frame).
    """

    def __init__(self, linear_weight: float, angular_weight: float):
        super().__init__(6, np.r_[[linear_weight] * 3, [angular_weight] * 3])
        self._linear, self._angular = self.A[:3, INDEX.base_lin_v], self.A[3:, INDEX.base_ang_v]  # views

    def update(self, dyn: RobotDynamics, coriolis: np.ndarray, mass3, inertia3, force_des, torque_des):
        """mass3, inertia3: desired base mass [kg] and rotational inertia [kg m^2] per world axis (as (3, 1));
        coriolis: w x v_lin of the base in the body frame (the classical-acceleration term)."""
        r = dyn.base_rotation
        np.multiply(mass3, r, out=self._linear)
        np.multiply(inertia3, r, out=self._angular)
        self.b[:3] = force_des - self._linear @ coriolis
        self.b[3:] = torque_des


class ArmAccelerationCost(LeastSquaresCost):
    """|| qdd_a - qdd_a^d ||^2 with qdd_a^d of eq. 8, linear in u_dot.

    qdd_a^d = J^# (a_e^des - J_e,base u_dot_base - Jdot_e u) + N qdd_a^p, with the full
    floating-base EE Jacobian, so the base's own motion is compensated exactly (no
    measured base acceleration, no lag).
    """

    def __init__(self, weight: float):
        super().__init__(INDEX.arm_v.stop - INDEX.arm_v.start, weight)
        self.A[:, INDEX.arm_v] = np.eye(self.A.shape[0])

    def update(self, dyn: RobotDynamics, pinv: np.ndarray, ee_acc_des: np.ndarray, null_posture_acc: np.ndarray):
        self.A[:, INDEX.base_v] = pinv @ dyn.ee_jac[:, INDEX.base_v]
        self.b[:] = pinv @ (ee_acc_des - dyn.ee_drift) + null_posture_acc


class Regularization:
    """|| xi - xi_ref ||^2_{Q_r}: a diagonal on accelerations, forces and swing slacks.

    The forces are pulled towards a reference, the robot's weight shared evenly by the
    stance feet, not towards zero: a pull towards zero competes with carrying the
    weight and biases the base (1e-6 on newtons cost millimetres), while the
    reference only settles the internal forces that the tasks leave free, which
    would otherwise be set by solver tolerance.
    """

    def __init__(self, acceleration: float, force: float, swing_slack: float):
        self.diag = np.zeros(VARS.n_core)
        self.diag[VARS.acc] = acceleration
        self.diag[VARS.force] = force
        self.swing_slack = float(swing_slack)
        self.hessian = np.diag(2.0 * self.diag)  # its core block of H in the 1/2 x'Hx form
        self.gradient = np.zeros(VARS.n_core)  # its part of c: -2 Q_r xi_ref

    def set_force_reference(self, contact: ContactState, weight: float) -> None:
        """Reference forces: `weight` [N] shared by the stance feet, vertical, world frame."""
        reference = np.zeros(VARS.n_core)
        reference[VARS.force][contact.normal_on] = weight / max(np.count_nonzero(contact.stance), 1)
        self.gradient[:] = -2.0 * self.diag * reference


class DynamicsConsistency:
    """The 6 unactuated base rows of eq. 1 (eq. 10): M_b u_dot - J_st,b^T F = -h_b + J_e,b^T F_e."""

    def __init__(self):
        self.A = np.zeros((6, VARS.n_core))
        self.b = np.zeros(6)

    def update(self, dyn: RobotDynamics, contact: ContactState, ee_force: np.ndarray):
        self.A[:, VARS.acc] = dyn.mass_matrix[INDEX.base_v]
        self.A[:, VARS.force] = -contact.select_forces(dyn.foot_jac[:, INDEX.base_v]).T
        self.b[:] = -dyn.bias[INDEX.base_v] + dyn.ee_jac[:, INDEX.base_v].T @ ee_force


class FootTasks:
    """Stance feet do not accelerate (eqs. 11-13); swing feet follow a_sw^des up to a slack (eqs. 14-15, 27-28).

    The slack columns, -I on the swing feet's rows, are the contact state's `slack_columns`.
    """

    def __init__(self):
        self.A = np.zeros((3 * VARS.n_feet, VARS.n_core))
        self.b = np.zeros(3 * VARS.n_feet)

    def update(self, dyn: RobotDynamics, contact: ContactState, swing_acc_des: np.ndarray | None):
        self.A[:, VARS.acc] = dyn.foot_jac
        if swing_acc_des is None:
            np.negative(dyn.foot_drift, out=self.b)
        else:
            self.b[:] = np.where(contact.stance_rows, 0.0, swing_acc_des.ravel()) - dyn.foot_drift


class FrictionPyramids:
    """Square pyramids |f_x|, |f_y| <= mu f_z per stance foot (eq. 16); f_z in [f_min, f_max] as bounds."""

    def __init__(self, mu: float, f_min: float, f_max: float):
        self.mu, self.f_min, self.f_max = float(mu), float(f_min), float(f_max)
        self.G = np.zeros((4 * VARS.n_feet, VARS.n_core))
        faces = np.array([[1.0, 0.0, -mu], [-1.0, 0.0, -mu], [0.0, 1.0, -mu], [0.0, -1.0, -mu]])
        for i in range(VARS.n_feet):
            cols = slice(VARS.force.start + 3 * i, VARS.force.start + 3 * i + 3)
            self.G[4 * i : 4 * i + 4, cols] = faces
        self.lo = np.full(4 * VARS.n_feet, -INF)
        self.hi = np.zeros(4 * VARS.n_feet)
        self.force_lo = np.full(3 * VARS.n_feet, -INF)
        self.force_hi = np.full(3 * VARS.n_feet, INF)
        self._contact: ContactState | None = None

    def update(self, contact: ContactState):
        """Swing feet keep their pyramid rows (F = 0 satisfies them) so no row is ever unbounded on both sides."""
        if contact is self._contact:
            return  # bounds depend on the stance pattern only
        self._contact = contact
        self.force_lo[:] = np.where(contact.normal_on, self.f_min, -INF)
        self.force_hi[:] = np.where(contact.normal_on, self.f_max, INF)


class JointLimits:
    """Bounds on qdd that keep each joint within its speed limit and stop it at its position limits.

    Speed: MuJoCo integrates semi-implicitly, qd' = qd + dt qdd, so |qd'| <= qd_max is
    (-qd_max - qd) / dt <= qdd <= (qd_max - qd) / dt, every tick on every joint with a limit.
    `qd_max` is the hardware limit times a margin below 1, for what the QP's model does not
    predict (contact impulses, the one-tick-old force reading).

    Position (eq. 21): qdd_max = 2/dt^2 (q_max - q - dt qd) assumes q' = q + dt qd + dt^2 qdd / 2;
    for MuJoCo's q' = q + dt (qd + dt qdd) the same condition q' <= q_max gives the factor 1/dt^2
    (with 2 the joint overshoots by up to the remaining distance); we use the integrator's form.
    These bounds are ~1e6 and cost solver iterations while inactive, so one is kept only when the
    joint could reach its limit within `horizon` seconds at its current speed, or is within a
    small margin of it. Where the two disagree (a joint beyond its position limit by more than a
    tick at full speed) the speed limit wins: the joint returns at the speed the hardware allows.
    """

    def __init__(self, q_min: np.ndarray, q_max: np.ndarray, qd_max: np.ndarray | None, dt: float, horizon: float):
        self.q_min, self.q_max = np.asarray(q_min, float), np.asarray(q_max, float)
        self.dt, self.horizon = float(dt), float(horizon)
        limited = np.isfinite(self.q_min) & np.isfinite(self.q_max)
        if np.any(limited != (np.isfinite(self.q_min) | np.isfinite(self.q_max))):
            raise ValueError("a joint has one finite position limit: give both or neither")
        self.qd_max = None if qd_max is None else np.asarray(qd_max, float)
        if self.qd_max is not None and (self.qd_max.shape != self.q_min.shape or np.any(self.qd_max <= 0)):
            raise ValueError(f"speed limits must be {self.q_min.size} values > 0 [rad/s] (inf: none), got {self.qd_max}")
        lo, hi = np.where(limited, self.q_min, 0.0), np.where(limited, self.q_max, 0.0)
        self._centre = 0.5 * (lo + hi)
        self._free = np.where(limited, 0.5 * (hi - lo), INF) - _LIMIT_MARGIN  # half range - margin
        self.lo = np.full(INDEX.nv, -INF)
        self.hi = np.full(INDEX.nv, INF)
        self._joint_lo, self._joint_hi = self.lo[INDEX.joints_v], self.hi[INDEX.joints_v]  # views
        self._speed_limited = self.qd_max is not None and bool(np.isfinite(self.qd_max).any())
        self.position_active = False  # some position bound is finite this tick
        self._speed_lo, self._speed_hi = np.full(self.q_min.size, -INF), np.full(self.q_min.size, INF)  # kept for
        # the fallback when a position bound tightened them (see speed_bounds)

    def update(self, q_joints: np.ndarray, v_joints: np.ndarray):
        lo, hi, inv_dt = self._joint_lo, self._joint_hi, 1.0 / self.dt
        if self.qd_max is not None:
            np.subtract(-self.qd_max, v_joints, out=lo)
            lo *= inv_dt
            np.subtract(self.qd_max, v_joints, out=hi)
            hi *= inv_dt
        travel = np.abs(v_joints) * self.horizon  # [rad] coverable within the horizon
        # Near a limit iff the distance to the nearer one, half range - |q - centre|, is below travel + margin.
        self.position_active = bool((np.abs(q_joints - self._centre) + travel > self._free).any())
        if not self.position_active:
            if self.qd_max is None:
                lo[:], hi[:] = -INF, INF
            return
        reach = travel + _LIMIT_MARGIN
        room_lo, room_hi = q_joints - self.q_min, self.q_max - q_joints  # inf on continuous joints
        step = self.dt * v_joints
        dt2 = self.dt**2
        position_lo = np.where(room_lo < reach, (-room_lo - step) / dt2, -INF)
        position_hi = np.where(room_hi < reach, (room_hi - step) / dt2, INF)
        if self.qd_max is None:
            lo[:], hi[:] = position_lo, position_hi
            return
        np.copyto(self._speed_lo, lo)
        np.copyto(self._speed_hi, hi)
        np.maximum(lo, position_lo, out=lo)
        np.minimum(hi, position_hi, out=hi)
        np.minimum(lo, self._speed_hi, out=lo)  # the speed limit wins
        np.maximum(hi, self._speed_lo, out=hi)

    def speed_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) over u_dot of the speed bounds alone at the last update on which a position bound was
        active (the fallback without position bounds, which is tried only then)."""
        lo, hi = np.full(INDEX.nv, -INF), np.full(INDEX.nv, INF)
        lo[INDEX.joints_v], hi[INDEX.joints_v] = self._speed_lo, self._speed_hi
        return lo, hi

    @property
    def active(self) -> bool:
        """Any bound finite this tick."""
        return self._speed_limited or self.position_active


class TorqueLimits:
    """tau_min <= M_j u_dot + h_j - J_st,j^T F - J_e,j^T F_e <= tau_max (eq. 22)."""

    def __init__(self, tau_max: np.ndarray):
        self.tau_max = np.asarray(tau_max, dtype=float)
        n = self.tau_max.size
        self.G = np.zeros((n, VARS.n_core))
        self.lo = np.zeros(n)
        self.hi = np.zeros(n)
        self.offset = np.zeros(n)  # h_j - J_e,j^T F_e: the torque at xi = 0
        self._neg_tau_max = -self.tau_max

    def update(self, dyn: RobotDynamics, contact: ContactState, ee_force: np.ndarray):
        self.G[:, VARS.acc] = dyn.mass_matrix[INDEX.joints_v]
        self.G[:, VARS.force] = -contact.select_forces(dyn.foot_jac[:, INDEX.joints_v]).T
        np.subtract(dyn.bias[INDEX.joints_v], ee_force @ dyn.ee_jac[:, INDEX.joints_v], out=self.offset)
        np.subtract(self._neg_tau_max, self.offset, out=self.lo)
        np.subtract(self.tau_max, self.offset, out=self.hi)

    def torques(self, xi: np.ndarray) -> np.ndarray:
        """Joint torques of eq. 26 at a solution [N m]."""
        return self.G @ xi[: VARS.n_core] + self.offset


class QPProblem:
    """min 1/2 x'Hx + c'x  s.t.  A x = b,  g_lo <= G x <= g_hi,  x_lo <= x <= x_hi (dense, preallocated).

    Stored stacked, as DAQP takes it: `lower <= [x; C x] <= upper` with C = [G; A] and
    the equality rows last (lower = upper = b there). A, b, G, g_lo, g_hi, x_lo, x_hi
    are views into the stacked arrays, so filling them fills both forms without copies.
    """

    def __init__(self, n: int, n_eq: int, n_ineq: int):
        self.n, self.n_eq, self.n_ineq = n, n_eq, n_ineq
        self.H = np.zeros((n, n))
        self.c = np.zeros(n)
        self.C = np.zeros((n_ineq + n_eq, n))
        self.lower = np.zeros(n + n_ineq + n_eq)
        self.upper = np.zeros(n + n_ineq + n_eq)
        self.G, self.A = self.C[:n_ineq], self.C[n_ineq:]
        self.x_lo, self.x_hi = self.lower[:n], self.upper[:n]
        self.g_lo, self.g_hi = self.lower[n : n + n_ineq], self.upper[n : n + n_ineq]
        self.b = self.upper[n + n_ineq :]
        self._b_lower = self.lower[n + n_ineq :]

    @classmethod
    def empty(cls, n: int, n_eq: int, n_ineq: int) -> "QPProblem":
        return cls(n, n_eq, n_ineq)

    def sync_equalities(self) -> None:
        """Copy b into the lower bounds of the equality rows (call after filling b)."""
        self._b_lower[:] = self.b

    def copy(self) -> "QPProblem":
        out = QPProblem(self.n, self.n_eq, self.n_ineq)
        for name in ("H", "c", "C", "lower", "upper"):
            getattr(out, name)[:] = getattr(self, name)
        return out


def assemble(
    costs: list[LeastSquaresCost],
    regularization: Regularization,
    equalities: list,
    inequalities: list,
    bounds: list[tuple[slice, np.ndarray, np.ndarray]],
    contact: ContactState,
    out: QPProblem,
) -> QPProblem:
    """Stack the ingredients into `out`, a problem laid out for `contact` (overwritten, never reallocated).

    Costs become H = sum 2 A'WA + 2 diag(Q_r) and c = -sum 2 A'Wb (the 1/2 x'Hx form);
    ingredients fill the core columns, the contact state the slack columns of the foot rows.
    """
    core = slice(0, VARS.n_core)
    h = out.H[core, core]
    np.copyto(h, regularization.hessian)
    out.c[core] = regularization.gradient
    for cost in costs:
        weighted = cost.A.T * cost.w2
        h += weighted @ cost.A
        out.c[core] -= weighted @ cost.b
    row = 0
    for eq in equalities:
        m = eq.b.size
        out.A[row : row + m, core] = eq.A
        out.b[row : row + m] = eq.b
        if isinstance(eq, FootTasks):
            out.A[row : row + m, contact.vars.slack] = contact.slack_columns
        row += m
    row = 0
    for ineq in inequalities:
        m = ineq.lo.size
        out.G[row : row + m, core] = ineq.G
        out.g_lo[row : row + m] = ineq.lo
        out.g_hi[row : row + m] = ineq.hi
        row += m
    for cols, lo, hi in bounds:
        out.x_lo[cols] = lo
        out.x_hi[cols] = hi
    out.sync_equalities()
    return out


def problem_for(contact: ContactState, regularization: Regularization, n_eq: int, n_ineq: int) -> QPProblem:
    """A problem laid out for a contact pattern: the slack block of H and its free bounds are set once."""
    out = QPProblem(contact.vars.n, n_eq, n_ineq)
    slack = contact.vars.slack
    out.H[slack, slack] = 2.0 * regularization.swing_slack * np.eye(3 * contact.vars.n_swing)
    out.x_lo[slack], out.x_hi[slack] = -INF, INF
    return out
