"""The robot in MuJoCo under the whole-body controller, with the template as the reference.

`ClosedLoop.tick` is the 1 kHz loop: read the state x_k and the wrist sensor (which holds the force of the previous
step, F_{k-1}), solve the QP, apply the torques and the push F_k, step MuJoCo, then advance the templates of
`templates` (a controllers.template.TemplateBank) with F_k, the force that acted on the robot (the simulator's truth,
not what was sensed), or with what the controller used, by member. So reference and robot start from the same rest
state and see the same input, and the record of tick k pairs the robot's x_k with the templates' states at t_k. The
bank's "commanded" member renders the gains in force; a user adds others (the env: its spec).

With a plant (quadmanip_gym.sim.plant) the controller sees the state, the force and the joint torques through it, and
its torques reach MuJoCo through the plant's actuators (`senses`, quadmanip_gym.sim.senses); the record stays the
truth. The ideal plant is no plant: the loop then runs exactly as without one. On a terrain (quadmanip_gym.terrain)
a trot follows the ground its feet find (controllers.ground, `ground_model`); on every floor `ground_sense` tells
what the feet found."""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from controllers.gait import GaitParams, TrotGait, push_lean
from controllers.ground import GroundFollower, GroundSense
from controllers.params import ControllerParams, ImpedanceParams
from controllers.state import yaw_angle, yaw_matrix
from controllers.template import TemplateBank
from controllers.wbc import ALL_STANCE, ControlOutput, WholeBodyImpedanceController
from quadmanip_gym import metrics
from quadmanip_gym.sim.blas import one_blas_thread
from quadmanip_gym.sim.events import Events
from quadmanip_gym.sim.plant_params import PlantParams
from quadmanip_gym.sim.robot import Robot
from quadmanip_gym.sim.senses import Senses
from quadmanip_gym.sim.simulation import Simulation
from quadmanip_gym.terrain import Terrain

PROGRESS_EVERY = 100  # ticks between two progress reports of `ClosedLoop.run`


class TickRecord(NamedTuple):
    """One tick's state at its start time t_k (displacements from the desired positions, world frame)."""

    t: float  # [s] since the end of the settle
    ee_force: np.ndarray  # the F_e the controller used [N] (sensed or observed)
    push: np.ndarray  # the force that acted on the EE during the tick [N] (the truth)
    base: np.ndarray  # x_b - x_b^d [m]
    base_ref: np.ndarray  # the commanded template's x_b - x_b^d [m]
    ee: np.ndarray  # x_e - x_e^d [m]
    ee_ref: np.ndarray  # the commanded template's x_e - x_e^d [m]
    control: ControlOutput
    base_seen: np.ndarray  # x_b - x_b^d as the controller saw it (the estimate; the truth without an estimator) [m]
    ee_seen: np.ndarray  # x_e - x_e^d as the controller saw it [m]
    templates: np.ndarray  # (n, 3, 4) the states of the loop's TemplateBank members at t_k (row: `templates.index`)


class ClosedLoop:
    """Simulation + controller + the templates it is measured against (`templates`), stepped together.

    Args:
        robot: the generated model.
        params: controller settings.
        impedance: the template to render.
        settle: seconds the controller holds the robot (no push) before t = 0, so the
            run starts at rest with the contacts settled.
        gait: trot with these parameters from t = 0 (None: stance); `set_command` gives its planar velocity.
        warmup: seconds of trot (no push) after the settle and before t = 0, so that a
            trotting run starts in a steady gait rather than with its first steps.
        plant: sensors, actuators, estimator and model mismatch between controller and MuJoCo
            (None or an ideal one: none); `set_plant` gives it a noise stream other than seed 0.
        terrain: the ground (quadmanip_gym.terrain; None: the flat floor).
    """

    def __init__(self, robot: Robot, params: ControllerParams, impedance: ImpedanceParams, settle: float = 0.5,
                 gait: GaitParams | None = None, warmup: float = 0.0, plant: PlantParams | None = None,
                 terrain: Terrain | None = None):
        self.compiled = params.hot_path == "numba"  # the gait and the templates follow the controller's path
        self.sim = Simulation(robot, terrain)
        self.gait_params = gait
        self.warmup = float(warmup)  # [s] of trot before t = 0 (with a gait)
        self.gait: TrotGait | None = None
        self.set_command((0.0, 0.0))
        self.params = params
        self.settle = float(settle)
        self.controller = WholeBodyImpedanceController(
            robot.pin_model, robot.layout, params, impedance, self.sim.torque_limits
        )
        self.templates = TemplateBank(params.control_period, self.compiled)
        self.templates.set("commanded", impedance)
        self.events = Events(robot.index.n_leg_joints, robot.index.n_joints, robot.config.fall_height)
        self.ground: GroundFollower | None = None  # the ground read from the feet (params.ground_model), from t = 0
        self.reads_ground = params.ground_model == "feet" or (  # the controller's mode (the operator's switch)
            params.ground_model == "auto" and self.sim.terrain.kind != "flat")
        self.ground_sense = GroundSense(params.control_period)  # the ground as the robot measures it (steers nothing)
        self.senses = Senses(self.sim, self.controller, params, robot.foot_radius)
        self.senses.set_plant(plant, 0)
        self._inverse_speed_limits = 1.0 / robot.velocity_limits
        self._timestep = robot.mj_model.opt.timestep  # [s]
        self._substeps = round(params.control_period / self._timestep)
        if self._substeps < 1 or abs(self._substeps * robot.mj_model.opt.timestep - params.control_period) > 1e-12:
            raise ValueError(f"control_period {params.control_period} s: not a whole multiple of the timestep "
                             f"{self._timestep} s")
        self.t0, self.stance, self._touching = 0.0, ALL_STANCE, np.ones(4, dtype=bool)
        self.feet_at_start, self._slip = np.zeros((4, 3)), np.zeros(12)
        self._masks: dict[tuple[bool, ...], np.ndarray] = {}

    def set_plant(self, plant: PlantParams | None, seed: int = 0) -> None:
        """Use this plant from the next reset on (None or an ideal one: the simulator itself)."""
        self.senses.set_plant(plant, seed)

    @property
    def plant(self):
        """The plant in use (quadmanip_gym.sim.plant.Plant), or None: the simulator itself."""
        return self.senses.plant

    @property
    def measured_velocity(self) -> np.ndarray:
        """[pinocchio's convention] the velocity the controller got in the last tick."""
        return self.senses.velocity

    @property
    def time(self) -> float:
        """Time since the end of the settle [s]."""
        return self.sim.time - self.t0

    @one_blas_thread
    def reset(self, qpos: np.ndarray | None = None, qvel: np.ndarray | None = None) -> None:
        """Start at the standing keyframe (or a given state), settle, then anchor controller and template."""
        self.sim.reset(qpos, qvel)
        self.gait, self.ground = None, None  # the settle is a stance; a gait (re)starts at t = 0
        if self.reads_ground:  # every settle starts from the flat assumption (the same seed, the same run)
            self.controller.set_ground_normal(None)
        self.stance = ALL_STANCE
        self.senses.reset()
        for _ in range(round(self.settle / self.params.control_period)):
            self._control_and_step(np.zeros(3), ALL_STANCE, None)
        self._anchor()
        self._ground_height = float(self.feet_at_start[:, 2].mean())  # [m] a flat floor
        if self.gait_params is not None:
            dyn = self.controller.dyn
            yaw = yaw_angle(dyn.base_rotation)
            nominal = (self.feet_at_start - dyn.base_pos) @ yaw_matrix(yaw)  # rows: R_yaw^T (p - p_b)
            p = self.params
            self.gait = TrotGait(self.gait_params, p.trot_placement(self.reads_ground), nominal, p.swing_stiffness,
                                 p.swing_damping, compiled=self.compiled)
            self.gait.reset(0.0)
        if self.reads_ground:  # the plane under the feet now, and (trotting) the ground they find from here
            p = self.params
            self.ground = GroundFollower(self.controller, self.gait, p.control_period, p.ground_smoothing)
            self.ground.reset(self.feet_at_start, self.stance)
        if self.gait is not None and self.warmup > 0:
            # Trot without a push until the gait is steady, then anchor again: t = 0 falls mid-trot.
            for _ in range(round(self.warmup / self.params.control_period)):
                self._control_and_step(np.zeros(3), ALL_STANCE, None)
            self.gait.shift_time(-self.time)
            self._anchor()
        self._slip = np.zeros(12)  # integrated sliding of each stance foot since t = 0 [m, world]
        self.senses.tare()
        truth = self.senses.truth
        if truth is not None:  # where the true base and EE were at t = 0, against the estimated anchor
            truth.at_rest_state()
            anchor = self.controller.anchor.base_pos
            self._true_offsets = (truth.base_pos - anchor, truth.ee_pos - anchor)
        self.start_position = self.sim.base_position()  # [m, world] at t = 0
        self.templates.reset()
        self.events = Events(self.events.n_leg_joints, self.events.n_joints, self.events.fall_height)

    def _anchor(self) -> None:
        """Anchor the controller's template (and the ground it follows) at the current state: t = 0 is now."""
        self.controller.reset(*self.senses.state())
        self.feet_at_start = self.controller.dyn.contact_points.copy()  # contact points at t = 0 [m, world]
        self._base_start = self.controller.anchor.base_pos.copy()
        self.ground_sense.reset(self.feet_at_start, self.stance)
        if self.ground is not None:
            self.ground.reset(self.feet_at_start, self.stance)
        self.t0 = self.sim.time

    def set_command(self, planar_velocity) -> None:
        """Commanded planar base velocity [m/s, world] for the trot (the base template's anchor moves with it)."""
        self.command_velocity = np.array([*planar_velocity, 0.0], dtype=float)
        self._moving = bool(self.command_velocity.any())

    @one_blas_thread
    def set_impedance(self, impedance: ImpedanceParams) -> None:
        """Render a different template from now on (the commanded template keeps its state)."""
        self.controller.set_impedance(impedance)
        self.templates.set("commanded", impedance)

    def _control_and_step(self, force: np.ndarray, stance, swing_acc) -> tuple[ControlOutput, np.ndarray, np.ndarray]:
        """One control period; (its output, the force the controller used, the true velocity v_k)."""
        senses = self.senses
        q, v, v_true = senses.tick_state()
        measured = senses.force(v, self.time, self.events)
        if self.gait is None:
            out = self.controller.compute(q, v, measured, stance, swing_acc)
        else:
            out = self._gait_tick(q, v, measured)
        self.sim.set_ee_force(force)
        for _ in range(self._substeps):
            torques = senses.drive(out.torques)
            self.sim.step(torques)
            self.events.record_actuators(torques, self.sim.joint_velocity, self._inverse_speed_limits, self._timestep)
        senses.stepped(v, out.torques, torques)
        return out, measured, v_true

    def _gait_tick(self, q: np.ndarray, v: np.ndarray, measured: np.ndarray) -> ControlOutput:
        """Trot: move the base template's anchor with the command, let the gait pick stance and swing."""
        ctrl = self.controller
        ctrl.refresh(q, v)
        dyn, t, command = ctrl.dyn, self.time, self.command_velocity
        ground = self.ground
        if self._moving and ground is None:
            ctrl.move_anchor(self._base_start + command * t, command)
        below = self._ground_height if ground is None else ground.estimate.height(dyn.base_pos[0], dyn.base_pos[1])
        lean = push_lean(measured, dyn.ee_pos[2] - below, ctrl.weight)
        self._touching = self.sim.foot_contacts()
        stance, swing_acc = self.gait.update(t, dyn, v, self._touching, command, lean)
        self.stance = stance
        if ground is not None:  # touch-downs, then the anchor walked, raised and tilted with the feet's plane
            ground.tick(stance, dyn.contact_points, self._base_start + command * t, command)
        return ctrl.compute(q, v, measured, stance, swing_acc, refresh=False)

    def tick(self, force: np.ndarray, stance=ALL_STANCE, swing_acc: np.ndarray | None = None) -> TickRecord:
        """One control period with an external force [N, world] at the EE (stance and swing_acc: without a gait)."""
        t = self.time
        templates = self.templates.states()  # at t_k
        base_ref, ee_ref = templates[0, :, 0], templates[0, :, 1]  # "commanded", the first member
        out, measured, v = self._control_and_step(force, stance, swing_acc)
        ref, truth, seen = self.controller.anchor, self.senses.truth, self.controller.dyn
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
        base_seen = seen.base_pos - ref.base_pos
        ee_seen = seen.ee_pos - ref.base_pos - ref.ee_offset
        seen_velocity = seen.foot_jac.dot(self.senses.velocity)  # the contact points' as the robot knows them
        self.ground_sense.tick(stance, planted, seen.contact_points, seen_velocity)
        if truth is None:  # the QP saw x_k itself
            base, ee, contact_velocity, body = base_seen, ee_seen, seen_velocity, seen
        else:  # x_k from MuJoCo; the anchor where the truth was at t = 0 (the controller's is the estimate's)
            truth.read()
            base = truth.base_pos - ref.base_pos - self._true_offsets[0]
            ee = truth.ee_pos - ref.base_pos - self._true_offsets[1]
            contact_velocity, body = truth.contact_velocity, truth
        self._slip += contact_velocity * self._mask_dt(planted)
        self.templates.step(force, measured)  # F_k, what acted during this tick (or what the controller used)
        self.events.record(out)
        self.events.check_fall(body.base_pos, body.base_rotation, self.sim.ground_height(body.base_pos))
        return TickRecord(t, measured, force, base, base_ref, ee, ee_ref, out, base_seen, ee_seen, templates)

    @one_blas_thread
    def run(self, ticks: int, force=None, on_tick: Callable[[int, TickRecord], None] | None = None,
            progress: Callable[[int], None] | None = None, stop_on_fall: bool = True) -> int:
        """The one loop of every experiment, env step, benchmark and demo: up to `ticks` ticks with the push
        `force.force(t)` at the EE (a force profile of quadmanip_gym.sim.pushes; None: no push).

        After each tick `on_tick(k, record)` (k from 0); `progress(n)` every PROGRESS_EVERY ticks and for the
        rest at the end. Stops after the tick of a fall (its reason: `events.fall_reason`) unless
        `stop_on_fall` is False; a simulator divergence raises SimulationDiverged from the tick that diverged.
        Returns the ticks done. The process uses one BLAS thread during the run (`on_tick` too).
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
        if stance not in self._masks:
            self._masks[stance] = np.repeat(np.asarray(stance, dtype=float), 3) * self.params.control_period
        return self._masks[stance]
