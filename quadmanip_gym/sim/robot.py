"""A quadrupedal manipulator's model, generated once for both MuJoCo and pinocchio.

One code path: `build_spec` writes an `mujoco.MjSpec` from the robot's config (configs/robots/<name>.yaml): its
URDF shipped by example-robot-data (masses, inertias, joint placements and limits) gives the legs, and the arm
too, or the arm comes from a parameter table in `assets/` (the Kinova Gen3). Its MJCF text is compiled by
MuJoCo and parsed by pinocchio's MJCF reader. Collision geometry is primitive (a box, capsules, a sphere per
foot); with `visual_meshes` the URDF's own meshes are drawn over it (quadmanip_gym.sim.urdf). A table arm stays
primitive: no meshes offline.

The joints are written in one order, which controllers.state.IndexMap reads: the base (free joint), the legs in
the config's order (the gait's: left front, left hind, right front, right hind), then the arm.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from controllers.state import BASE_QUAT_Q, JOINTS_V, IndexMap, RobotLayout, matrix_to_quat_wxyz
from quadmanip_gym.robots import RobotConfig, TableArm, arm_table
from quadmanip_gym.sim.mjcf import (
    ARM_RGBA,
    BASE_BODY,
    EE_BODY,
    EE_SITE,
    STAND_KEY,
    VELOCITY_LIMITS,
    add_floor,
    add_tool,
    capsule,
    motor,
)
from quadmanip_gym.sim.urdf import add_legs, add_urdf_arm, add_visual_meshes, urdf_model


def _add_table_arm(spec, trunk, cfg: RobotConfig, velocity_limits: list[float]) -> None:
    """A table arm (the Gen3) on the trunk at the configured mount, ending in the tool with the F/T sensor.

    The table gives no rotor inertia or joint damping (neither does the manufacturer's URDF): each joint gets the
    config's `armature` (the drives' reflected rotor inertia) and no damping.
    """
    arm = cfg.arm
    table = arm_table(arm.table)
    mount_quat = matrix_to_quat_wxyz(pin.rpy.rpyToMatrix(*arm.mount.rpy))  # roll, pitch, yaw about fixed x, y, z
    parent = trunk
    links = table["links"]
    for i, link in enumerate(links):
        pos, quat = (arm.mount.pos, mount_quat) if i == 0 else (link["pos"], link["quat"])
        body = parent.add_body(name=f"{arm.prefix}{link['name']}", pos=list(pos), quat=list(quat))
        body.explicitinertial = True
        body.mass = link["mass"]
        body.ipos = link["com"]
        body.iquat = link["inertia_quat"]
        body.inertia = link["diag_inertia"]
        joint = link["joint"]
        if joint is not None:
            kwargs = {} if joint["range"] is None else {"range": joint["range"]}
            name = f"{arm.prefix}{joint['name']}"
            body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], armature=arm.armature,
                           **kwargs)
            motor(spec, name, joint["effort"])
            velocity_limits.append(float(joint["velocity"]))
        child_pos = links[i + 1]["pos"] if i + 1 < len(links) else table["end_effector"]["pos"]
        capsule(body, [0, 0, 0], child_pos, cfg.arm_radius, ARM_RGBA)
        parent = body
    ee = table["end_effector"]
    add_tool(spec, parent, ee["pos"], ee["quat"])


def build_spec(cfg: RobotConfig) -> mujoco.MjSpec:
    """The MuJoCo spec of the robot on a floor, with torque motors and a standing keyframe."""
    spec = mujoco.MjSpec()
    spec.modelname = cfg.name
    spec.compiler.degree = False  # radians everywhere (MjSpec defaults to degrees)
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = cfg.timestep
    spec.option.cone = getattr(mujoco.mjtCone, f"mjCONE_{cfg.contact.cone.upper()}")
    spec.option.impratio = cfg.contact.impratio
    spec.option.noslip_iterations = cfg.contact.noslip_iterations
    add_floor(spec, cfg.friction)
    trunk = spec.worldbody.add_body(name=BASE_BODY)
    trunk.add_freejoint(name="root")
    velocity_limits: list[float] = []
    urdf = urdf_model(cfg.urdf, None if isinstance(cfg.arm, TableArm) else cfg.arm.locked)
    bodies = add_legs(spec, trunk, urdf, cfg, velocity_limits)
    if isinstance(cfg.arm, TableArm):
        if cfg.visual_meshes:
            add_visual_meshes(spec, bodies, cfg.urdf, urdf)
        _add_table_arm(spec, trunk, cfg, velocity_limits)
    else:
        add_urdf_arm(spec, bodies, urdf, cfg, velocity_limits)
        if cfg.visual_meshes:
            add_visual_meshes(spec, bodies, cfg.urdf, urdf)
    spec.add_numeric(name=VELOCITY_LIMITS, data=velocity_limits)
    _check_posture(spec, cfg)

    # Standing keyframe: nominal posture with the feet just touching the floor.
    model = spec.compile()
    data = mujoco.MjData(model)
    index = IndexMap(len(cfg.leg_joints), len(cfg.arm_joints))
    data.qpos[BASE_QUAT_Q] = (1, 0, 0, 0)
    data.qpos[index.legs_q] = cfg.leg_posture
    data.qpos[index.arm_q] = cfg.arm_posture
    mujoco.mj_kinematics(model, data)
    lowest_foot = min(data.site(s).xpos[2] for s in cfg.foot_frames)
    data.qpos[2] = cfg.foot_radius - lowest_foot
    spec.add_key(name=STAND_KEY, qpos=list(data.qpos))
    return spec


def _check_posture(spec, cfg: RobotConfig) -> None:
    """Configured joint angles must lie inside the joint ranges."""
    hinges = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]
    for joint, angle in zip(hinges, (*cfg.leg_posture, *cfg.arm_posture)):
        lo, hi = joint.range
        if lo < hi and not lo <= angle <= hi:
            raise ValueError(f"posture angle {angle:.4f} rad of {joint.name} is outside its range [{lo:.4f}, {hi:.4f}]")


@dataclass(frozen=True)
class Robot:
    """The generated model: its config, the MJCF text, the MuJoCo model compiled from it, and pinocchio's parse
    of it."""

    config: RobotConfig
    xml: str

    @property
    def foot_radius(self) -> float:
        """[m]"""
        return self.config.foot_radius

    @property
    def foot_sites(self) -> list[str]:
        """The feet's sites (and sphere geoms) in the gait's order."""
        return self.config.foot_frames

    @property
    def arm_joints(self) -> list[str]:
        """The arm's joint names in the model, from its base out (the config's)."""
        return self.config.arm_joints

    @cached_property
    def index(self) -> IndexMap:
        """The joint layout, read from pinocchio's model and checked against the config's joint names."""
        return IndexMap.from_model(self.pin_model, self.config.leg_joints, self.config.arm_joints)

    @cached_property
    def layout(self) -> RobotLayout:
        """What the controller reads of this robot besides the pinocchio model."""
        return RobotLayout(self.index, tuple(self.foot_sites), EE_SITE, self.foot_radius)

    @cached_property
    def mj_model(self) -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_string(self.xml)

    @cached_property
    def velocity_limits(self) -> np.ndarray:
        """|qd| limit [rad/s] per actuated joint, ctrl order (the MJCF's custom numeric)."""
        return self.mj_model.numeric(VELOCITY_LIMITS).data.copy()

    @cached_property
    def pin_model(self) -> pin.Model:
        """Pinocchio's parse of the MJCF (joint damping included), with the joint speed limits, which
        MJCF has no attribute for."""
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / f"{self.config.name}.xml"
            path.write_text(self.xml)
            model = pin.buildModelFromMJCF(str(path))
        model.velocityLimit[JOINTS_V] = self.velocity_limits
        return model

    @cached_property
    def arm_body_ids(self) -> list[int]:
        """The MuJoCo bodies of the arm's links: the subtree that holds its first joint, less the tool flange (and
        less the trunk, when the URDF mounts the arm's first joint on it)."""
        model = self.mj_model
        first = model.jnt_bodyid[model.joint(self.config.arm_joints[0]).id]
        root = first
        while model.body_parentid[root] != model.body(BASE_BODY).id:
            root = model.body_parentid[root]
        subtree = [b for b in range(model.nbody) if _is_below(model, b, root)]
        return [b for b in subtree if b != model.body(EE_BODY).id]

    def stand_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) of the standing keyframe."""
        key = self.mj_model.key(STAND_KEY)
        return key.qpos.copy(), np.zeros(self.mj_model.nv)


def _is_below(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = model.body_parentid[body]
    return False


def build_robot(cfg: RobotConfig) -> Robot:
    """Generate the robot for a config."""
    return Robot(config=cfg, xml=build_spec(cfg).to_xml())
