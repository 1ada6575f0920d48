"""The HyQ + Kinova Gen3 model, generated once for both MuJoCo and pinocchio.

One code path: `build_spec` writes an `mujoco.MjSpec` from the HyQ URDF shipped
by example-robot-data (masses, inertias, joint placements and limits) and the
Gen3 parameter table in `assets/kinova_gen3.yaml`; its MJCF text is compiled by
MuJoCo and parsed by pinocchio's MJCF reader. Collision geometry is primitive
(boxes, capsules, a sphere per foot); with `visual_meshes` HyQ's own meshes are drawn
over it (quadmanip_gym.sim.hyq). The Gen3 stays primitive: no meshes offline.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import yaml

from controllers.state import INDEX, LEGS, matrix_to_quat_wxyz
from quadmanip_gym.config import RobotConfig
from quadmanip_gym.sim.hyq import add_visual_meshes, hyq_urdf_model

FOOT_SITES = tuple(f"{leg}_foot" for leg in LEGS)
EE_SITE = "end_effector"
EE_BODY = "ee_tool"
ARM_BODY_PREFIX = "gen3_"  # the Gen3 links' bodies: gen3_<link>
BASE_BODY = "trunk"
FORCE_SENSOR = "ee_force"
TORQUE_SENSOR = "ee_torque"
STAND_KEY = "stand"
VELOCITY_LIMITS = "joint_velocity_limits"  # MJCF custom numeric: |qd| limit [rad/s] per actuated joint, ctrl order

_TRUNK_HALF_SIZE = (0.42, 0.16, 0.08)  # [m] box around the HyQ trunk
_LEG_RADIUS = 0.02  # [m] capsule radius of the leg links (the URDF's cylinders)
_ARM_RADIUS = 0.035  # [m] capsule radius of the Gen3 links
_ROBOT_CONTYPE, _ROBOT_CONAFFINITY = 2, 1  # collide with the floor, not with each other
_TOOL_MASS = 1e-6  # [kg] the ideal tool flange that carries the wrist F/T sensor
_ARM_RGBA = (0.6, 0.6, 0.65, 1.0)
_LEG_RGBA = (0.25, 0.25, 0.3, 1.0)


def gen3_table() -> dict:
    """The Kinova Gen3 kinematic and inertial parameters shipped with the package."""
    return yaml.safe_load((resources.files("quadmanip_gym.sim") / "assets" / "kinova_gen3.yaml").read_text())


def _set_inertial(body, mass: float, com, inertia_at_com: np.ndarray) -> None:
    body.explicitinertial = True
    body.mass = float(mass)
    body.ipos = list(com)
    i = inertia_at_com
    body.fullinertia = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]


def _capsule(body, start, end, radius, rgba) -> None:
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[*start, *end],
        size=[radius, 0, 0],
        rgba=list(rgba),
        contype=_ROBOT_CONTYPE,
        conaffinity=_ROBOT_CONAFFINITY,
    )


def _motor(spec, joint_name: str, effort: float) -> None:
    spec.add_actuator(
        name=joint_name,
        target=joint_name,
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
        ctrlrange=[-effort, effort],
        ctrllimited=True,
    ).set_to_motor()


def _add_hyq(spec, trunk, cfg: RobotConfig, velocity_limits: list[float]) -> float:
    """Legs from the HyQ URDF below `trunk` (their speed limits appended to `velocity_limits`);
    returns the foot sphere radius [m]."""
    urdf = hyq_urdf_model()
    inertia = urdf.inertias[1]
    _set_inertial(trunk, inertia.mass, inertia.lever, inertia.inertia)
    trunk.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(_TRUNK_HALF_SIZE),
        rgba=[0.7, 0.35, 0.2, 1.0],
        contype=_ROBOT_CONTYPE,
        conaffinity=_ROBOT_CONAFFINITY,
    )
    foot_radius = 0.02175  # [m] the URDF's foot collision sphere
    bodies = {1: trunk}
    for j in range(2, urdf.njoints):
        if urdf.joints[j].shortname() != "JointModelRZ":
            raise ValueError(f"unexpected HyQ joint type {urdf.joints[j].shortname()} for {urdf.names[j]}")
        placement = urdf.jointPlacements[j]
        link = next(f.name for f in urdf.frames if f.parentJoint == j and f.type == pin.FrameType.BODY)
        body = bodies[urdf.parents[j]].add_body(
            name=link, pos=list(placement.translation), quat=matrix_to_quat_wxyz(placement.rotation)
        )
        bodies[j] = body
        name = urdf.names[j]
        lo, hi = urdf.lowerPositionLimit[urdf.idx_qs[j]], urdf.upperPositionLimit[urdf.idx_qs[j]]
        iv = urdf.idx_vs[j]
        # The URDF's viscous damping (0.1 N m s/rad); it gives no rotor inertia, so no armature.
        body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], range=[lo, hi],
                       damping=float(urdf.damping[iv]))
        _set_inertial(body, urdf.inertias[j].mass, urdf.inertias[j].lever, urdf.inertias[j].inertia)
        _motor(spec, name, float(urdf.effortLimit[iv]))
        velocity_limits.append(float(urdf.velocityLimit[iv]))
        children = [k for k in range(j + 1, urdf.njoints) if urdf.parents[k] == j]
        if children:
            _capsule(body, [0, 0, 0], urdf.jointPlacements[children[0]].translation, _LEG_RADIUS, _LEG_RGBA)
            continue
        leg = name.split("_")[0]
        foot = urdf.frames[urdf.getFrameId(f"{leg}_foot")].placement.translation
        shank_end = foot * (1.0 - 2.0 * foot_radius / np.linalg.norm(foot))
        _capsule(body, [0, 0, 0], shank_end, _LEG_RADIUS, _LEG_RGBA)
        body.add_geom(
            name=f"{leg}_foot",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            pos=list(foot),
            size=[foot_radius, 0, 0],
            rgba=[0.1, 0.1, 0.1, 1.0],
            friction=[cfg.friction, 0.005, 0.0001],
            contype=_ROBOT_CONTYPE,
            conaffinity=_ROBOT_CONAFFINITY,
        )
        body.add_site(name=f"{leg}_foot", pos=list(foot))
    if cfg.visual_meshes:
        add_visual_meshes(spec, bodies, urdf)
    return foot_radius


def _add_gen3(spec, trunk, cfg: RobotConfig, velocity_limits: list[float]) -> None:
    """The Gen3 chain on the trunk at the configured mount, ending in a massless tool with the F/T sensor.

    The table gives no rotor inertia or joint damping (neither does the manufacturer's URDF), so
    the joints have no armature and no damping.
    """
    table = gen3_table()
    mount_quat = matrix_to_quat_wxyz(pin.rpy.rpyToMatrix(*cfg.mount.rpy))  # roll, pitch, yaw about fixed x, y, z
    parent = trunk
    links = table["links"]
    for i, link in enumerate(links):
        pos, quat = (cfg.mount.pos, mount_quat) if i == 0 else (link["pos"], link["quat"])
        body = parent.add_body(name=f"{ARM_BODY_PREFIX}{link['name']}", pos=list(pos), quat=list(quat))
        body.explicitinertial = True
        body.mass = link["mass"]
        body.ipos = link["com"]
        body.iquat = link["inertia_quat"]
        body.inertia = link["diag_inertia"]
        joint = link["joint"]
        if joint is not None:
            kwargs = {} if joint["range"] is None else {"range": joint["range"]}
            name = f"gen3_{joint['name']}"
            body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], **kwargs)
            _motor(spec, name, joint["effort"])
            velocity_limits.append(float(joint["velocity"]))
        child_pos = links[i + 1]["pos"] if i + 1 < len(links) else table["end_effector"]["pos"]
        _capsule(body, [0, 0, 0], child_pos, _ARM_RADIUS, _ARM_RGBA)
        parent = body
    ee = table["end_effector"]
    # An ideal, massless tool flange: the F/T sensor at the EE reads exactly what acts on the tool.
    tool = parent.add_body(name=EE_BODY, pos=ee["pos"], quat=ee["quat"])
    # 1 mg keeps an explicit inertial in the MJCF (pinocchio's reader needs one); its weight
    # (1e-5 N) is below anything the controller resolves, so the sensor needs no compensation.
    _set_inertial(tool, _TOOL_MASS, [0, 0, 0], np.eye(3) * 1e-9)
    tool.add_site(name=EE_SITE, size=[0.01, 0, 0], rgba=[0.1, 0.8, 0.1, 1.0])
    for name, kind in ((FORCE_SENSOR, mujoco.mjtSensor.mjSENS_FORCE), (TORQUE_SENSOR, mujoco.mjtSensor.mjSENS_TORQUE)):
        spec.add_sensor(name=name, type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=EE_SITE)


def _add_floor(spec, cfg: RobotConfig) -> None:
    """A plane with a 0.25 m checker a person can read motion on, a sky, a shadow-casting sun (looks only)."""
    spec.add_texture(name="floor", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.82, 0.85, 0.88], rgb2=[0.64, 0.68, 0.72], width=512, height=512,
                     mark=mujoco.mjtMark.mjMARK_EDGE, markrgb=[0.45, 0.48, 0.52])
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=[0.62, 0.76, 0.9], rgb2=[0.96, 0.97, 1.0], width=256, height=1536)
    material = spec.add_material(name="floor", texrepeat=[2, 2], texuniform=True)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor"
    spec.visual.quality.shadowsize = 2048  # (4096 costs llvmpipe, the software GL here, 2x per frame)
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            friction=[cfg.friction, 0.005, 0.0001], material="floor")
    spec.worldbody.add_light(pos=[1, -1, 4], dir=[-0.3, 0.3, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                             castshadow=True)
    spec.worldbody.add_light(pos=[0, 0, 4], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                             castshadow=False, diffuse=[0.3, 0.3, 0.3])  # fill light, so shadows are not black


def build_spec(cfg: RobotConfig) -> mujoco.MjSpec:
    """The MuJoCo spec of HyQ + Gen3 on a floor, with torque motors and a standing keyframe."""
    spec = mujoco.MjSpec()
    spec.modelname = "hyq_gen3"
    spec.compiler.degree = False  # radians everywhere (MjSpec defaults to degrees)
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = cfg.timestep
    spec.option.cone = getattr(mujoco.mjtCone, f"mjCONE_{cfg.contact.cone.upper()}")
    spec.option.impratio = cfg.contact.impratio
    spec.option.noslip_iterations = cfg.contact.noslip_iterations
    _add_floor(spec, cfg)
    trunk = spec.worldbody.add_body(name=BASE_BODY)
    trunk.add_freejoint(name="root")
    velocity_limits: list[float] = []
    foot_radius = _add_hyq(spec, trunk, cfg, velocity_limits)
    _add_gen3(spec, trunk, cfg, velocity_limits)
    spec.add_numeric(name=VELOCITY_LIMITS, data=velocity_limits)
    _check_posture(spec, cfg)

    # Standing keyframe: nominal posture with the feet just touching the floor.
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[INDEX.base_quat_q] = (1, 0, 0, 0)
    data.qpos[INDEX.legs_q] = cfg.leg_posture
    data.qpos[INDEX.arm_q] = cfg.arm_posture
    mujoco.mj_kinematics(model, data)
    lowest_foot = min(data.site(s).xpos[2] for s in FOOT_SITES)
    data.qpos[2] = foot_radius - lowest_foot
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
    """The generated model: MJCF text, the MuJoCo model compiled from it, and pinocchio's parse of it."""

    xml: str
    foot_radius: float  # [m]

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
            path = Path(tmp) / "hyq_gen3.xml"
            path.write_text(self.xml)
            model = pin.buildModelFromMJCF(str(path))
        model.velocityLimit[INDEX.joints_v] = self.velocity_limits
        return model

    def stand_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) of the standing keyframe."""
        key = self.mj_model.key(STAND_KEY)
        return key.qpos.copy(), np.zeros(self.mj_model.nv)


def build_robot(cfg: RobotConfig) -> Robot:
    """Generate the robot for a config."""
    spec = build_spec(cfg)
    foot = next(g for g in spec.geoms if g.name == f"{LEGS[0]}_foot")
    return Robot(xml=spec.to_xml(), foot_radius=float(foot.size[0]))
