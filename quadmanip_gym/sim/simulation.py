"""The MuJoCo backend: the simulated robot, its sensors and the external push at the EE.

Small on purpose: reset, step with joint torques, read the state in pinocchio's
convention, apply a world-frame force at a point, read the wrist F/T sensor.
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np

from controllers.state import BASE_POS_Q, BASE_QUAT_Q, JOINTS_V, mujoco_to_pinocchio
from quadmanip_gym.sim.mjcf import BASE_BODY, EE_BODY, EE_SITE, FORCE_SENSOR, STAND_KEY
from quadmanip_gym.sim.plant_params import ModelMismatch
from quadmanip_gym.sim.robot import Robot
from quadmanip_gym.sim.terrain_model import ground_of, terrain_model
from quadmanip_gym.terrain import Flat, Terrain

SUPPORT_NORMAL_Z = 0.5  # a foot contact stands on the ground if its normal is within 60 deg of vertical


def apply_mismatch(model: mujoco.MjModel, nominal: mujoco.MjModel, mismatch: ModelMismatch, trunk: str,
                   tool: str, arm_bodies: list[int]) -> None:
    """Set the simulated model's masses from the nominal model's and the mismatch (the controller keeps the
    nominal ones). The payload sits at the EE point, the tool's centre of mass, so the push still acts there."""
    for field in ("body_mass", "body_inertia", "body_ipos"):
        getattr(model, field)[:] = getattr(nominal, field)
    b = model.body(trunk).id
    model.body_mass[b] *= mismatch.trunk_mass_scale
    model.body_inertia[b] *= mismatch.trunk_mass_scale
    model.body_ipos[b] += mismatch.trunk_com_offset_m  # (body_ipos is in the trunk's frame)
    for i in arm_bodies:
        model.body_mass[i] *= mismatch.arm_link_mass_scale
        model.body_inertia[i] *= mismatch.arm_link_mass_scale
    t = model.body(tool).id
    model.body_mass[t] += mismatch.payload_kg
    model.body_inertia[t] += mismatch.payload_kg * 1e-4  # a compact payload (r ~ 1.6 cm); positive definite


class SimulationDiverged(RuntimeError):
    """The MuJoCo state became non-finite or MuJoCo raised a warning that invalidates the step."""


class Simulation:
    """One MuJoCo model and data of the robot on the ground (a flat floor, or a terrain of
    quadmanip_gym.terrain: every geom of the world body is ground)."""

    def __init__(self, robot: Robot, terrain: Terrain | None = None):
        self.robot = robot
        self.terrain = terrain or Flat()
        self._nominal = terrain_model(robot, self.terrain)
        self.ground = None if self.terrain.kind == "flat" else ground_of(self.terrain, robot.config.friction)
        self.model = copy.deepcopy(self._nominal)  # its own: a plant's model mismatch changes masses
        self._mismatched = False
        self._extra_damping = np.zeros(self.model.nu)
        self.data = mujoco.MjData(self.model)
        self.ee_body_id = self.model.body(EE_BODY).id
        self.ee_site_id = self.model.site(EE_SITE).id
        self.base_body_id = self.model.body(BASE_BODY).id
        self.foot_site_ids = [self.model.site(s).id for s in robot.foot_sites]
        self.foot_geom_ids = [self.model.geom(s).id for s in robot.foot_sites]
        self._is_ground = (self.model.geom_bodyid == 0).tolist()  # geom id -> is it the world's (the ground)
        self._leg_of_geom = [4] * self.model.ngeom  # geom id -> leg index of a foot sphere, 4 for any other geom
        for leg, geom in enumerate(self.foot_geom_ids):
            self._leg_of_geom[geom] = leg
        sensor = self.model.sensor(FORCE_SENSOR)
        self._ctrl_lo, self._ctrl_hi = self.model.actuator_ctrlrange.T.copy()
        # Views into MjData (its buffers never move): the hot path reads these, not fresh attribute views.
        d = self.data
        self._qpos, self._qvel, self._ctrl = d.qpos, d.qvel, d.ctrl
        self._force_reading = d.sensordata[sensor.adr[0] : sensor.adr[0] + 3]
        self._ee_site_pos = d.site_xpos[self.ee_site_id]
        self._ee_site_rot = d.site_xmat[self.ee_site_id].reshape(3, 3)
        self._ee_force = d.xfrc_applied[self.ee_body_id, :3]  # (the torque part stays zero)
        self.sensor_rotation = self._ee_site_rot  # sensor frame (the EE site's) to world, of the last forward pass
        self._bad_qacc = d.warning.number[mujoco.mjtWarning.mjWARN_BADQACC : mujoco.mjtWarning.mjWARN_BADQACC + 1]
        self._base_rotation = np.zeros(9)
        self.joint_velocity = d.qvel[JOINTS_V]  # [rad/s] a view, ctrl order
        self.reset()
        offset = d.site_xpos[self.ee_site_id] - d.xipos[self.ee_body_id]
        if np.linalg.norm(offset) > 1e-9:  # set_ee_force relies on it
            raise ValueError(f"the tool's centre of mass must be the EE point; it is {offset} m away")

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def torque_limits(self) -> np.ndarray:
        """Upper torque limit [N m] per actuated joint, in ctrl order."""
        return self._ctrl_hi

    def reset(self, qpos: np.ndarray | None = None, qvel: np.ndarray | None = None) -> None:
        """Reset to the standing keyframe, or to a given state."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key(STAND_KEY).id)
        if qpos is not None:
            self.data.qpos[:] = qpos
        if qvel is not None:
            self.data.qvel[:] = qvel
        mujoco.mj_forward(self.model, self.data)

    def kick(self, delta_qvel: np.ndarray) -> None:
        """Add a velocity perturbation (MuJoCo's qvel layout) to the current state."""
        self._qvel[:] += delta_qvel
        mujoco.mj_forward(self.model, self.data)

    def pinocchio_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) in pinocchio's convention (see controllers.state)."""
        mujoco.mju_quat2Mat(self._base_rotation, self._qpos[BASE_QUAT_Q])
        return mujoco_to_pinocchio(self._qpos, self._qvel, self._base_rotation.reshape(3, 3))

    def set_ee_force(self, force_in_world: np.ndarray) -> None:
        """Push at the EE point with a world-frame force [N], held until changed.

        `xfrc_applied` acts at the body's centre of mass; the tool's is the EE point (checked at
        construction), so the wrench is that of a force at the EE point.
        """
        self._ee_force[:] = force_in_world

    def ee_force_in_sensor_frame(self) -> np.ndarray:
        """External force at the EE [N] in the sensor's frame (the wrist sensor's raw reading, negated)."""
        return -self._force_reading

    def set_model(self, mismatch=None, coulomb=None, viscous=None) -> None:
        """What the simulated robot has that the controller's model has not (a plant's): the masses of a
        quadmanip_gym.sim.plant_params.ModelMismatch, joint friction loss (Coulomb) [N m] and extra viscous damping
        [N m s/rad] per actuated joint (ctrl order). None everywhere: the nominal model."""
        changed = mismatch is not None and mismatch.active or coulomb is not None and np.any(coulomb) or (
            viscous is not None and np.any(viscous))
        if not changed and not self._mismatched:
            return
        apply_mismatch(self.model, self._nominal, mismatch or ModelMismatch(), BASE_BODY, EE_BODY,
                       self.robot.arm_body_ids)
        joints = JOINTS_V
        self.model.dof_frictionloss[:] = self._nominal.dof_frictionloss
        self.model.dof_damping[:] = self._nominal.dof_damping
        if coulomb is not None:
            self.model.dof_frictionloss[joints] += coulomb
        if viscous is not None:
            self.model.dof_damping[joints] += viscous
        self._extra_damping = self.model.dof_damping[joints] - self._nominal.dof_damping[joints]
        mujoco.mj_setConst(self.model, self.data)
        self._mismatched = changed

    def joint_friction_torques(self) -> np.ndarray:
        """(nu,) [N m] the friction the last step applied to the actuated joints beyond the nominal model's: the
        friction loss (the constraint force on joints that nothing else constrains: the arm's, unless at a
        limit) and the extra damping."""
        joints = JOINTS_V
        return self.data.qfrc_constraint[joints] - self._extra_damping * self.data.qvel[joints]

    def measured_ee_force(self) -> np.ndarray:
        """External force at the EE [N, world frame] from the wrist F/T sensor.

        The sensor reads the force the arm applies to the tool, in the site frame; the
        tool is massless, so the external force is its negative. Like a real sensor it
        reports the previous step's value.
        """
        return -self._ee_site_rot.dot(self._force_reading)

    def step(self, torques: np.ndarray) -> None:
        """Apply joint torques [N m] (ctrl order) for one timestep; raise if the state is no longer finite."""
        self._ctrl[:] = torques
        mujoco.mj_step(self.model, self.data)
        # v.v is finite only if every entry is (one BLAS call); a finite qvel keeps qpos finite.
        if not math.isfinite(self._qvel.dot(self._qvel)):
            raise SimulationDiverged(f"non-finite state at t = {self.data.time:.4f} s")
        if self._bad_qacc[0]:  # MuJoCo resets the state on bad accelerations: report it, do not carry on
            raise SimulationDiverged(f"MuJoCo reported bad accelerations (mjWARN_BADQACC) at t = {self.data.time:.4f} s")

    def foot_centres(self) -> np.ndarray:
        """(4, 3) foot sphere centres [m, world], legs lf, lh, rf, rh, of the last forward pass (mj_step
        computes kinematics before integrating, so after a step this is the previous state's)."""
        return self.data.site_xpos[self.foot_site_ids].copy()

    def ground_height(self, point: np.ndarray) -> float:
        """The terrain's true height [m] under a world point (0 on the flat floor): what a fall is measured from."""
        return 0.0 if self.ground is None else float(self.ground.height(point[0], point[1]))

    def foot_contacts(self) -> np.ndarray:
        """(4,) bool: does each foot sphere stand on the ground: a contact whose normal is within
        `SUPPORT_NORMAL_Z` of vertical (a foot grazing a step's face or edge from the side is not on the ground)."""
        ground, leg_of, n, contact = self._is_ground, self._leg_of_geom, self.data.ncon, self.data.contact
        touching = [False] * 5  # the fifth: any other geom
        for (g1, g2), nz in zip(contact.geom[:n].tolist(), contact.frame[:n, 2].tolist()):
            if abs(nz) < SUPPORT_NORMAL_Z:
                continue
            if ground[g1]:
                touching[leg_of[g2]] = True
            elif ground[g2]:
                touching[leg_of[g1]] = True
        return np.array(touching[:4])

    def foot_contact_forces(self) -> np.ndarray:
        """(4, 3) force the ground applies to each foot [N, world], legs lf, lh, rf, rh (zero off the ground)."""
        out, wrench = np.zeros((4, 3)), np.zeros(6)
        d = self.data
        for i in range(d.ncon):
            c = d.contact[i]
            for leg, geom in enumerate(self.foot_geom_ids):
                if geom in (c.geom1, c.geom2) and (self._is_ground[c.geom1] or self._is_ground[c.geom2]):
                    mujoco.mj_contactForce(self.model, d, i, wrench)  # in the contact frame, on geom2 by geom1
                    force = c.frame.reshape(3, 3).T @ wrench[:3]
                    out[leg] += force if c.geom2 == geom else -force
        return out

    def ee_position(self) -> np.ndarray:
        """EE point [m, world] of the last forward pass."""
        return self._ee_site_pos.copy()

    def base_position(self) -> np.ndarray:
        """Base (trunk frame origin) position [m, world] of the current state."""
        return self.data.qpos[BASE_POS_Q].copy()
