"""Train a tuner: Stable-Baselines3 (PPO or SAC) over a quadmanip env, with checkpoints and resume.

A checkpoint folder holds `model.zip` (SB3), `vecnormalize.pkl` (observation/reward
statistics), `rng.pkl` (Python, NumPy, torch and per-env RNG streams), `meta.json` (env id,
layouts, step count, simulated seconds), `learning_curve.csv`, `policy.npz` (the deterministic action as a
NumPy forward pass, agents.export: what runs without torch) and, for SAC, `replay_buffer.pkl`
(without it, a resumed SAC run refills its buffer with random actions before updating). Loading one unpickles
(SB3 and these files): checkpoints are trusted input only.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.vec_env import VecEnvWrapper

from agents.callbacks import Checkpoint, LearningCurve, ProgressBar, StopOnSignal
from agents.common import (
    ALGOS,
    check_compatible,
    load_agent_config,
    make_vec_env,
    read_meta,
    restore_rng,
    save_rng,
    write_meta,
)
from agents.export import export_policy
from agents.jobs import TrainJob
from agents.origin import Origin, make_origin
from agents.paired import Baseline
from agents.tables import families
from quadmanip_gym.envs.factory import env_config
from quadmanip_gym.envs.layout import LAYOUT, action_names, action_ranges, gait_clamp
from quadmanip_gym.errors import ConfigError, UserError
from quadmanip_gym.robots import DEFAULT_ROBOT, load_robot_config


@dataclass
class TrainResult:
    folder: Path
    timesteps: int
    simulated_seconds: float
    wall_seconds: float
    interrupted: bool
    policy: Callable[[np.ndarray], np.ndarray]  # the model as trained, in memory: raw observation -> action


class VecActionOrigin(VecEnvWrapper):
    """A vector env whose actions are a residual policy's: each is mapped about its origin before the env steps,
    at the (raw) observation it was taken at (a table origin picks its vector by the observation's family)."""

    def __init__(self, venv, origin: Origin):
        super().__init__(venv)
        self.origin = origin
        self._observations = None

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(self.origin.to_env(actions, self._observations).astype(actions.dtype))

    def step_wait(self):
        observations, rewards, dones, infos = self.venv.step_wait()
        self._observations = observations  # after a done: the next episode's first (SB3's auto-reset)
        return observations, rewards, dones, infos

    def reset(self):
        self._observations = self.venv.reset()
        return self._observations


def _in_memory_policy(model, venv, origin: Origin | None) -> Callable[[np.ndarray], np.ndarray]:
    """The trained model acting deterministically on raw observations (normalised with the run's statistics),
    its actions mapped through the run's action origin (agents.origin)."""
    from stable_baselines3.common.vec_env import VecNormalize

    def act(observation: np.ndarray) -> np.ndarray:
        obs = venv.normalize_obs(observation) if isinstance(venv, VecNormalize) else observation
        action = model.predict(np.asarray(obs, dtype=np.float32), deterministic=True)[0]
        return action if origin is None else origin.to_env(action, observation)

    return act


def _set_initial_policy(model, algo: str, stds: dict[str, float], n_actions: int, residual: bool) -> None:
    """A new policy's start. A residual tuner's mean action is exactly 0, its origin (the action head zeroed: it
    learns from there; PPO's small initial head and SAC's random one would start it elsewhere). Each entry named in
    `stds` explores with that initial std: PPO's state-independent log std; SAC's log-std head, its weights zeroed
    and its bias set, so the std starts the same in every state and is learned from there."""
    import torch

    names = action_names(trot=n_actions > 6)
    unknown = sorted(set(stds) - set(names))
    if unknown:
        raise ConfigError(f"initial_action_std: unknown action entries {unknown}; this env's are {list(names)}")
    if getattr(model, "use_sde", False) and (stds or residual):
        raise ConfigError("initial_action_std and a residual's start are for policies without gSDE (use_sde: false)")
    mean_head = model.policy.action_net if algo == "ppo" else model.actor.mu
    with torch.no_grad():
        if residual:
            mean_head.weight.zero_()
            mean_head.bias.zero_()
        for name, std in stds.items():
            if algo == "ppo":
                model.policy.log_std[names.index(name)] = math.log(std)
            else:
                model.actor.log_std.weight[names.index(name)].zero_()
                model.actor.log_std.bias[names.index(name)] = math.log(std)


REPLAY_BUFFER = "replay_buffer.pkl"  # SAC's transitions, so a resumed run learns from them (tens of MB: not shipped)


def _settings(folder: Path, job: TrainJob) -> tuple:
    """(checkpoint meta or None, env id, algorithm, seed, n_envs, env kwargs): a resumed run's own settings,
    refusing a given one that contradicts the checkpoint."""
    if not job.resume:
        if job.env_id is None:
            raise UserError("an env id is needed to start a run (only --resume reads it from the checkpoint)")
        return None, job.env_id, job.algo or "ppo", job.seed, job.n_envs, job.env_kwargs
    meta = read_meta(folder)
    for name, given in (("env", job.env_id), ("algo", job.algo)):
        recorded = meta["env_id" if name == "env" else name]
        if given is not None and given != recorded:
            raise UserError(f"--{name} {given} contradicts the checkpoint in {folder}, trained with {recorded}; "
                             f"leave --{name} out to resume it")
    env_kwargs = job.env_kwargs or meta.get("env_kwargs") or {}  # given ones start a new stage (_stages)
    return meta, meta["env_id"], meta["algo"], meta["seed"], meta["n_envs"], env_kwargs


def _stages(meta: dict | None, env_kwargs: dict) -> list[dict]:
    """The run's earlier stages: a resume on env kwargs other than the checkpoint's (a curriculum's next stage, e.g.
    a flat-trained policy on a terrain mix) adds the checkpoint's, with the step count it ended at."""
    if meta is None:
        return []
    before, recorded = meta.get("stages", []), meta.get("env_kwargs") or {}
    if env_kwargs == recorded:
        return before
    print(f"resuming at step {meta['num_timesteps']} on other env kwargs: {env_kwargs} (the checkpoint's: {recorded})")
    return before + [{"until_step": meta["num_timesteps"], "env_kwargs": recorded}]


def _origin(meta: dict | None, job: TrainJob, names: list[str]) -> Origin | None:
    """The run's action origin (agents.origin): the checkpoint's on resume (a given one that differs is refused),
    else the job's."""
    given = make_origin(job.action_origin, names)
    if meta is None:
        return given
    recorded = make_origin(meta.get("action_origin"), names)
    if given is not None and (recorded is None or given.meta() != recorded.meta()):
        raise UserError(f"--action-origin {job.action_origin} contradicts the checkpoint's "
                        f"({meta.get('action_origin')}); leave it out to resume")
    return recorded


def _model(algo: str, cfg, venv, seed: int, folder: Path, meta: dict | None, hyperparameters: dict | None,
           residual: bool = False):
    """(model, venv wrapped in VecNormalize if the run normalises, simulated seconds so far): a new model, or
    the checkpoint's with its statistics, replay buffer and RNG streams."""
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecNormalize

    cls = {"ppo": PPO, "sac": SAC}[algo]
    if meta is None:
        if cfg.normalize_observations or cfg.normalize_rewards:
            venv = VecNormalize(venv, norm_obs=cfg.normalize_observations, norm_reward=cfg.normalize_rewards,
                                gamma=getattr(cfg, algo).get("gamma", 0.99))
        model = cls("MlpPolicy", venv, seed=seed, device="cpu", verbose=0,
                    **{**getattr(cfg, algo), **(hyperparameters or {})})
        _set_initial_policy(model, algo, cfg.initial_action_std, venv.action_space.shape[0], residual)
        return model, venv, 0.0
    if (folder / "vecnormalize.pkl").exists():
        venv = VecNormalize.load(str(folder / "vecnormalize.pkl"), venv)
    model = cls.load(folder / "model.zip", env=venv, device="cpu")
    if (folder / REPLAY_BUFFER).exists():
        model.load_replay_buffer(folder / REPLAY_BUFFER)
    elif algo == "sac":  # e.g. a shipped tuner: refill the buffer before updating (random actions, as at the start)
        model.learning_starts += model.num_timesteps
    restore_rng(folder, venv)
    return model, venv, float(meta["simulated_seconds"])


def _save(folder: Path, model, venv, settings: dict) -> None:
    """The resumable state in `folder`: model, SAC's replay buffer, the normalisation statistics, the RNG
    streams and meta.json (the run's `settings`, the step count and the spaces' shapes)."""
    from stable_baselines3.common.vec_env import VecNormalize

    model.save(folder / "model.zip")
    if settings["algo"] == "sac":
        model.save_replay_buffer(folder / REPLAY_BUFFER)
    if isinstance(venv, VecNormalize):
        venv.save(str(folder / "vecnormalize.pkl"))
    save_rng(folder, venv)
    write_meta(folder, settings | {"num_timesteps": int(model.num_timesteps),
                                   "observation_shape": list(venv.observation_space.shape),
                                   "action_shape": list(venv.action_space.shape)})
    export_policy(folder)


def train(job: TrainJob, progress: bool = True) -> TrainResult:
    """Train (or resume, from `job.out`) until `job.timesteps` env steps in total, with a progress bar unless
    `progress` is False; Ctrl-C or SIGTERM saves and stops."""
    import torch

    folder, timesteps, resume = Path(job.out), job.timesteps, job.resume
    meta, env_id, algo, seed, n_envs, env_kwargs = _settings(folder, job)
    cfg = load_agent_config(env_id, job.config)
    if algo not in ALGOS:
        raise UserError(f"algo must be one of {ALGOS}, got {algo!r}")
    if timesteps < 1:
        raise UserError(f"timesteps must be >= 1, got {timesteps}")
    n_envs = n_envs or cfg.n_envs
    torch.set_num_threads(1)
    folder.mkdir(parents=True, exist_ok=True)
    robot = load_robot_config((env_kwargs or {}).get("robot", DEFAULT_ROBOT)).name
    env_cfg = env_config(env_id, env_kwargs)
    names = action_names(env_cfg.mode == "trot")
    origin = _origin(meta, job, names)  # a bad origin is refused before any env is made
    if origin is not None:
        origin.require(families(env_cfg.mode == "trot", env_cfg.command_speed))
    paired = cfg.paired_baseline if meta is None else meta.get("paired_baseline", False)  # a run keeps its own
    venv = make_vec_env(env_id, n_envs, seed, env_kwargs,
                        {"rerun": job.rerun, "rerun_every": job.rerun_every} if job.rerun else None, ray=job.ray,
                        paired=Baseline(origin, len(names)) if paired else None)
    ranges, clamp = action_ranges(env_cfg), gait_clamp(env_cfg)
    if meta is not None:
        check_compatible(meta, env_id, venv.observation_space.shape, venv.action_space.shape, ranges, clamp, robot)
    if origin is not None:
        venv = VecActionOrigin(venv, origin)
    model, venv, simulated = _model(algo, cfg, venv, seed, folder, meta, job.hyperparameters, origin is not None)
    settings = {"env_id": env_id, "robot": robot, "algo": algo, "seed": seed, "n_envs": n_envs,
                "env_kwargs": env_kwargs or {},
                "layout": LAYOUT, "action_ranges": ranges, "gait_clamp": clamp,
                "action_origin": None if origin is None else origin.meta(), "paired_baseline": paired,
                "stages": _stages(meta, env_kwargs or {})}

    def save(simulated_seconds: float) -> None:
        _save(folder, model, venv, settings | {"simulated_seconds": simulated_seconds})

    remaining = timesteps - int(model.num_timesteps)
    curve, stop = LearningCurve(folder, simulated), StopOnSignal()
    callbacks = [curve, Checkpoint(save, cfg.checkpoint_every, curve), stop] + ([ProgressBar(timesteps, curve)] if progress else [])
    start = time.perf_counter()
    try:
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=CallbackList(callbacks), reset_num_timesteps=not resume)
    finally:  # also after an error inside learn(), where SB3 skips the callbacks' training end
        stop.restore()
        curve.close()
        save(curve.simulated)
        venv.close()
    return TrainResult(folder, int(model.num_timesteps), curve.simulated, time.perf_counter() - start, stop.stopped,
                       _in_memory_policy(model, venv, origin))
