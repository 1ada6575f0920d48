"""The robot in MuJoCo under the whole-body controller, with the template as the reference.

`ClosedLoop.tick` is the 1 kHz loop: read the state x_k and the wrist sensor
(which holds the force of the previous step, F_{k-1}), solve the QP, apply the
torques and the push F_k, step MuJoCo, then advance the template with the force
the sensor measured during that step (F_k, the force that acted on the robot).
So reference and robot start from the same rest state and see the same input,
and the record of tick k pairs the robot's x_k with the template's state at t_k.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, NamedTuple

import numba
import numpy as np

from controllers.gait import GaitParams, TrotGait, push_lean
from controllers.params import ControllerParams, ImpedanceParams
from controllers.state import INDEX, yaw_angle, yaw_matrix
from controllers.template import ImpedanceTemplate
from controllers.wbc import ALL_STANCE, ControlOutput, WholeBodyImpedanceController
from quadmanip_gym import metrics
from quadmanip_gym.robot import Robot
from quadmanip_gym.sim import Simulation

FALL_HEIGHT = 0.30  # [m] base height below which the robot has fallen
FALL_TILT = 0.6  # [rad] base tilt beyond which the robot has fallen
PROGRESS_EVERY = 100  # ticks between two progress reports of `ClosedLoop.run`
N_LEG_JOINTS = INDEX.legs_v.stop - INDEX.legs_v.start  # the first actuated joints, in ctrl order


@dataclass
class Events:
    """What went wrong during a run, counted, and what the actuators did (speeds, mechanical work)."""

    fell: bool = False
    fall_reason: str = ""
    qp_failures: int = 0  # ticks whose primary solve failed
    held_torques: int = 0  # ticks where every solve failed and the previous torques were reused
    torque_limit_hits: int = 0  # ticks with a torque at its limit
    stance_contact_lost: int = 0  # foot-ticks with a stance foot (for the QP) not touching the ground
    velocity_limit_hits: int = 0  # ticks with any joint over its speed limit in the simulator
    failure_reasons: dict[str, int] = field(default_factory=dict)
    peak_speed_ratio: np.ndarray = field(default_factory=lambda: np.zeros(INDEX.nv - 6))  # max |qd| / qd_max per joint
    energy_legs: float = 0.0  # [J] sum over ticks of sum_i |tau_i qd_i| dt, leg joints
    energy_arm: float = 0.0  # [J] the same, arm joints

    def record(self, out: ControlOutput) -> None:
        if out.fallback:
            self.qp_failures += 1
            self.held_torques += out.fallback == "held"
            key = f"{out.solve.solver}:{out.solve.status}"
            self.failure_reasons[key] = self.failure_reasons.get(key, 0) + 1
        self.torque_limit_hits += out.torque_saturated

    def record_actuators(self, torques: np.ndarray, joint_speed: np.ndarray, inverse_limits: np.ndarray,
                         dt: float) -> None:
        """One tick's joint torques [N m] and the joint speeds [rad/s] they drove (after the step).

        Mechanical power counts every joint's |tau qd| (no joint gives energy back): |tau| . |qd|.
        """
        over, legs, arm = _tally_actuators(torques, joint_speed, inverse_limits, self.peak_speed_ratio)
        self.velocity_limit_hits += over
        self.energy_legs += legs * dt
        self.energy_arm += arm * dt

    @property
    def energy(self) -> float:
        """[J] the mechanical work of all joints so far."""
        return self.energy_legs + self.energy_arm

    def as_dict(self) -> dict:
        return {
            "fell": self.fell,
            "fall_reason": self.fall_reason,
            "qp_failures": self.qp_failures,
            "held_torques": self.held_torques,
            "torque_limit_hits": self.torque_limit_hits,
            "stance_contact_lost": self.stance_contact_lost,
            "velocity_limit_hits": self.velocity_limit_hits,
            "peak_speed_ratio": {"legs": float(self.peak_speed_ratio[:N_LEG_JOINTS].max()),
                                 "arm": [round(float(r), 4) for r in self.peak_speed_ratio[N_LEG_JOINTS:]]},
            "energy_J": {"legs": self.energy_legs, "arm": self.energy_arm, "total": self.energy},
            "failure_reasons": dict(self.failure_reasons),
        }


@numba.njit(cache=True, nogil=True)
def _tally_actuators(torques, joint_speed, inverse_limits, peak_speed_ratio):
    """(any joint over its speed limit, |tau| . |qd| of the leg joints, of the arm joints); raises
    `peak_speed_ratio` to |qd| / qd_max where that is higher (one call a tick instead of ten NumPy calls)."""
    over, legs, arm = False, 0.0, 0.0
    for i in range(joint_speed.size):
        speed = abs(joint_speed[i])
        ratio = speed * inverse_limits[i]
        if ratio > peak_speed_ratio[i]:
            peak_speed_ratio[i] = ratio
        over = over or ratio > 1.0
        if i < N_LEG_JOINTS:
            legs += abs(torques[i]) * speed
        else:
            arm += abs(torques[i]) * speed
    return over, legs, arm


class TickRecord(NamedTuple):
    """One tick's state at its start time t_k (displacements from the desired positions, world frame)."""

    t: float  # [s] since the end of the settle
    ee_force: np.ndarray  # measured F_e the controller used [N]
    base: np.ndarray  # x_b - x_b^d [m]
    base_ref: np.ndarray  # the template's x_b - x_b^d [m]
    ee: np.ndarray  # x_e - x_e^d [m]
    ee_ref: np.ndarray  # the template's x_e - x_e^d [m]
    control: ControlOutput


class ClosedLoop:
    """Simulation + controller + reference template, stepped together.

    Args:
        robot: the generated model.
        params: controller settings.
        impedance: the template to render.
        settle: seconds the controller holds the robot (no push) before t = 0, so the
            run starts at rest with the contacts settled.
        gait: trot with these parameters from t = 0 (None: stance).
        command_velocity: planar velocity command [m/s] for the trot.
        warmup: seconds of trot (no push) after the settle and before t = 0, so that a
            trotting run starts in a steady gait rather than with its first steps.
    """

    def __init__(
        self,
        robot: Robot,
        params: ControllerParams,
        impedance: ImpedanceParams,
        settle: float = 0.5,
        gait: GaitParams | None = None,
        command_velocity=(0.0, 0.0),
        warmup: float = 0.0,
    ):
        self.sim = Simulation(robot)
        self.gait_params = gait
        self.warmup = float(warmup)  # [s] of trot before t = 0 (with a gait)
        self.gait: TrotGait | None = None
        self.command_velocity = np.array([*command_velocity, 0.0], dtype=float)  # [m/s, world], planar
        self._moving = bool(self.command_velocity.any())
        self.params = params
        self.settle = float(settle)
        self.controller = WholeBodyImpedanceController(
            robot.pin_model, robot.foot_radius, params, impedance, self.sim.torque_limits
        )
        self.template = ImpedanceTemplate(impedance, params.control_period)
        self.events = Events()
        self._inverse_speed_limits = 1.0 / robot.velocity_limits
        self._timestep = robot.mj_model.opt.timestep  # [s]
        self._substeps = round(params.control_period / self._timestep)
        if self._substeps < 1 or abs(self._substeps * robot.mj_model.opt.timestep - params.control_period) > 1e-12:
            raise ValueError(
                f"control_period {params.control_period} s must be a whole multiple of the timestep "
                f"{robot.mj_model.opt.timestep} s"
            )
        self.t0 = 0.0
        self.stance = ALL_STANCE
        self._touching = np.ones(4, dtype=bool)
        self.feet_at_start = np.zeros((4, 3))
        self._slip = np.zeros(12)
        self._masks: dict[tuple[bool, ...], np.ndarray] = {}
        self._cos_fall_tilt = float(np.cos(FALL_TILT))
        self.measured_force = np.zeros(3)  # [N, world] the wrist sensor's reading after the last tick

    @property
    def time(self) -> float:
        """Time since the end of the settle [s]."""
        return self.sim.time - self.t0

    def reset(self, qpos: np.ndarray | None = None, qvel: np.ndarray | None = None) -> None:
        """Start at the standing keyframe (or a given state), settle, then anchor controller and template."""
        self.sim.reset(qpos, qvel)
        self.gait = None  # the settle is a stance; a gait (re)starts at t = 0
        self.stance = ALL_STANCE
        self.controller.reset(*self.sim.pinocchio_state())
        for _ in range(round(self.settle / self.params.control_period)):
            self._control_and_step(np.zeros(3), ALL_STANCE, None)
        self.controller.reset(*self.sim.pinocchio_state())
        self.feet_at_start = self.controller.dyn.foot_pos.copy()  # contact points at t = 0 [m, world]
        self._base_start = self.controller.reference.base_pos.copy()
        self._ground_height = float(self.feet_at_start[:, 2].mean())  # [m] a flat floor
        if self.gait_params is not None:
            dyn = self.controller.dyn
            yaw = yaw_angle(dyn.base_rotation)
            nominal = (self.feet_at_start - dyn.base_pos) @ yaw_matrix(yaw)  # rows: R_yaw^T (p - p_b)
            p = self.params
            self.gait = TrotGait(self.gait_params, p.foot_placement, nominal, p.swing_stiffness, p.swing_damping,
                                 compiled=p.hot_path == "compiled")
            self.gait.reset(0.0)
        self.t0 = self.sim.time
        if self.gait is not None and self.warmup > 0:
            # Trot without a push until the gait is steady, then anchor again: t = 0 falls mid-trot.
            for _ in range(round(self.warmup / self.params.control_period)):
                self._control_and_step(np.zeros(3), ALL_STANCE, None)
            self.gait.shift_time(-self.time)
            self.controller.reset(*self.sim.pinocchio_state())
            self._base_start = self.controller.reference.base_pos.copy()
            self.feet_at_start = self.controller.dyn.foot_pos.copy()
            self.t0 = self.sim.time
        self._slip = np.zeros(12)  # integrated sliding of each stance foot since t = 0 [m, world]
        self.start_position = self.sim.base_position()  # [m, world] at t = 0
        self.template.reset()
        self.events = Events()

    def set_command(self, planar_velocity) -> None:
        """Commanded planar base velocity [m/s, world] for the trot (the base template's anchor moves with it)."""
        self.command_velocity = np.array([*planar_velocity, 0.0], dtype=float)
        self._moving = bool(self.command_velocity.any())

    def set_impedance(self, impedance: ImpedanceParams) -> None:
        """Render a different template from now on (the reference keeps its state)."""
        self.controller.set_impedance(impedance)
        state = self.template.state
        self.template = ImpedanceTemplate(impedance, self.params.control_period)
        self.template.reset(state)

    def _control_and_step(self, force: np.ndarray, stance, swing_acc) -> tuple[ControlOutput, np.ndarray, np.ndarray]:
        q, v = self.sim.pinocchio_state()
        measured = self.sim.measured_ee_force()
        if self.gait is None:
            out = self.controller.compute(q, v, measured, stance, swing_acc)
        else:
            out = self._gait_tick(q, v, measured)
        self.sim.set_ee_force(force)
        for _ in range(self._substeps):
            self.sim.step(out.torques)
            self.events.record_actuators(out.torques, self.sim.joint_velocity, self._inverse_speed_limits, self._timestep)
        return out, measured, v

    def _gait_tick(self, q: np.ndarray, v: np.ndarray, measured: np.ndarray) -> ControlOutput:
        """Trot: move the base template's anchor with the command, let the gait pick stance and swing."""
        ctrl = self.controller
        ctrl.refresh(q, v)
        dyn, t, command = ctrl.dyn, self.time, self.command_velocity
        if self._moving:
            ctrl.move_reference(self._base_start + command * t, command)
        lean = push_lean(measured, dyn.ee_pos[2] - self._ground_height, ctrl.weight)
        self._touching = self.sim.foot_contacts()
        stance, swing_acc = self.gait.update(t, dyn, v, self._touching, command, lean)
        self.stance = stance
        return ctrl.compute(q, v, measured, stance, swing_acc, refresh=False)

    def tick(self, force: np.ndarray, stance=ALL_STANCE, swing_acc: np.ndarray | None = None) -> TickRecord:
        """One control period with an external force [N, world] at the EE (stance and swing_acc: without a gait)."""
        t = self.time
        base_ref, ee_ref = self.template.base_displacement, self.template.ee_displacement
        out, measured, v = self._control_and_step(force, stance, swing_acc)
        dyn, ref = self.controller.dyn, self.controller.reference  # dyn holds x_k, the state the QP saw
        # Sliding of the stance feet: the velocity of the sphere's material contact point, integrated
        # (rolling moves the sphere bottom without sliding, so its position alone would overstate slip).
        if self.gait is not None:
            stance, touching = self.stance, self._touching
        else:
            touching = self.sim.foot_contacts()
        # Only feet that are in stance and really touch can slide; a stance foot in the air is counted apart.
        planted = tuple(s and c for s, c in zip(stance, touching.tolist()))
        if planted != stance:
            self.events.stance_contact_lost += sum(s and not p for s, p in zip(stance, planted))
        self._slip += (dyn.foot_jac @ v) * self._mask_dt(planted)
        base = dyn.base_pos - ref.base_pos
        ee = dyn.ee_pos - ref.base_pos - ref.ee_offset
        self.measured_force = self.sim.measured_ee_force()  # F_k, what acted during this tick
        self.template.step(self.measured_force)
        self.events.record(out)
        self._check_fall()
        return TickRecord(t, measured, base, base_ref, ee, ee_ref, out)

    def run(self, ticks: int, force=None, on_tick: Callable[[int, TickRecord], None] | None = None,
            progress: Callable[[int], None] | None = None, stop_on_fall: bool = True) -> int:
        """The one loop of every experiment, env step, benchmark and demo: up to `ticks` ticks with the push
        `force.force(t)` at the EE (a force profile of quadmanip_gym.scenarios; None: no push).

        After each tick `on_tick(k, record)` (k from 0); `progress(n)` every PROGRESS_EVERY ticks and for the
        rest at the end. Stops after the tick of a fall (its reason: `events.fall_reason`) unless
        `stop_on_fall` is False; a simulator divergence raises SimulationDiverged from the tick that diverged.
        Returns the ticks done.
        """
        no_push = np.zeros(3)
        done = 0
        try:
            for k in range(ticks):
                record = self.tick(no_push if force is None else force.force(self.time))
                done = k + 1
                if on_tick is not None:
                    on_tick(k, record)
                if progress is not None and done % PROGRESS_EVERY == 0:
                    progress(PROGRESS_EVERY)
                if stop_on_fall and self.events.fell:
                    break
        finally:
            if progress is not None and done % PROGRESS_EVERY:
                progress(done % PROGRESS_EVERY)
        return done

    def energy(self) -> dict:
        """The actuators' mechanical work since t = 0 (metrics.energy_figures), split into legs and arm."""
        e = self.events
        travel = float(np.linalg.norm((self.sim.base_position() - self.start_position)[:2]))
        out = metrics.energy_figures(e.energy, self.time, self.controller.weight, travel)
        return out | {"legs_J": e.energy_legs, "arm_J": e.energy_arm}

    @property
    def slip(self) -> np.ndarray:
        """(4, 3) integrated sliding of each foot while in stance and touching, since t = 0 [m, world]."""
        return self._slip.reshape(4, 3)

    def _mask_dt(self, stance: tuple[bool, ...]) -> np.ndarray:
        """(12,) control period on the rows of stance feet, 0 on swing feet (cached per pattern)."""
        mask = self._masks.get(stance)
        if mask is None:
            mask = self._masks[stance] = np.repeat(np.asarray(stance, dtype=float), 3) * self.params.control_period
        return mask

    def _check_fall(self) -> None:
        """Base height or tilt (of the state the controller saw) beyond the thresholds is a fall, with its reason."""
        dyn = self.controller.dyn
        height, up = float(dyn.base_pos[2]), float(dyn.base_rotation[2, 2])  # up: cosine of the tilt
        if self.events.fell or (height >= FALL_HEIGHT and up >= self._cos_fall_tilt):
            return
        tilt = float(np.arccos(np.clip(up, -1.0, 1.0)))
        self.events.fell = True
        if height < FALL_HEIGHT:
            self.events.fall_reason = f"base height {height:.3f} m < {FALL_HEIGHT} m"
        else:
            self.events.fall_reason = f"base tilt {tilt:.3f} rad > {FALL_TILT} rad"
