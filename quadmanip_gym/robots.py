"""A robot is data: what `configs/robots/<name>.yaml` holds (validated into `RobotConfig`), and loading it.

The model builder (quadmanip_gym.sim.robot) reads nothing else of a robot; the joint layout the controller uses
(controllers.state.IndexMap) is read from the built model and checked against the names here.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import Field, NonNegativeFloat, model_validator

from controllers.params import Strict
from quadmanip_gym.config import Finite, Vec3, load, validate
from quadmanip_gym.errors import ConfigError


class MountPose(Strict):
    """Pose of the arm's base_link in the trunk frame."""

    pos: Vec3 = Field(description="position [m] in the trunk frame")
    rpy: Vec3 = Field(description="roll, pitch, yaw [rad] (fixed axes x-y-z)")


class ContactConfig(Strict):
    """MuJoCo contact solver settings that keep stance feet from creeping."""

    cone: Literal["pyramidal", "elliptic"]
    impratio: Annotated[float, Field(ge=1.0, le=1000.0)]
    noslip_iterations: Annotated[int, Field(ge=0, le=100)]


class LegSpec(Strict):
    """One leg in the URDF: its joints from the trunk out, and the frame at its foot sphere's centre."""

    joints: tuple[str, ...] = Field(min_length=1, description="the leg's joint names, from the trunk out")
    foot: str = Field(description="the URDF frame at the foot sphere's centre")


class TableArm(Strict):
    """An arm from a parameter table shipped with the package (quadmanip_gym/sim/assets/<table>.yaml), mounted on
    the trunk at `mount`, ending in its table's end-effector flange."""

    table: str = Field(description="the table's name, e.g. kinova_gen3")
    prefix: str = Field(description="its bodies' and joints' names in the model start with this")
    mount: MountPose
    # The drives' rotor inertia reflected to each joint (N^2 J_rotor of a geared drive) [kg m^2], which the table
    # (a link description) leaves out; the simulator and the controller's model both carry it.
    armature: NonNegativeFloat = 0.0


class UrdfArm(Strict):
    """An arm that is part of the robot's URDF (mounted where the URDF puts it)."""

    joints: tuple[str, ...] = Field(min_length=3, description="the arm's joint names, from the trunk out")
    locked: dict[str, Finite] = Field(default={}, description="URDF joints held fixed at these angles [rad] "
                                                              "(locked in the model, e.g. a gripper)")
    ee_frame: str = Field(description="the URDF frame the EE point is fixed to")
    ee_pos: Vec3 = Field(description="the EE point (tool flange, wrist F/T sensor) in that frame [m]")


class TemplateScale(Strict):
    """How the paper's templates and the envs' specs scale to this robot: the base template's mass follows the
    robot's (the paper's 92 kg is HyQ + Gen3's), at the same base stiffness and damping ratio (so a damping
    scales with the square root of the mass); the EE's template and the pushes stay the paper's."""

    base_mass_scale: Annotated[float, Field(gt=0.0, le=10.0, description="this robot's base mass / HyQ + Gen3's")]

    def base(self, mass: float, damping: float) -> tuple[float, float]:
        """(mass [kg], damping [N s/m]) of a paper base template on this robot."""
        return mass * self.base_mass_scale, damping * self.base_mass_scale**0.5


class RobotConfig(Strict):
    """A quadrupedal manipulator: what `configs/robots/<name>.yaml` holds (the model builder reads nothing else).

    The legs are listed in the gait's order: left front, left hind, right front, right hind (the trot pairs legs 0
    and 3, then 1 and 2)."""

    name: str = Field(description="the robot's name (its file in configs/robots/)")
    urdf: str = Field(description="the URDF, relative to example-robot-data's robots folder")
    legs: tuple[LegSpec, LegSpec, LegSpec, LegSpec] = Field(description="lf, lh, rf, rh")
    foot_radius: Annotated[float, Field(gt=0.0, le=0.2, description="collision sphere of each foot [m]")]
    fall_height: Annotated[float, Field(gt=0.0, le=2.0, description="a base below this height [m] has fallen")]
    trunk_half_size: Vec3 = Field(description="the trunk's collision box, half sizes [m]")
    leg_radius: Annotated[float, Field(gt=0.0, le=0.2, description="capsule radius of the leg links [m]")]
    arm_radius: Annotated[float, Field(gt=0.0, le=0.2, description="capsule radius of the arm links [m]")]
    arm: TableArm | UrdfArm
    template: TemplateScale
    controller: dict[str, Any] = Field(default={}, description="configs/controller.yaml's keys that differ for this "
                                                                 "robot (the env's and the user's overrides win)")
    plant: dict[str, Any] = Field(description="the realistic plant's values (`realistic`) and the envs' ranges "
                                              "(`ranges`) for this robot: quadmanip_gym.sim.plant_params")
    env: dict[str, Any] = Field(description="configs/envs.yaml's keys measured on this robot (its gait box, its push "
                                            "caps), between envs.yaml's `common` and each env's section")
    timestep: Annotated[float, Field(gt=0.0, le=0.01, description="simulation step [s]")]
    friction: Annotated[float, Field(gt=0.0, le=2.0, description="foot-floor Coulomb coefficient")]
    leg_posture: tuple[Finite, ...] = Field(description="standing joint angles [rad], the legs' joints in order")
    arm_posture: tuple[Finite, ...] = Field(description="working posture [rad], the arm's joints in order")
    contact: ContactConfig
    visual_meshes: bool = Field(description="draw the robot with its URDF's meshes (converted once, cached); looks only")

    @model_validator(mode="after")
    def _postures_fit(self):
        n_legs = sum(len(leg.joints) for leg in self.legs)
        if len(self.leg_posture) != n_legs:
            raise ValueError(f"leg_posture has {len(self.leg_posture)} angles; the legs have {n_legs} joints")
        n_arm = len(self.arm_joints)
        if len(self.arm_posture) != n_arm:
            raise ValueError(f"arm_posture has {len(self.arm_posture)} angles; the arm has {n_arm} joints")
        return self

    @property
    def leg_joints(self) -> list[str]:
        return [j for leg in self.legs for j in leg.joints]

    @property
    def foot_frames(self) -> list[str]:
        return [leg.foot for leg in self.legs]

    @property
    def arm_joints(self) -> list[str]:
        """The arm's joint names in the built model, from its base out."""
        if isinstance(self.arm, UrdfArm):
            return list(self.arm.joints)
        return [f"{self.arm.prefix}{name}" for name in table_joints(self.arm.table)]


def arm_table(name: str) -> dict:
    """An arm's kinematic and inertial parameters shipped with the package (quadmanip_gym/sim/assets/<name>.yaml)."""
    path = resources.files("quadmanip_gym.sim") / "assets" / f"{name}.yaml"
    if not path.is_file():
        raise ConfigError(f"no arm table {name!r} in quadmanip_gym/sim/assets")
    return yaml.safe_load(path.read_text())


def table_joints(name: str) -> list[str]:
    """The actuated joints' names of an arm table, from its base out."""
    return [link["joint"]["name"] for link in arm_table(name)["links"] if link["joint"] is not None]


DEFAULT_ROBOT = "hyq_gen3"


def robot_names() -> list[str]:
    """The shipped robots (configs/robots/<name>.yaml)."""
    return sorted(p.name.removesuffix(".yaml") for p in (resources.files("configs") / "robots").iterdir()
                  if p.name.endswith(".yaml"))


def load_robot_config(name_or_path: str | Path = DEFAULT_ROBOT, **overrides) -> RobotConfig:
    """A robot: a shipped one by name (configs/robots/<name>.yaml) or a YAML file."""
    path = Path(name_or_path)
    if not (path.suffix in (".yaml", ".yml") and path.exists()):
        if str(name_or_path) not in robot_names():
            raise ConfigError(f"no robot {name_or_path!s}: neither a YAML file nor a shipped robot {robot_names()}")
        path = resources.files("configs") / "robots" / f"{name_or_path}.yaml"
        return validate(RobotConfig, (yaml.safe_load(path.read_text()) or {}) | overrides, f"robots/{name_or_path}.yaml")
    return load(RobotConfig, path, **overrides)
