"""What an episode is about: the spec the user asks for, the push, the walking command.

Each is sampled from the env's config (`configs/envs.yaml`) or pinned by `reset(options=...)`,
which is checked against the same ranges.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import TypeAdapter, ValidationError

from controllers.params import ImpedanceParams, damping
from quadmanip_gym.config import EnvConfig, validate
from quadmanip_gym.envs.layout import SPEC_KEYS
from quadmanip_gym.errors import ConfigError, OptionError
from quadmanip_gym.sim.plant_params import PlantParams
from quadmanip_gym.sim.pushes import ChirpForce, ForceProfile, ImpulseForce, RampForce, StepForce
from quadmanip_gym.terrain import parse_terrain

OPTION_KEYS = ("spec", "force", "command", "plant", "terrain")
LOG_SAMPLED = {"base_mass", "base_stiffness", "ee_mass", "ee_stiffness"}
_FORCE = TypeAdapter(ForceProfile)


def impedance(gains: dict[str, float]) -> ImpedanceParams:
    """The template of six gains (masses [kg], stiffnesses [N/m], damping ratios): D = 2 zeta sqrt(M K)."""
    g = gains
    return ImpedanceParams(
        base_mass=g["base_mass"], base_stiffness=g["base_stiffness"],
        base_damping=float(damping(g["base_mass"], g["base_stiffness"], g["base_damping_ratio"])),
        ee_mass=g["ee_mass"], ee_stiffness=g["ee_stiffness"],
        ee_damping=float(damping(g["ee_mass"], g["ee_stiffness"], g["ee_damping_ratio"])),
    )


def push_magnitude(profile) -> float:
    """[N] the push's magnitude (a chirp's amplitude)."""
    return float(profile.amplitude if isinstance(profile, ChirpForce) else profile.magnitude)


def renderable_force(cfg: EnvConfig, spec: dict[str, float]) -> float:
    """[N] the largest push the spec's template can ask of the arm (the config's documented caps).

    Under a step F the critically damped EE spring peaks at F / (e sqrt(K_e M_e)) relative to the
    base and deflects F / K_e; the caps bound both."""
    f = cfg.force
    speed_cap = f.max_template_speed * math.e * math.sqrt(spec["ee_stiffness"] * spec["ee_mass"])
    return min(speed_cap, f.max_ee_deflection * spec["ee_stiffness"])


def clamp_to_renderable(cfg: EnvConfig, gains: dict[str, float], magnitude: float) -> tuple[dict[str, float], list[str]]:
    """Commanded EE gains raised to what the push may ask of the arm (the same caps as `renderable_force`):
    K_e >= F / max_ee_deflection, then M_e >= (F / (e max_template_speed))^2 / K_e. Returns the gains and
    the names it raised (measured: a soft commanded EE under a push near the cap failed QPs)."""
    f = cfg.force
    out, clamped = dict(gains), []
    min_stiffness = magnitude / f.max_ee_deflection
    if out["ee_stiffness"] < min_stiffness:
        out["ee_stiffness"], clamped = min_stiffness, clamped + ["ee_stiffness"]
    min_mass = (magnitude / (math.e * f.max_template_speed)) ** 2 / out["ee_stiffness"]
    if out["ee_mass"] < min_mass:
        out["ee_mass"], clamped = min_mass, clamped + ["ee_mass"]
    return out, clamped


def clamp_gait(cfg: EnvConfig, values: dict[str, float]) -> tuple[dict[str, float], list[str]]:
    """A trot's gait raised out of the box's unsafe corner (measured under the suite's chirps, NOTES.md
    session 8): the step frequency to at least `actions.min_step_frequency`, then the duty factor until a
    swing (= a two-foot support phase), (1 - df) / fs, lasts at most `actions.max_swing_duration`.
    Returns the values and the names it raised."""
    if "duty_factor" not in values:
        return dict(values), []
    a, out, clamped = cfg.actions, dict(values), []
    if out["step_frequency"] < a.min_step_frequency:
        out["step_frequency"], clamped = a.min_step_frequency, ["step_frequency"]
    min_df = 1.0 - a.max_swing_duration * out["step_frequency"]
    if out["duty_factor"] < min_df - 1e-12:
        out["duty_factor"], clamped = min(min_df, a.duty_factor[1]), clamped + ["duty_factor"]
    return out, clamped


def sample_spec(rng: np.random.Generator, cfg: EnvConfig) -> dict[str, float]:
    out = {}
    for key in SPEC_KEYS:
        low, high = getattr(cfg.spec, key)
        out[key] = float(math.exp(rng.uniform(math.log(low), math.log(high)))) if key in LOG_SAMPLED \
            else float(rng.uniform(low, high))
    return out


def _direction(rng: np.random.Generator, which: str) -> tuple[float, float, float]:
    if which in ("x", "y", "z"):
        d = np.zeros(3)
        d["xyz".index(which)] = rng.choice([-1.0, 1.0])
    elif which == "diagonal":
        d = np.array([rng.choice([-1.0, 1.0]), rng.choice([-1.0, 1.0]), 0.0]) / math.sqrt(2.0)
    else:
        d = rng.normal(size=3)
        if which == "xy":
            d[2] = 0.0
        d = d / np.linalg.norm(d)
    return tuple(float(x) for x in d)


def sample_force(rng: np.random.Generator, cfg: EnvConfig, spec: dict[str, float]):
    """A push from the config's distribution, its magnitude capped at the spec's renderable force."""
    f = cfg.force
    kind = f.kinds[int(rng.integers(len(f.kinds)))]
    magnitude = min(float(rng.uniform(*f.magnitude)), renderable_force(cfg, spec))
    onset = float(rng.uniform(*f.onset))
    direction = _direction(rng, f.directions)
    if kind == "step":
        return StepForce(magnitude=magnitude, direction=direction, onset=onset)
    if kind == "impulse":
        return ImpulseForce(magnitude=magnitude, direction=direction, onset=onset,
                            duration=float(rng.uniform(*f.impulse_duration)))
    if kind == "ramp":
        return RampForce(magnitude=magnitude, direction=direction, onset=onset, rise=float(rng.uniform(*f.ramp_rise)))
    axis = "xyz"[int(np.argmax(np.abs(direction)))]
    return ChirpForce(amplitude=magnitude, axis=axis, f0=0.0, f1=float(rng.uniform(*f.chirp_frequency)),
                      duration=max(cfg.episode_duration - onset, 0.1), onset=onset)


def sample_plant(rng: np.random.Generator, profile: PlantParams, ranges: dict[str, tuple[float, float]],
                 randomise: bool, pinned: dict) -> tuple[PlantParams, int]:
    """This episode's plant and its noise seed: the profile, each ranged value drawn uniformly (`randomise`),
    then the pinned values (`check_plant`'s). The ideal profile with nothing pinned draws nothing."""
    if profile.ideal and not randomise and not pinned:
        return profile, 0
    data = profile.model_dump()
    for name, (low, high) in ranges.items():
        group, key = name.split(".")
        if randomise:
            value = float(rng.uniform(low, high))
            data[group][key] = int(round(value)) if isinstance(data[group][key], int) else value
    for name, value in pinned.items():
        if name == "sensor_fault":
            data[name] = value
        else:
            group, key = name.split(".")
            data[group][key] = value
    return PlantParams.model_validate(data), int(rng.integers(2**31))


def sample_command(rng: np.random.Generator, cfg: EnvConfig) -> np.ndarray:
    return np.array([rng.uniform(*cfg.command_speed), rng.uniform(*cfg.command_lateral)])


def check_options(options: dict | None, cfg: EnvConfig, env_id: str,
                  plant_ranges: dict[str, tuple[float, float]] | None = None) -> dict:
    """Validated reset options: {"spec": {key: value}, "force": {profile fields}, "command": [vx, vy],
    "plant": {group: {key: value}} (or {"group.key": value}), checked against `plant_ranges`, "terrain": a
    quadmanip_gym.terrain spec (a kind's name, a dict)}.

    A spec may name some of its six keys (the others are sampled); every value must lie in the
    env's spec range. The force is a force profile's own fields (`kind` picks which). The command
    must lie in the env's command ranges (trot only).
    """
    if options is None:
        return {}
    _check_keys(options, OPTION_KEYS, "reset option", env_id)
    out = {}
    if "spec" in options:
        out["spec"] = _check_spec(options["spec"], cfg, env_id)
    if "force" in options:
        try:
            out["force"] = _FORCE.validate_python(options["force"])
        except ValidationError as err:
            problems = "; ".join(f"{'.'.join(map(str, e['loc'])) or 'force'}: {e['msg']}" for e in err.errors())
            raise OptionError(f"{env_id}: bad force option {options['force']!r}: {problems} (kinds: step, impulse, "
                              f"ramp with magnitude, direction, onset; impulse duration; ramp rise; chirp amplitude, "
                              f"axis, f0, f1, duration, onset)") from None
    if "command" in options:
        out["command"] = _check_command(options["command"], cfg, env_id)
    if "plant" in options:
        out["plant"] = check_plant(options["plant"], plant_ranges or {}, env_id)
    if "terrain" in options:
        try:
            out["terrain"] = parse_terrain(options["terrain"])
        except ConfigError as err:
            raise OptionError(f"{env_id}: bad terrain option: {err}") from None
    return out


def check_plant(plant, ranges: dict[str, tuple[float, float]], env_id: str) -> dict:
    """Pinned plant values, flat ("sensor.delay_ms": 3.0): each a ranged value within its range, or
    "sensor_fault" (a quadmanip_gym.sim.plant.SensorFault's fields)."""
    if not isinstance(plant, dict):
        raise OptionError(f"{env_id}: the plant option must be a dict, got {plant!r}")
    flat = {}
    for key, value in plant.items():
        if isinstance(value, dict) and key != "sensor_fault":
            flat |= {f"{key}.{k}": v for k, v in value.items()}
        else:
            flat[key] = value
    valid = [*ranges, "sensor_fault"]
    out = {}
    for name, value in flat.items():
        if name not in valid:
            raise OptionError(f"{env_id}: unknown plant option {name!r}; valid: {', '.join(valid)}")
        if name == "sensor_fault":
            try:
                out[name] = validate(PlantParams, {name: value}, "plant option").sensor_fault.model_dump()
            except ConfigError as err:
                raise OptionError(f"{env_id}: bad plant option sensor_fault: {err}") from None
            continue
        low, high = ranges[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
            raise OptionError(f"{env_id}: plant {name} = {value!r} is outside its range [{low}, {high}]")
        out[name] = float(value)
    return out


def _check_keys(mapping, valid: tuple[str, ...], what: str, env_id: str) -> None:
    if not isinstance(mapping, dict):
        raise OptionError(f"{env_id}: {what}s must be a dict with keys {list(valid)}, got {mapping!r}")
    unknown = sorted(set(mapping) - set(valid))
    if unknown:
        raise OptionError(f"{env_id}: unknown {what}(s) {unknown}; valid keys: {list(valid)}")


def _check_spec(spec, cfg: EnvConfig, env_id: str) -> dict[str, float]:
    _check_keys(spec, SPEC_KEYS, "spec key", env_id)
    out = {}
    for key, value in spec.items():
        low, high = getattr(cfg.spec, key)
        if not isinstance(value, (int, float)) or not (low <= value <= high):
            raise OptionError(f"{env_id}: spec {key} = {value!r} is outside its range [{low}, {high}]")
        out[key] = float(value)
    return out


def _check_command(command, cfg: EnvConfig, env_id: str) -> np.ndarray:
    if cfg.mode != "trot":
        raise OptionError(f"{env_id}: a command option needs a trotting env (mode 'trot'); this one stands")
    c = np.asarray(command, dtype=float) if isinstance(command, (list, tuple, np.ndarray)) else np.array([np.nan])
    if c.shape != (2,):
        raise OptionError(f"{env_id}: the command option must be [vx, vy] in m/s, got {command!r}")
    for value, (low, high), name in ((c[0], cfg.command_speed, "vx"), (c[1], cfg.command_lateral, "vy")):
        if not (low <= value <= high):
            raise OptionError(f"{env_id}: command {name} = {value} m/s is outside its range [{low}, {high}]")
    return c
