"""Config files (YAML in `configs/`) validated into typed objects.

This is the edge where YAML is read; library classes take the typed objects.
A bad value fails with `ConfigError` naming the file, the field and the valid range.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Annotated, Literal, TypeVar

import yaml
from pydantic import Field, ValidationError

from controllers.params import Strict

Finite = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = tuple[Finite, Finite, Finite]

ModelT = TypeVar("ModelT", bound=Strict)


class ConfigError(ValueError):
    """A config value is missing, unknown or out of its valid range."""


class MountPose(Strict):
    """Pose of the arm's base_link in the trunk frame."""

    pos: Vec3 = Field(description="position [m] in the trunk frame")
    rpy: Vec3 = Field(description="roll, pitch, yaw [rad] (fixed axes x-y-z)")


class ContactConfig(Strict):
    """MuJoCo contact solver settings that keep stance feet from creeping."""

    cone: Literal["pyramidal", "elliptic"]
    impratio: Annotated[float, Field(ge=1.0, le=1000.0)]
    noslip_iterations: Annotated[int, Field(ge=0, le=100)]


class RobotConfig(Strict):
    """The HyQ + Gen3 model: what `configs/robot.yaml` holds."""

    timestep: Annotated[float, Field(gt=0.0, le=0.01, description="simulation step [s]")]
    friction: Annotated[float, Field(gt=0.0, le=2.0, description="foot-floor Coulomb coefficient")]
    mount: MountPose
    leg_posture: Annotated[
        tuple[Finite, ...],
        Field(min_length=12, max_length=12, description="standing joint angles [rad], legs lf, lh, rf, rh x (haa, hfe, kfe)"),
    ]
    arm_posture: Annotated[
        tuple[Finite, ...], Field(min_length=7, max_length=7, description="working posture [rad], Gen3 joints 1-7")
    ]
    contact: ContactConfig


def _format(err: ValidationError, source: str) -> str:
    lines = [f"invalid config {source}:"]
    for e in err.errors():
        where = ".".join(str(p) for p in e["loc"]) or "(top level)"
        got = f" (got {e['input']!r})" if "input" in e and e["type"] != "missing" else ""
        lines.append(f"  {where}: {e['msg']}{got}")
    return "\n".join(lines)


def validate(model: type[ModelT], data: dict, source: str = "") -> ModelT:
    """Validate a mapping into `model`, raising ConfigError with every bad field named."""
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format(err, source or model.__name__)) from None


def read_yaml(name_or_path: str | Path) -> dict:
    """Read a YAML mapping from a file path, or by name from the shipped `configs/` package."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") and path.exists():
        text = path.read_text()
    else:
        stem = path.name if path.suffix else f"{path.name}.yaml"
        shipped = resources.files("configs") / stem
        if not shipped.is_file():
            raise ConfigError(f"no config file {name_or_path!s} (neither a path nor a shipped config)")
        text = shipped.read_text()
    data = yaml.safe_load(text) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"config {name_or_path!s} must be a mapping, got {type(data).__name__}")
    return data


def load(model: type[ModelT], name_or_path: str | Path, **overrides) -> ModelT:
    """Read and validate a config; keyword overrides replace top-level keys."""
    data = read_yaml(name_or_path) | overrides
    return validate(model, data, str(name_or_path))


def load_robot_config(name_or_path: str | Path = "robot", **overrides) -> RobotConfig:
    """The robot config (default: the shipped `configs/robot.yaml`)."""
    return load(RobotConfig, name_or_path, **overrides)
