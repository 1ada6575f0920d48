"""Config files (YAML in `configs/`) validated into typed objects.

This is the edge where YAML is read; library classes take the typed objects.
A bad value fails with `ConfigError` naming the file, the field and the valid range.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Annotated, Literal, TypeVar

import yaml
from pydantic import BeforeValidator, Field, ValidationError, model_validator

from controllers.params import Strict
from quadmanip_gym.errors import ConfigError
from quadmanip_gym.terrain import Flat, Terrain, parse_terrain

Finite = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = tuple[Finite, Finite, Finite]

ModelT = TypeVar("ModelT", bound=Strict)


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
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as err:  # malformed, or a tag safe_load refuses (e.g. !!python/object)
        raise ConfigError(f"config {name_or_path!s} is not safe, readable YAML: {' '.join(str(err).split())}") from err
    if not isinstance(data, dict):
        raise ConfigError(f"config {name_or_path!s} must be a mapping, got {type(data).__name__}")
    return data


def load(model: type[ModelT], name_or_path: str | Path, **overrides) -> ModelT:
    """Read and validate a config; keyword overrides replace top-level keys."""
    data = read_yaml(name_or_path) | overrides
    return validate(model, data, str(name_or_path))


def _ordered(pair, name="range"):
    if pair[0] > pair[1]:
        raise ValueError(f"{name} must be (low, high) with low <= high, got {pair}")
    return pair


PositivePair = Annotated[tuple[Annotated[float, Field(gt=0, allow_inf_nan=False)], Annotated[float, Field(gt=0, allow_inf_nan=False)]], Field()]
FinitePair = tuple[Finite, Finite]


class ActionRanges(Strict):
    """Range of each action entry; [-1, 1] maps onto it (log-uniformly for the gain scales).

    A gain scale is the commanded gain over the episode's spec (1 at the zero action)."""

    @model_validator(mode="after")
    def _scales_around_one(self):
        for name in type(self).model_fields:
            if name.endswith("_scale") and not getattr(self, name)[0] <= 1.0 <= getattr(self, name)[1]:
                raise ValueError(f"{name} must be a range [low <= 1, high >= 1] (1 = the spec), got {getattr(self, name)}")
        return self

    base_mass_scale: PositivePair
    base_stiffness_scale: PositivePair
    base_damping_ratio_scale: PositivePair
    ee_mass_scale: PositivePair
    ee_stiffness_scale: PositivePair
    ee_damping_ratio_scale: PositivePair
    duty_factor: tuple[Annotated[float, Field(ge=0.5, lt=0.95)], Annotated[float, Field(ge=0.5, lt=0.95)]]
    step_frequency: tuple[Annotated[float, Field(gt=0.2, le=4.0)], Annotated[float, Field(gt=0.2, le=4.0)]]
    min_step_frequency: Annotated[float, Field(gt=0.2, le=4.0, description="[Hz] trot: fs raised to this")]
    max_swing_duration: Annotated[float, Field(gt=0.05, le=2.0, description="[s] trot: (1 - df) / fs at most this")]

    @model_validator(mode="after")
    def _ordered(self):
        for name in type(self).model_fields:
            if name not in ("min_step_frequency", "max_swing_duration"):
                _ordered(getattr(self, name), name)
        return self


class SpecRanges(Strict):
    """The template a user may ask for: each gain's range (masses and stiffnesses sampled log-uniformly)."""

    base_mass: PositivePair
    base_stiffness: PositivePair
    base_damping_ratio: PositivePair
    ee_mass: PositivePair
    ee_stiffness: PositivePair
    ee_damping_ratio: PositivePair

    @model_validator(mode="after")
    def _ordered(self):
        for name in type(self).model_fields:
            _ordered(getattr(self, name), name)
        return self


class ForceDistribution(Strict):
    """Random EE force profiles, one per episode."""

    kinds: Annotated[list[Literal["step", "impulse", "ramp", "chirp"]], Field(min_length=1)]
    magnitude: tuple[Annotated[float, Field(ge=0, le=500)], Annotated[float, Field(ge=0, le=500)]]
    directions: Literal["x", "y", "z", "xy", "diagonal", "xyz"]
    onset: tuple[Annotated[float, Field(ge=0)], Annotated[float, Field(ge=0)]]
    chirp_frequency: PositivePair
    impulse_duration: PositivePair
    ramp_rise: PositivePair
    max_template_speed: Annotated[float, Field(gt=0, le=10, description="[m/s] cap on the spec's EE speed")]
    max_ee_deflection: Annotated[float, Field(gt=0, le=1, description="[m] cap on the spec's EE spring deflection")]

    @model_validator(mode="after")
    def _ordered(self):
        for name in ("magnitude", "onset", "chirp_frequency", "impulse_duration", "ramp_rise"):
            _ordered(getattr(self, name), name)
        return self


NonNegative = Annotated[float, Field(ge=0)]


class RewardWeights(Strict):
    """The reward's weights, one per term of `info["reward_terms"]` (same names)."""

    render_base: Annotated[float, Field(ge=0, description="per unit of dimensionless base error per second")]
    render_ee: Annotated[float, Field(ge=0, description="per unit of dimensionless EE error per second")]
    energy: Annotated[float, Field(ge=0, description="per joule of the actuators' mechanical work")]
    fall: NonNegative
    qp_failures: Annotated[float, Field(ge=0, description="per tick whose primary QP solve failed")]
    saturation: Annotated[float, Field(ge=0, description="per fraction of a segment's ticks at a torque limit")]
    speed_limit: Annotated[float, Field(ge=0, description="per tick with a joint over its speed limit")] = 0.0
    scale_floor: Annotated[float, Field(gt=0, le=1, description="[m] smallest error scale (weak pushes)")]


def _terrain(value):
    if isinstance(value, (list, tuple)):
        if not value:
            raise ValueError("a list of terrains to draw from needs at least one")
        return tuple(parse_terrain(v) for v in value)
    return value if value == "random" else parse_terrain(value)


class EnvConfig(Strict):
    """One environment id's settings (a section of `configs/envs.yaml` over its `common` part)."""

    mode: Literal["stance", "trot"]
    episode_duration: Annotated[float, Field(gt=0, le=600, description="[s]")]
    segment_duration: Annotated[float, Field(gt=0, le=10, description="[s] one env step in stance")]
    settle: Annotated[float, Field(ge=0, le=5)]
    trot_warmup: Annotated[float, Field(ge=0, le=10, description="[s] of trot before an episode starts")]
    initial_velocity_noise: Annotated[float, Field(ge=0, le=1)]
    command_speed: FinitePair
    command_lateral: FinitePair
    actions: ActionRanges
    spec: SpecRanges
    force: ForceDistribution
    reward: RewardWeights
    max_failures_per_segment: Annotated[int, Field(ge=0)]
    # The plant of each episode (the robot's: configs/robots/<name>.yaml, plant): "ideal" (the simulator itself), "realistic" (its
    # profile) or "random" (the realistic profile with each ranged value drawn per episode).
    plant: Literal["ideal", "realistic", "random"] = "ideal"
    # The shield: raise the commanded EE stiffness and mass to what the push may ask of the arm
    # (sampling.clamp_to_renderable; info["clamped"]). False commands the action's gains as they are, e.g. to
    # measure what the shield costs where it binds.
    shield: bool = True
    # The ground (quadmanip_gym.terrain): a kind's name or spec, "random" (a kind and its values drawn per episode
    # over their whole ranges) or a list of specs (one drawn per episode, with a fresh layout seed).
    terrain: Annotated[Terrain | Literal["random"] | tuple[Terrain, ...], BeforeValidator(_terrain)] = Flat()
    # With terrain "random" or a list: the share of episodes whose terrain is drawn, the rest flat.
    terrain_share: Annotated[float, Field(ge=0, le=1)] = 1.0
    # Keys of configs/controller.yaml this env's controller replaces (the env's `controller_overrides` win).
    controller: dict[str, Annotated[float | str | bool | None, Field()]] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _ordered(self):
        _ordered(self.command_speed, "command_speed")
        _ordered(self.command_lateral, "command_lateral")
        return self


def merge(base: dict, update: dict) -> dict:
    """`base` updated by `update`, nested dicts merged key by key."""
    out = dict(base)
    for key, value in update.items():
        out[key] = merge(base[key], value) if isinstance(value, dict) and isinstance(base.get(key), dict) else value
    return out


def load_section(model: type[ModelT], section: str, name_or_path: str | Path, base: dict | None = None,
                 **overrides) -> ModelT:
    """One section of a sectioned config file: `common` merged with `base`, then with `section`, then keyword
    overrides (nested dicts merge key by key), validated into `model`."""
    data = read_yaml(name_or_path)
    if section not in data:
        known = sorted(k for k in data if k != "common")
        raise ConfigError(f"no section for env {section!r} in {name_or_path}; known: {', '.join(known)}")
    merged = merge(merge(merge(data.get("common", {}), base or {}), data[section] or {}), overrides)
    return validate(model, merged, f"{name_or_path}[{section}]")


def load_env_config(env_id: str, robot_env: dict, name_or_path: str | Path = "envs", **overrides) -> EnvConfig:
    """The config of one env id (`configs/envs.yaml`) on a robot: its `env:` keys (quadmanip_gym.robots.RobotConfig.env:
    its gait box and push caps) sit between `common` and the id's section (quadmanip_gym.envs.factory.env_config
    reads them from a robot's name)."""
    return load_section(EnvConfig, env_id, name_or_path, base=robot_env, **overrides)
