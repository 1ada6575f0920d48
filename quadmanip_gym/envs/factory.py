"""The envs' factory, registered with Gymnasium (`gym.make` calls it): the edge where an env's YAML is read
into the typed objects `QuadManipEnv` takes."""

from __future__ import annotations

from controllers.params import ControllerParams
from quadmanip_gym.config import EnvConfig, load, load_env_config
from quadmanip_gym.envs.env import EnvSetup, QuadManipEnv
from quadmanip_gym.errors import ConfigError
from quadmanip_gym.robots import DEFAULT_ROBOT, load_robot_config
from quadmanip_gym.sim.plant_params import load_plant, load_plant_ranges
from quadmanip_gym.sim.robot import build_robot

ENV_KWARGS = ("render_mode", "rerun", "render_fps", "render_realtime", "rerun_every")  # QuadManipEnv's own


def scaled_spec(cfg: EnvConfig, base_mass_scale: float) -> EnvConfig:
    """The env config on a robot whose base template's mass scales by `base_mass_scale` (its spec's base masses)."""
    low, high = cfg.spec.base_mass
    spec = cfg.spec.model_copy(update={"base_mass": (low * base_mass_scale, high * base_mass_scale)})
    return cfg.model_copy(update={"spec": spec})


def env_config(env_id: str, env_kwargs: dict | None = None) -> EnvConfig:
    """The env config `make_env(env_id, **env_kwargs)` starts from (on env_kwargs' robot; its keys that are not the
    robot's or the env class's replace the env's), before the robot's scaling."""
    kwargs = env_kwargs or {}
    skip = {"robot", "controller_config", "controller_overrides", *ENV_KWARGS}
    robot_env = load_robot_config(kwargs.get("robot", DEFAULT_ROBOT)).env
    return load_env_config(env_id, robot_env, **{k: v for k, v in kwargs.items() if k not in skip})


def controller_params(robot_config, cfg: EnvConfig, controller_config: str = "controller",
                      overrides: dict | None = None) -> ControllerParams:
    """The controller's settings of an env: `configs/<controller_config>.yaml` with the robot's, the env config's and
    `overrides` keys replaced, in that order."""
    return load(ControllerParams, controller_config, **(robot_config.controller | cfg.controller | (overrides or {})))


def make_env(env_id: str = "QuadManip-Stance-v0", config: EnvConfig | None = None, robot: str = DEFAULT_ROBOT,
             controller_config: str = "controller", controller_overrides: dict | None = None, **kwargs
             ) -> QuadManipEnv:
    """The registered factory (what `gym.make` calls): the env id's section of `configs/envs.yaml` (or `config`),
    the robot (a shipped one by name, configs/robots/, or a YAML path), the controller's settings with the robot's, the env's and `controller_overrides`, the plant's profile and
    ranges; keyword arguments that are `QuadManipEnv`'s go to it (render_mode, rerun, ...), the others replace
    keys of the env config (e.g. episode_duration=3).

    Args:
        controller_overrides: keys of `configs/controller.yaml` to replace, e.g. {"hot_path": "numpy"}.
    """
    env_kwargs = {k: kwargs.pop(k) for k in list(kwargs) if k in ENV_KWARGS}
    if config is not None and kwargs:
        raise ConfigError(f"{env_id}: pass either config or keyword overrides, not both")
    robot = build_robot(load_robot_config(robot))
    cfg = config if config is not None else load_env_config(env_id, robot.config.env, **kwargs)
    params = controller_params(robot.config, cfg, controller_config, controller_overrides)
    cfg = scaled_spec(cfg, robot.config.template.base_mass_scale)
    setup = EnvSetup(env_id, cfg, robot, params,
                     load_plant("ideal" if cfg.plant == "ideal" else "realistic", robot.config),
                     load_plant_ranges(robot.config))
    return QuadManipEnv(setup, **env_kwargs)
