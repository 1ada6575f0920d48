"""The whole-body impedance controller (NOTES.md sections 3-4): references, QP, torques.

Each tick: refresh the dynamics at (q, v); compute the desired base wrench (eqs.
5-6) and the EE's desired acceleration from the template (eq. 8, with the full
floating-base EE Jacobian); update the QP ingredients; solve; return the joint
torques of eq. 26. A failed solve falls back to a second solver with more
regularisation, then to the same without the joint position-limit bounds (speed bounds
kept), then without any joint bounds, then to holding the previous torques; every
fallback is reported.
"""

from __future__ import annotations

from time import perf_counter
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

from controllers.dynamics import RobotDynamics, cross
from controllers.params import ControllerParams, ImpedanceParams
from controllers.qp import (
    VARS,
    ArmAccelerationCost,
    BaseWrenchCost,
    ContactState,
    DynamicsConsistency,
    FootTasks,
    FrictionPyramids,
    JointLimits,
    QPProblem,
    Regularization,
    TorqueLimits,
    assemble,
    problem_for,
)
from controllers.solver import SolveResult, make_solver
from controllers.state import INDEX

ALL_STANCE = (True, True, True, True)
_EYE3 = np.eye(3)
_EYE7 = np.eye(INDEX.arm_v.stop - INDEX.arm_v.start)


def det3(matrix: np.ndarray) -> float:
    """Determinant of a 3x3 matrix (np.linalg.det's call overhead dominates at this size)."""
    (a, b, c), (d, e, f), (g, h, i) = matrix.tolist()
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


class TickTiming(NamedTuple):
    """Wall time of one tick's stages [us]."""

    dynamics: float
    assembly: float  # references, ingredients and stacking
    solve: float
    torques: float


class ControlOutput(NamedTuple):
    """What one tick produced."""

    torques: np.ndarray  # [N m], actuated joints in ctrl order
    solve: SolveResult  # the solve whose solution was used (or the last failed one)
    fallback: str  # "" (primary solver), "regularized", "position_limits_relaxed" (speed bounds kept),
    # "joint_limits_relaxed" (position and speed bounds dropped), or "held" (previous torques reused)
    base_force_desired: np.ndarray  # F_b^d of eq. 5 [N, world]
    base_force_applied: np.ndarray  # M_b^des xdd_b at the QP optimum [N, world]
    ground_forces: np.ndarray  # (4, 3) [N, world], zero on swing feet
    torque_saturated: bool  # a torque reached its limit (within 0.1 %)
    timing: TickTiming


class ImpedanceReference(NamedTuple):
    """Where the template is anchored: desired base position/velocity and EE offset from the base (world)."""

    base_pos: np.ndarray  # x_b^d [m]
    base_vel: np.ndarray  # xd_b^d [m/s]
    ee_offset: np.ndarray  # x_be^d [m]
    base_rotation: np.ndarray  # desired base orientation (base to world)
    arm_posture: np.ndarray  # q_a^d of eq. 9 [rad]


class WholeBodyImpedanceController:
    """Renders the double mass-spring-damper template on the robot by solving one QP per tick.

    Args:
        model: pinocchio model of HyQ + Gen3 (from the generated MJCF).
        foot_radius: foot sphere radius [m].
        params: controller settings (weights, gains, limits, solver).
        impedance: the template's masses, stiffnesses and dampings.
        torque_limits: symmetric torque limit per actuated joint [N m], ctrl order.
    """

    def __init__(
        self,
        model: pin.Model,
        foot_radius: float,
        params: ControllerParams,
        impedance: ImpedanceParams,
        torque_limits: np.ndarray,
    ):
        self.params = params
        self.dyn = RobotDynamics(model, foot_radius)
        w = params.weights
        self.base_cost = BaseWrenchCost(w.base_linear, w.base_angular)
        self.arm_cost = ArmAccelerationCost(w.arm)
        self.regularization = Regularization(w.acceleration, w.force, w.swing_slack)
        self.weight = float(pin.computeTotalMass(model) * np.linalg.norm(model.gravity.linear))  # [N]
        self._force_reference_for: ContactState | None = None
        self.dynamics = DynamicsConsistency()
        self.feet = FootTasks()
        self.friction = FrictionPyramids(params.friction_coefficient, params.min_normal_force, params.max_normal_force)
        q_lo = model.lowerPositionLimit[INDEX.joints_q]
        q_hi = model.upperPositionLimit[INDEX.joints_q]
        unlimited = (q_lo <= -1e10) | (q_hi >= 1e10) | (q_lo >= q_hi)
        speed = params.speed_limit_margin * model.velocityLimit[INDEX.joints_v] if params.joint_speed_limits else None
        self.joint_limits = JointLimits(
            np.where(unlimited, -np.inf, q_lo), np.where(unlimited, np.inf, q_hi), speed,
            params.control_period, params.joint_limit_horizon,
        )
        self.torque_limits = TorqueLimits(torque_limits)
        self._saturation = 0.999 * self.torque_limits.tau_max  # a torque this close to its limit counts as a hit
        self._kr, self._dr = np.asarray(params.orientation_stiffness), np.asarray(params.orientation_damping)
        self._kinematic_pinv = params.arm_pseudo_inverse == "kinematic"
        # One problem and one pair of solvers per contact pattern, made on first use (PIQP is set up once each).
        self._per_pattern: dict[tuple, tuple[QPProblem, object, object]] = {}
        self.problem: QPProblem | None = None  # the problem of the last tick
        make_solver(params.solver), make_solver(params.fallback_solver)  # fail now on an unknown solver name
        self.set_impedance(impedance)
        self.reference: ImpedanceReference | None = None
        self.base_inertia = np.ones((3, 1))  # per world axis (a column, as the base cost takes it)
        self._last_torques = np.zeros(INDEX.nv - 6)
        self._dynamics_us = 0.0

    def set_impedance(self, impedance: ImpedanceParams) -> None:
        """Change the rendered template (masses, stiffnesses, dampings)."""
        self.impedance = impedance
        self._mb, self._kb, self._db = (np.asarray(x) for x in (impedance.base_mass, impedance.base_stiffness, impedance.base_damping))
        self._mb_column = np.broadcast_to(self._mb, (3,)).reshape(3, 1)  # per world axis, as the base cost takes it
        self._me, self._ke, self._de = (np.asarray(x) for x in (impedance.ee_mass, impedance.ee_stiffness, impedance.ee_damping))

    def reset(self, q: np.ndarray, v: np.ndarray) -> ImpedanceReference:
        """Anchor the template at the current state and hold the current torques as the fallback.

        The base's rotational inertia in the cost is the robot's composite rotational
        inertia about its centre of mass at this posture (diagonal, world axes).
        """
        self.dyn.update(q, v)
        model, data = self.dyn.model, self.dyn.data
        pin.ccrba(model, data, q, v)
        self.base_inertia = np.diag(data.Ig.inertia).reshape(3, 1).copy()
        self.reference = ImpedanceReference(
            base_pos=self.dyn.base_pos.copy(),
            base_vel=np.zeros(3),
            ee_offset=self.dyn.ee_pos - self.dyn.base_pos,
            base_rotation=self.dyn.base_rotation.copy(),
            arm_posture=q[INDEX.arm_q].copy(),
        )
        self._last_torques = self.dyn.bias[INDEX.joints_v].copy()
        return self.reference

    def refresh(self, q: np.ndarray, v: np.ndarray) -> None:
        """Recompute the rigid-body quantities at (q, v) (timed as the tick's dynamics stage)."""
        t0 = perf_counter()
        self.dyn.update(q, v)
        self._dynamics_us = 1e6 * (perf_counter() - t0)

    def move_reference(self, base_pos: np.ndarray, base_vel: np.ndarray) -> None:
        """Move the base template's anchor (a commanded walk): x_b^d and xd_b^d [m, m/s, world]."""
        self.reference = self.reference._replace(base_pos=np.asarray(base_pos, float), base_vel=np.asarray(base_vel, float))

    def compute(
        self,
        q: np.ndarray,
        v: np.ndarray,
        ee_force: np.ndarray,
        stance: tuple[bool, ...] = ALL_STANCE,
        swing_acc_des: np.ndarray | None = None,
        refresh: bool = True,
    ) -> ControlOutput:
        """One control tick.

        Args:
            q, v: pinocchio configuration and velocity.
            ee_force: measured external force at the EE [N, world].
            stance: (4,) bool, legs lf, lh, rf, rh in stance.
            swing_acc_des: (4, 3) desired contact-point accelerations of swing feet [m/s^2, world].
            refresh: recompute the dynamics at (q, v); False when `refresh(q, v)` was called this tick already.
        """
        if self.reference is None:
            raise RuntimeError("call reset(q, v) before compute()")
        dyn, ref, p = self.dyn, self.reference, self.params
        if refresh:
            self.refresh(q, v)
        t1 = perf_counter()
        contact = ContactState.of(stance)

        # Template references (world frame).
        base_vel, base_omega = dyn.base_world_velocity(v)
        ee_vel = dyn.ee_jac @ v
        offset_err = (dyn.ee_pos - dyn.base_pos) - ref.ee_offset  # x_be - x_be^d
        offset_vel = ee_vel - base_vel  # xd_be - xd_be^d (the desired offset is constant)
        spring_e = self._ke * offset_err + self._de * offset_vel  # the EE spring's pull on the base
        force_des = self._kb * (ref.base_pos - dyn.base_pos) + self._db * (ref.base_vel - base_vel) + spring_e
        rot_err = pin.log3(ref.base_rotation @ dyn.base_rotation.T)
        torque_des = self._kr * rot_err - self._dr * base_omega
        ee_acc_des = (ee_force - spring_e) / self._me

        # Damped pseudo-inverse of the arm's EE Jacobian (world frame) in the configured joint metric W:
        # J# = W^-1 J^T (J W^-1 J^T + l^2 I)^-1, and the posture's null-space projector N = I - J# J.
        jac_arm = dyn.ee_jac[:, INDEX.arm_v]
        pinv = self._arm_pseudo_inverse(jac_arm)
        null = _EYE7 - pinv @ jac_arm
        posture_acc = p.posture_stiffness * (ref.arm_posture - q[INDEX.arm_q]) - p.posture_damping * v[INDEX.arm_v]

        coriolis = cross(v[3:6], v[:3])  # base w x v_lin (body frame), used twice below
        self.base_cost.update(dyn, coriolis, self._mb_column, self.base_inertia, force_des, torque_des)
        self.arm_cost.update(dyn, pinv, ee_acc_des, null @ posture_acc)
        self.dynamics.update(dyn, contact, ee_force)
        self.feet.update(dyn, contact, swing_acc_des)
        self.friction.update(contact)
        self.joint_limits.update(q[INDEX.joints_q], v[INDEX.joints_v])
        self.torque_limits.update(dyn, contact, ee_force)
        if contact is not self._force_reference_for:
            self.regularization.set_force_reference(contact, self.weight)
            self._force_reference_for = contact
        problem, solver, fallback_solver = self._pattern(contact)
        assemble(
            [self.base_cost, self.arm_cost],
            self.regularization,
            [self.dynamics, self.feet],
            [self.friction, self.torque_limits],
            [
                (VARS.acc, self.joint_limits.lo, self.joint_limits.hi),
                (VARS.force, self.friction.force_lo, self.friction.force_hi),
            ],
            contact,
            problem,
        )
        self.problem = problem
        t2 = perf_counter()
        result, fallback = self._solve(problem, solver, fallback_solver)
        t3 = perf_counter()
        if result.ok:
            torques = self.torque_limits.torques(result.x)
            forces = (result.x[VARS.force] * contact.force_mask).reshape(4, 3)
            acc_lin = dyn.base_rotation @ (result.x[INDEX.base_lin_v] + coriolis)
            applied = self._mb * acc_lin
        else:
            torques, forces, applied = self._last_torques.copy(), np.zeros((4, 3)), np.full(3, np.nan)
        limit = self.torque_limits.tau_max
        saturated = bool((np.abs(torques) >= self._saturation).any())
        if saturated:
            torques = np.clip(torques, -limit, limit)
        self._last_torques = torques
        t4 = perf_counter()
        timing = TickTiming(self._dynamics_us, 1e6 * (t2 - t1), 1e6 * (t3 - t2), 1e6 * (t4 - t3))
        return ControlOutput(torques, result, fallback, force_des, applied, forces, saturated, timing)

    def _arm_pseudo_inverse(self, jac_arm: np.ndarray) -> np.ndarray:
        """J# of the arm's EE Jacobian in the configured metric, damped near singularities (7 x 3)."""
        p = self.params
        manipulability = np.sqrt(max(det3(jac_arm @ jac_arm.T), 0.0))
        ratio = min(manipulability / p.manipulability_threshold, 1.0)
        damping2 = (p.pinv_damping * (1.0 - ratio)) ** 2
        if self._kinematic_pinv:  # W = I
            return dposv(jac_arm @ jac_arm.T + damping2 * _EYE3, jac_arm)[1].T
        minv_jt = dposv(self.dyn.mass_matrix[INDEX.arm_v, INDEX.arm_v], jac_arm.T)[1]  # W = M_a: M_a^-1 J^T
        return dposv(jac_arm @ minv_jt + damping2 * _EYE3, minv_jt.T)[1].T

    def posture_error(self, q: np.ndarray) -> np.ndarray:
        """N (q_a^d - q_a) [rad] at the last refresh: the part of the arm's posture error that the EE task leaves
        to the posture task. It is zero where the posture task has put the arm (at rest: its equilibrium)."""
        jac_arm = self.dyn.ee_jac[:, INDEX.arm_v]
        null = _EYE7 - self._arm_pseudo_inverse(jac_arm) @ jac_arm
        return null @ (self.reference.arm_posture - q[INDEX.arm_q])

    def _pattern(self, contact: ContactState) -> tuple[QPProblem, object, object]:
        if contact.key not in self._per_pattern:
            problem = problem_for(contact, self.regularization, 6 + 12, self.friction.lo.size + self.torque_limits.lo.size)
            self._per_pattern[contact.key] = (problem, make_solver(self.params.solver), make_solver(self.params.fallback_solver))
        return self._per_pattern[contact.key]

    def _solve(self, problem: QPProblem, solver, fallback_solver) -> tuple[SolveResult, str]:
        """Primary solve; if it fails, the fallback solver with more regularisation; if that fails too,
        the same with only the speed bounds (eq. 21 stops a joint within one tick, which the torque
        limits may not allow once a joint runs fast at its position limit: measured in the Trot env
        with a soft EE pushed 60 N; MuJoCo's joint ranges still stop the joint), then with no joint
        bounds at all; the fallback says which."""
        result = solver.solve(problem)
        if result.ok:
            return result, ""
        diagonal = problem.H.reshape(-1)[:: problem.n + 1]  # a view of H's diagonal
        diagonal += self.params.fallback_regularization
        lo, hi = problem.x_lo[VARS.acc].copy(), problem.x_hi[VARS.acc].copy()
        try:
            retry = fallback_solver.solve(problem)
            if retry.ok:
                return retry, "regularized"
            relaxations = []
            if self.joint_limits.position_active and self.joint_limits.qd_max is not None:
                relaxations.append(("position_limits_relaxed", self.joint_limits.speed_bounds()))
            if self.joint_limits.active:
                relaxations.append(("joint_limits_relaxed", (-np.inf, np.inf)))
            for name, (relaxed_lo, relaxed_hi) in relaxations:
                problem.x_lo[VARS.acc], problem.x_hi[VARS.acc] = relaxed_lo, relaxed_hi
                retry = fallback_solver.solve(problem)
                if retry.ok:
                    return retry, name
            return retry, "held"
        finally:
            diagonal -= self.params.fallback_regularization
            problem.x_lo[VARS.acc], problem.x_hi[VARS.acc] = lo, hi
