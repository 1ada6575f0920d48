"""The whole-body impedance controller (eqs. 4-26): references, QP, torques.

Each tick: refresh the dynamics at (q, v); compute the desired base wrench (eqs. 5-6) and the EE's desired
acceleration from the template (eq. 8, with the full floating-base EE Jacobian; the EE spring's other end is the
template's base, which the controller integrates from the measured force, or the actual base as in the paper);
update the QP ingredients of the tick's contact pattern; solve; return the joint torques of eq. 26. `hot_path`
picks the numba kernels or their NumPy twins. A failed solve goes down `solver.solve_with_fallbacks`; every
fallback is reported."""

from __future__ import annotations

from time import perf_counter
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from controllers.dynamics import RobotDynamics
from controllers.ingredients import (
    ArmAccelerationCost,
    BaseWrenchCost,
    DynamicsConsistency,
    FootTasks,
    FrictionPyramids,
    Regularization,
    TorqueLimits,
)
from controllers.joint_limits import JointLimits, braking
from controllers.kernels import qp_rows
from controllers.params import ControllerParams, ImpedanceParams
from controllers.qp import PatternQP, QPLayout, QPProblem, Tick
from controllers.references import TemplateReferences
from controllers.solver import Fallback, SolveResult, make_solver, solve_with_fallbacks
from controllers.state import BASE_LIN_V, JOINTS_Q, JOINTS_V, RobotLayout
from controllers.template import ImpedanceTemplate

ALL_STANCE = (True, True, True, True)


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
    fallback: Fallback  # which try solved it (Fallback.NONE: the primary solver)
    base_force_desired: np.ndarray  # F_b^d of eq. 5 [N, world]
    base_force_applied: np.ndarray  # M_b^des xdd_b at the QP optimum [N, world]
    ground_forces: np.ndarray  # (4, 3) [N, world], zero on swing feet
    torque_saturated: bool  # a torque reached its limit (within 0.1 %)
    timing: TickTiming


class TemplateAnchor(NamedTuple):
    """Where the template is anchored: desired base position/velocity and EE offset from the base (world)."""

    base_pos: np.ndarray  # x_b^d [m]
    base_vel: np.ndarray  # xd_b^d [m/s]
    ee_offset: np.ndarray  # x_be^d [m]
    base_rotation: np.ndarray  # desired base orientation (base to world)
    arm_posture: np.ndarray  # q_a^d of eq. 9 [rad]


class WholeBodyImpedanceController:
    """Renders the double mass-spring-damper template on the robot by solving one QP per tick.

    Args:
        model: pinocchio model of the robot (from the generated MJCF).
        layout: its joint layout, foot and EE frames and foot radius.
        params: controller settings (weights, gains, limits, solver).
        impedance: the template's masses, stiffnesses and dampings.
        torque_limits: symmetric torque limit per actuated joint [N m], ctrl order.
    """

    def __init__(self, model: pin.Model, layout: RobotLayout, params: ControllerParams, impedance: ImpedanceParams,
                 torque_limits: np.ndarray):
        self.params = params
        self.compiled = params.hot_path == "numba"
        self._solution_outputs = self._solution_outputs_numba if self.compiled else self._solution_outputs_numpy
        self.dyn = RobotDynamics(model, layout, self.compiled)
        self.weight = float(pin.computeTotalMass(model) * np.linalg.norm(model.gravity.linear))  # [N]
        w = params.weights
        self.base_cost = BaseWrenchCost(w.base_linear, w.base_angular)
        self.arm_cost = ArmAccelerationCost(w.arm_weight(impedance.ee_mass), layout.index.arm_v)
        self.regularization = Regularization(w.acceleration, w.force, w.swing_slack, self.weight)
        self.dynamics, self.feet = DynamicsConsistency(), FootTasks()
        self.friction = FrictionPyramids(params.friction_coefficient, params.min_normal_force, params.max_normal_force)
        q_lo, q_hi = model.lowerPositionLimit[JOINTS_Q], model.upperPositionLimit[JOINTS_Q]
        unlimited = (q_lo <= -1e10) | (q_hi >= 1e10) | (q_lo >= q_hi)
        speed = params.speed_limit_margin * model.velocityLimit[JOINTS_V] if params.joint_speed_limits else None
        self.joint_limits = JointLimits(
            np.where(unlimited, -np.inf, q_lo), np.where(unlimited, np.inf, q_hi), speed,
            params.control_period, params.joint_limit_horizon, params.speed_limit_horizon,
            braking(model, torque_limits, params.position_braking) if params.position_braking > 0 else None,
        )
        self.torque_limits = TorqueLimits(torque_limits)
        # The QP's ingredients in the order of their rows; a new task is one more entry here.
        self.ingredients = [self.base_cost, self.arm_cost, self.regularization, self.dynamics, self.feet,
                            self.friction, self.torque_limits, self.joint_limits]
        self._saturation = 0.999 * self.torque_limits.tau_max  # a torque this close to its limit counts as a hit
        # One problem and one pair of solvers per contact pattern, made on first use (PIQP is set up once each).
        self._per_pattern: dict[tuple, tuple[PatternQP, object, object]] = {}
        self.problem: QPProblem | None = None  # the problem of the last tick
        self.layout: QPLayout | None = None  # its variable layout
        make_solver(params.solver), make_solver(params.fallback_solver)  # fail now on an unknown solver name
        self.refs = TemplateReferences(params, layout.index, self.compiled)
        # The controller's own template, stepped by the force it sensed before each solve (all a robot can know);
        # the templates a run is measured against, driven by the force that acted, are the loop's TemplateBank.
        self.template: ImpedanceTemplate | None = None
        self.set_impedance(impedance)
        self.anchor: TemplateAnchor | None = None
        self._last_torques = np.zeros(model.nv - 6)
        self._ee_load: np.ndarray | None = None  # a static force at the EE that is not the push (set_ee_load)
        self._dynamics_us = 0.0
        self._no_swing = np.zeros(3 * 4)
        self._torques, self._forces, self._applied = np.zeros(self._last_torques.size), np.zeros(12), np.zeros(3)
        if self.compiled:
            self._warm_up(model)

    def _warm_up(self, model: pin.Model) -> None:
        """Compile the kernels (or load them from numba's disk cache) on this model's array types, by building
        the QP of two contact patterns once at the neutral configuration; no solver is called."""
        q, v = pin.neutral(model), np.zeros(model.nv)
        self.reset(q, v)
        for stance in (ALL_STANCE, (True, False, False, True)):
            self.assemble(q, v, np.zeros(3), stance, np.zeros((4, 3)))
        self.anchor, self.problem, self.layout = None, None, None

    def set_impedance(self, impedance: ImpedanceParams) -> None:
        """Change the commanded template (masses, stiffnesses, dampings)."""
        self.impedance = impedance
        self._mb = np.array(impedance.base_mass, dtype=float)
        self.base_cost.mass = self._mb
        self.refs.set_impedance(impedance)
        self.arm_cost.weight = self.params.weights.arm_weight(impedance.ee_mass)  # Q_a follows M_e
        for pattern, _, _ in set(self._per_pattern.values()):  # patterns made so far; new ones set it up
            pattern.set_weight(self.arm_cost, self.arm_cost.weight)
        state = None if self.template is None else self.template.state
        self.template = ImpedanceTemplate(impedance, self.params.control_period, self.compiled)  # new gains, same state
        self.template.reset(state)

    def reset(self, q: np.ndarray, v: np.ndarray) -> TemplateAnchor:
        """Anchor the template at the current state and hold the current torques as the fallback. The base's
        rotational inertia in the cost is the robot's composite one about its centre of mass here (diagonal, world)."""
        self.dyn.update(q, v)
        model, data = self.dyn.model, self.dyn.data
        pin.ccrba(model, data, q, v)
        self.base_cost.inertia = np.diag(data.Ig.inertia).copy()
        self.set_anchor(TemplateAnchor(
            base_pos=self.dyn.base_pos.copy(),
            base_vel=np.zeros(3),
            ee_offset=self.dyn.ee_pos - self.dyn.base_pos,
            base_rotation=self.dyn.base_rotation.copy(),
            arm_posture=q[self.dyn.index.arm_q].copy(),
        ))
        self._last_torques = self.dyn.bias[JOINTS_V].copy()
        self.template.reset()
        return self.anchor

    def set_ee_load(self, load: np.ndarray | None) -> None:
        """A static force [N, world] at the EE besides the push (e.g. a payload's weight, identified at standstill):
        the dynamics rows add it to the measured force, the template renders the push alone. None: no load."""
        self._ee_load = None if load is None else np.array(load, dtype=float)

    @property
    def ee_load(self) -> np.ndarray | None:
        """The static EE load [N, world] the dynamics rows add (set_ee_load), or None."""
        return self._ee_load

    @property
    def held_torques(self) -> np.ndarray:
        """The torques [N m] a failed solve would hold: the last tick's (after a reset, gravity's)."""
        return self._last_torques

    def refresh(self, q: np.ndarray, v: np.ndarray) -> None:
        """Recompute the rigid-body quantities at (q, v) (timed as the tick's dynamics stage)."""
        t0 = perf_counter()
        self.dyn.update(q, v)
        self._dynamics_us = 1e6 * (perf_counter() - t0)

    def set_ground_normal(self, normal: np.ndarray | None) -> None:
        """Feet on a ground of this normal [world] (None: the world's z): their contact points, and the friction
        pyramids about it in every contact pattern."""
        self.dyn.set_ground_normal(normal)
        self.friction.set_normal(normal)
        for pattern, _, _ in set(self._per_pattern.values()):  # patterns made so far; new ones set it up
            self.friction.setup(pattern.layout, pattern.block(self.friction))

    def move_anchor(self, base_pos: np.ndarray, base_vel: np.ndarray) -> None:
        """Move the base template's anchor (a commanded walk): x_b^d and xd_b^d [m, m/s, world]."""
        self.set_anchor(self.anchor._replace(base_pos=np.asarray(base_pos, float), base_vel=np.asarray(base_vel, float)))

    def set_anchor(self, anchor: TemplateAnchor) -> None:
        """Anchor the template here (what `reset` and `move_anchor` do; also to replay a recorded state)."""
        self.anchor = anchor
        self.refs.set_anchor(anchor.base_pos, anchor.base_vel, anchor.ee_offset)

    def compute(self, q: np.ndarray, v: np.ndarray, ee_force: np.ndarray, stance: tuple[bool, ...] = ALL_STANCE,
                swing_acc_des: np.ndarray | None = None, refresh: bool = True) -> ControlOutput:
        """One control tick.

        Args:
            q, v: pinocchio configuration and velocity.
            ee_force: measured external force at the EE [N, world].
            stance: (4,) bool, legs lf, lh, rf, rh in stance.
            swing_acc_des: (4, 3) desired contact-point accelerations of swing feet [m/s^2, world].
            refresh: recompute the dynamics at (q, v); False when `refresh(q, v)` was called this tick already.
        """
        if self.anchor is None:
            raise RuntimeError("call reset(q, v) before compute()")
        if refresh:
            self.refresh(q, v)
        t1 = perf_counter()
        pattern, solver, fallback_solver = self._pattern(stance)
        tick = self._fill(pattern, q, v, ee_force, swing_acc_des)
        problem, layout = pattern.problem, pattern.layout
        t2 = perf_counter()
        result, fallback = solve_with_fallbacks(problem, layout.acc, solver, fallback_solver,
                                                self.params.fallback_regularization, self.joint_limits)
        t3 = perf_counter()
        torques, forces, applied, saturated = self._outputs(result, pattern, tick)
        self._last_torques = torques
        t4 = perf_counter()
        timing = TickTiming(self._dynamics_us, 1e6 * (t2 - t1), 1e6 * (t3 - t2), 1e6 * (t4 - t3))
        return ControlOutput(torques, result, fallback, tick.force_des.copy(), applied, forces, saturated, timing)

    def _outputs(self, result: SolveResult, pattern: PatternQP, tick: Tick) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """Torques of eq. 26 (clipped to their limits), ground forces (4, 3) and M_b^des xdd_b at the solution,
        and whether a torque saturated; the held torques (and no forces) after a failed solve."""
        limits, x = self.torque_limits, result.x
        if not result.ok:
            torques = self._last_torques.copy()
            saturated = bool((np.abs(torques) >= self._saturation).any())
            return np.clip(torques, -limits.tau_max, limits.tau_max), np.zeros((4, 3)), np.full(3, np.nan), saturated
        return self._solution_outputs(x, pattern, tick)

    def _solution_outputs_numba(self, x: np.ndarray, pattern: PatternQP, tick: Tick):
        """`_solution_outputs_numpy` in one kernel (its twin)."""
        limits, layout = self.torque_limits, pattern.layout
        saturated = qp_rows.solution_outputs(
            x, pattern.block(limits).G, limits.offset, limits.tau_max, self._saturation, layout.stance_rows,
            layout.stance_force_columns, self.dyn.base_rotation, self._mb, tick.coriolis, self._torques, self._forces,
            self._applied)
        return self._torques.copy(), self._forces.reshape(4, 3).copy(), self._applied.copy(), saturated

    def _solution_outputs_numpy(self, x: np.ndarray, pattern: PatternQP, tick: Tick):
        """Torques, ground forces and M_b^des xdd_b at a solution x, and whether a torque saturated (NumPy)."""
        limits, layout = self.torque_limits, pattern.layout
        G = pattern.block(limits).G
        torques = G @ x + limits.offset
        saturated = bool((np.abs(torques) >= self._saturation).any())
        if saturated:
            torques = np.clip(torques, -limits.tau_max, limits.tau_max)
        applied = self._mb * (self.dyn.base_rotation @ (x[BASE_LIN_V] + tick.coriolis))
        return torques, layout.foot_forces(x), applied, saturated

    def assemble(self, q, v, ee_force, stance=ALL_STANCE, swing_acc_des=None) -> Tick:
        """This tick's references and its contact pattern's QP, filled into `problem` (the assembly stage of
        `compute`, which it is part of: it steps the controller's template by `ee_force`)."""
        return self._fill(self.pattern_qp(stance), q, v, ee_force, swing_acc_des)

    def _fill(self, pattern: PatternQP, q, v, ee_force, swing_acc_des) -> Tick:
        swing = self._no_swing if swing_acc_des is None else np.ascontiguousarray(swing_acc_des, dtype=float).reshape(-1)
        ee_force = np.ascontiguousarray(ee_force, dtype=float)
        if self.refs.template_anchor:
            self.template.step(ee_force)  # the template at this tick: driven by the force measured up to now
        tick = self.refs.tick(self.dyn, self.anchor, self.template.state, q, v, ee_force, swing)
        if self._ee_load is not None:
            tick = tick._replace(ee_force=ee_force + self._ee_load)
        self.problem, self.layout = pattern.fill(tick), pattern.layout
        return tick

    def posture_error(self, q: np.ndarray) -> np.ndarray:
        """N (q_a^d - q_a) [rad] at the last refresh: the arm's posture error the EE task leaves to the posture task."""
        return self.refs.null_space(self.dyn) @ (self.anchor.arm_posture - q[self.dyn.index.arm_q])

    def pattern_qp(self, stance) -> PatternQP:
        """The QP of a contact pattern (4 bools: lf, lh, rf, rh in stance), made on first use."""
        return self._pattern(stance)[0]

    def _pattern(self, stance) -> tuple[PatternQP, object, object]:
        entry = self._per_pattern.get(stance)
        if entry is None:
            key = tuple(bool(s) for s in stance)
            entry = self._per_pattern.get(key)
            if entry is None:
                pattern = PatternQP(QPLayout(self.dyn.model.nv, key), self.ingredients, self.compiled)
                entry = (pattern, make_solver(self.params.solver), make_solver(self.params.fallback_solver))
                self._per_pattern[key] = entry
            if isinstance(stance, tuple):
                self._per_pattern[stance] = entry
        return entry
