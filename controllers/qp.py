"""The QP of eq. 4: one small class per ingredient, and a pure function that stacks them.

Decision variables xi = [u_dot (nv); F (3 per foot, world frame); e (3 per foot)].
The sizes never change with the contact state, so the solver can be set up once:

* a swing foot's force has no column in the dynamics and torque rows and free
  bounds, so the regularisation makes it zero;
* the foot rows are equalities J_i u_dot + Jdot_i u - sigma_i e_i = a_i^des with
  sigma_i = 1 on a swing foot (e_i is its slack, penalised in Q_r) and 0 on a stance
  foot (a_i^des = 0: the contact point does not accelerate). Minimising |e|^2 under
  J u_dot + Jdot u - a^des = e is the same optimum as the paper's -s <= r <= s with s
  penalised (eqs. 27-28), with half the rows.

Every ingredient fills preallocated arrays in `update` and exposes them; the
assembler `assemble` only multiplies and stacks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.dynamics import RobotDynamics, cross
from controllers.state import INDEX

INF = np.inf
_LIMIT_MARGIN = 0.05  # [rad] joint-limit bounds are always active this close to a limit


@dataclass(frozen=True)
class VariableMap:
    """Column slices of the decision vector."""

    nv: int = INDEX.nv
    n_feet: int = 4

    @property
    def acc(self) -> slice:
        return slice(0, self.nv)

    @property
    def force(self) -> slice:
        return slice(self.nv, self.nv + 3 * self.n_feet)

    @property
    def slack(self) -> slice:
        return slice(self.nv + 3 * self.n_feet, self.nv + 6 * self.n_feet)

    @property
    def n(self) -> int:
        return self.nv + 6 * self.n_feet


VARS = VariableMap()


class ContactState:
    """Masks of one stance pattern, built once per pattern (legs lf, lh, rf, rh)."""

    _cache: dict[tuple[bool, ...], "ContactState"] = {}

    def __init__(self, stance: tuple[bool, ...]):
        self.stance = np.array(stance, dtype=bool)  # (4,)
        self.force_mask = np.repeat(self.stance, 3).astype(float)  # (12,) 1 on stance-foot force rows
        self.stance_rows = np.repeat(self.stance, 3)  # (12,) bool
        self.slack_columns = -np.diag(1.0 - self.force_mask)  # -sigma_i on swing-foot rows
        self.friction_hi = np.where(np.repeat(self.stance, 4), 0.0, INF)  # (16,) pyramid faces off on swing feet

    @classmethod
    def of(cls, stance) -> "ContactState":
        """The (cached) state of a stance pattern, e.g. (True, False, False, True)."""
        key = tuple(bool(s) for s in stance)
        if key not in cls._cache:
            cls._cache[key] = cls(key)
        return cls._cache[key]


class LeastSquaresCost:
    """A weighted residual || A xi - b ||^2_W with preallocated A (m x n), b (m), w (m)."""

    def __init__(self, rows: int, weights):
        self.A = np.zeros((rows, VARS.n))
        self.b = np.zeros(rows)
        self.w = np.broadcast_to(np.asarray(weights, dtype=float), (rows,)).copy()


class BaseWrenchCost(LeastSquaresCost):
    """|| M_b^des xdd_b - F_b^d ||^2 + || I_b wdot_b - T_b^d ||^2 (inertia shaping of the base).

    The base's classical acceleration in the world is R (u_dot_lin + w x v_lin) and
    its angular acceleration R wdot (pinocchio's base velocities are in the body frame).
    """

    def __init__(self, linear_weight: float, angular_weight: float):
        super().__init__(6, np.r_[[linear_weight] * 3, [angular_weight] * 3])

    def update(self, dyn: RobotDynamics, v: np.ndarray, mass3, inertia3, force_des, torque_des):
        """mass3, inertia3: desired base mass [kg] and rotational inertia [kg m^2] per world axis."""
        r = dyn.base_rotation
        self.A[:3, INDEX.base_lin_v] = mass3[:, None] * r
        self.A[3:, INDEX.base_ang_v] = inertia3[:, None] * r
        self.b[:3] = force_des - mass3 * (r @ cross(v[3:6], v[:3]))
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
    """|| xi ||^2_{Q_r}: a diagonal on accelerations, forces and slacks."""

    def __init__(self, acceleration: float, force: float, swing_slack: float):
        self.diag = np.zeros(VARS.n)
        self.diag[VARS.acc] = acceleration
        self.diag[VARS.force] = force
        self.diag[VARS.slack] = swing_slack


class DynamicsConsistency:
    """The 6 unactuated base rows of eq. 1 (eq. 10): M_b u_dot - J_st,b^T F = -h_b + J_e,b^T F_e."""

    def __init__(self):
        self.A = np.zeros((6, VARS.n))
        self.b = np.zeros(6)

    def update(self, dyn: RobotDynamics, contact: ContactState, ee_force: np.ndarray):
        self.A[:, VARS.acc] = dyn.mass_matrix[INDEX.base_v]
        self.A[:, VARS.force] = -(dyn.foot_jac[:, INDEX.base_v] * contact.force_mask[:, None]).T
        self.b[:] = -dyn.bias[INDEX.base_v] + dyn.ee_jac[:, INDEX.base_v].T @ ee_force


class FootTasks:
    """Stance feet do not accelerate (eqs. 11-13); swing feet follow a_sw^des up to a slack (eqs. 14-15, 27-28)."""

    def __init__(self):
        self.A = np.zeros((3 * VARS.n_feet, VARS.n))
        self.b = np.zeros(3 * VARS.n_feet)

    def update(self, dyn: RobotDynamics, contact: ContactState, swing_acc_des: np.ndarray | None):
        self.A[:, VARS.acc] = dyn.foot_jac
        self.A[:, VARS.slack] = contact.slack_columns
        if swing_acc_des is None:
            np.negative(dyn.foot_drift, out=self.b)
        else:
            self.b[:] = np.where(contact.stance_rows, 0.0, swing_acc_des.ravel()) - dyn.foot_drift


class FrictionPyramids:
    """Square pyramids |f_x|, |f_y| <= mu f_z per stance foot (eq. 16); f_z in [f_min, f_max] as bounds."""

    def __init__(self, mu: float, f_min: float, f_max: float):
        self.mu, self.f_min, self.f_max = float(mu), float(f_min), float(f_max)
        self.G = np.zeros((4 * VARS.n_feet, VARS.n))
        faces = np.array([[1.0, 0.0, -mu], [-1.0, 0.0, -mu], [0.0, 1.0, -mu], [0.0, -1.0, -mu]])
        for i in range(VARS.n_feet):
            cols = slice(VARS.force.start + 3 * i, VARS.force.start + 3 * i + 3)
            self.G[4 * i : 4 * i + 4, cols] = faces
        self.lo = np.full(4 * VARS.n_feet, -INF)
        self.hi = np.zeros(4 * VARS.n_feet)
        self.force_lo = np.full(3 * VARS.n_feet, -INF)
        self.force_hi = np.full(3 * VARS.n_feet, INF)

    def update(self, contact: ContactState):
        self.hi[:] = contact.friction_hi
        self.force_lo[2::3] = np.where(contact.stance, self.f_min, -INF)
        self.force_hi[2::3] = np.where(contact.stance, self.f_max, INF)


class JointAccelerationLimits:
    """qdd bounds that stop each joint at its position limit within one period (eq. 21), only where reachable.

    Eq. 21, qdd_max = 2/dt^2 (q_max - q - dt qd), assumes q' = q + dt qd + dt^2 qdd / 2.
    MuJoCo integrates semi-implicitly, q' = q + dt (qd + dt qdd), for which the same
    condition q' <= q_max gives the factor 1/dt^2 (with 2 the joint overshoots by up to
    the remaining distance); we use the integrator's form. The bounds are ~1e6 and cost
    solver iterations while inactive, so one is kept only when the joint could reach its
    limit within `horizon` seconds at its current speed, or is within a small margin of it.
    """

    def __init__(self, q_min: np.ndarray, q_max: np.ndarray, dt: float, horizon: float):
        self.q_min, self.q_max = np.asarray(q_min, float), np.asarray(q_max, float)
        self.dt, self.horizon = float(dt), float(horizon)
        self.limited = np.isfinite(self.q_min) & np.isfinite(self.q_max)
        self.lo = np.full(INDEX.nv, -INF)
        self.hi = np.full(INDEX.nv, INF)

    def update(self, q_joints: np.ndarray, v_joints: np.ndarray):
        dt = self.dt
        lo = (self.q_min - q_joints - dt * v_joints) / dt**2
        hi = (self.q_max - q_joints - dt * v_joints) / dt**2
        reach = np.abs(v_joints) * self.horizon + _LIMIT_MARGIN  # [rad] coverable within the horizon
        near_lo = self.limited & (q_joints - self.q_min < reach)
        near_hi = self.limited & (self.q_max - q_joints < reach)
        self.lo[INDEX.joints_v] = np.where(near_lo, lo, -INF)
        self.hi[INDEX.joints_v] = np.where(near_hi, hi, INF)


class TorqueLimits:
    """tau_min <= M_j u_dot + h_j - J_st,j^T F - J_e,j^T F_e <= tau_max (eq. 22)."""

    def __init__(self, tau_max: np.ndarray):
        self.tau_max = np.asarray(tau_max, dtype=float)
        n = self.tau_max.size
        self.G = np.zeros((n, VARS.n))
        self.lo = np.zeros(n)
        self.hi = np.zeros(n)
        self.offset = np.zeros(n)  # h_j - J_e,j^T F_e: the torque at xi = 0

    def update(self, dyn: RobotDynamics, contact: ContactState, ee_force: np.ndarray):
        self.G[:, VARS.acc] = dyn.mass_matrix[INDEX.joints_v]
        self.G[:, VARS.force] = -(dyn.foot_jac[:, INDEX.joints_v] * contact.force_mask[:, None]).T
        self.offset[:] = dyn.bias[INDEX.joints_v] - dyn.ee_jac[:, INDEX.joints_v].T @ ee_force
        self.lo[:] = -self.tau_max - self.offset
        self.hi[:] = self.tau_max - self.offset

    def torques(self, xi: np.ndarray) -> np.ndarray:
        """Joint torques of eq. 26 at a solution [N m]."""
        return self.G @ xi + self.offset


@dataclass
class QPProblem:
    """min 1/2 x'Hx + c'x  s.t.  A x = b,  g_lo <= G x <= g_hi,  x_lo <= x <= x_hi (dense, preallocated)."""

    H: np.ndarray
    c: np.ndarray
    A: np.ndarray
    b: np.ndarray
    G: np.ndarray
    g_lo: np.ndarray
    g_hi: np.ndarray
    x_lo: np.ndarray
    x_hi: np.ndarray

    @classmethod
    def empty(cls, n: int, n_eq: int, n_ineq: int) -> "QPProblem":
        z = np.zeros
        return cls(z((n, n)), z(n), z((n_eq, n)), z(n_eq), z((n_ineq, n)), z(n_ineq), z(n_ineq), z(n), z(n))


def assemble(
    costs: list[LeastSquaresCost],
    regularization: Regularization,
    equalities: list,
    inequalities: list,
    bounds: list[tuple[slice, np.ndarray, np.ndarray]],
    out: QPProblem,
) -> QPProblem:
    """Stack the ingredients into `out` (its arrays are overwritten, never reallocated).

    Costs become H = sum 2 A'WA + 2 diag(Q_r) and c = -sum 2 A'Wb (the 1/2 x'Hx form).
    """
    np.copyto(out.H, 0.0)
    out.H.flat[:: out.H.shape[0] + 1] = 2.0 * regularization.diag
    out.c[:] = 0.0
    for cost in costs:
        weighted = cost.A.T * (2.0 * cost.w)
        out.H += weighted @ cost.A
        out.c -= weighted @ cost.b
    row = 0
    for eq in equalities:
        m = eq.b.size
        out.A[row : row + m] = eq.A
        out.b[row : row + m] = eq.b
        row += m
    row = 0
    for ineq in inequalities:
        m = ineq.lo.size
        out.G[row : row + m] = ineq.G
        out.g_lo[row : row + m] = ineq.lo
        out.g_hi[row : row + m] = ineq.hi
        row += m
    for cols, lo, hi in bounds:
        out.x_lo[cols] = lo
        out.x_hi[cols] = hi
    return out
