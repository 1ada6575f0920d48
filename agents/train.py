"""Train a tuner: Stable-Baselines3 (PPO or SAC) over a quadmanip env, with checkpoints and resume.

A checkpoint folder holds `model.zip` (SB3), `vecnormalize.pkl` (observation/reward
statistics), `rng.pkl` (Python, NumPy, torch and per-env RNG streams), `meta.json` (env id,
layouts, step count, simulated seconds), `learning_curve.csv` and, for SAC, `replay_buffer.pkl`
(without it, a resumed SAC run refills its buffer with random actions before updating). Loading one unpickles
(SB3 and these files): checkpoints are trusted input only.
"""

from __future__ import annotations

import csv
import math
import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from quadmanip_gym.config import ConfigError, UserError, load_env_config
from quadmanip_gym.envs import action_ranges, gait_clamp
from quadmanip_gym.layout import LAYOUT, action_names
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


@dataclass
class TrainResult:
    folder: Path
    timesteps: int
    simulated_seconds: float
    wall_seconds: float
    interrupted: bool
    policy: Callable[[np.ndarray], np.ndarray]  # the model as trained, in memory: raw observation -> action


def _in_memory_policy(model, venv) -> Callable[[np.ndarray], np.ndarray]:
    """The trained model acting deterministically on raw observations (normalised with the run's statistics)."""
    from stable_baselines3.common.vec_env import VecNormalize

    def act(observation: np.ndarray) -> np.ndarray:
        obs = venv.normalize_obs(observation) if isinstance(venv, VecNormalize) else observation
        return model.predict(np.asarray(obs, dtype=np.float32), deterministic=True)[0]

    return act


class TrainingMonitor(BaseCallback):
    """Counts simulated seconds, writes the learning curve, checkpoints, and drives a progress bar."""

    def __init__(self, save, folder: Path, every: int, simulated: float, total: int, progress: bool):
        super().__init__()
        self.save, self.folder, self.every = save, folder, every
        self.simulated = simulated
        self.total, self.progress = total, progress
        self._since_save = 0
        self._render_errors: list[float] = []
        self._bar = None
        self._curve = open(folder / "learning_curve.csv", "a", newline="")
        self._writer = csv.writer(self._curve)
        if self._curve.tell() == 0:
            self._writer.writerow(["timesteps", "simulated_s", "episode_reward", "episode_steps", "render_error"])

    def _on_training_start(self) -> None:
        if self.progress:
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, initial=self.num_timesteps, unit="step", desc="train")

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            self.simulated += info.get("segment_seconds", 0.0)
            self._render_errors.append(info.get("render_error", np.nan))
            episode = info.get("episode")
            if episode is not None:
                self._writer.writerow([self.num_timesteps, f"{self.simulated:.3f}", f"{episode['r']:.4f}", episode["l"],
                                       f"{np.nanmean(self._render_errors[-episode['l']:]):.4f}"])
        n = len(self.locals["infos"])
        self._since_save += n
        if self._bar is not None:
            self._bar.update(n)
            self._bar.set_postfix(sim=f"{self.simulated:.0f}s", render=f"{np.nanmean(self._render_errors[-50:]):.3f}")
        if self._since_save >= self.every:
            self._curve.flush()
            self.save(self.simulated)
            self._since_save = 0
        return True

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        self._curve.close()


def _set_initial_std(model, algo: str, stds: dict[str, float], n_actions: int) -> None:
    """Per-entry initial exploration std of a PPO policy (its state-independent log std).

    SAC's std is an output of its network, set by the entropy weight: the entry does not apply there.
    """
    if not stds or algo != "ppo":
        return
    names = action_names(trot=n_actions > 6)
    unknown = sorted(set(stds) - set(names))
    if unknown:
        raise ConfigError(f"initial_action_std: unknown action entries {unknown}; this env's are {list(names)}")
    import torch

    with torch.no_grad():
        for name, std in stds.items():
            model.policy.log_std[names.index(name)] = math.log(std)


def _interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def _stop_on_signals() -> dict:
    """SIGTERM, and SIGINT even where a shell started the run in the background (which ignores it), stop
    training like Ctrl-C: save, then return. Returns the previous handlers (main thread only)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return {}
    return {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}


REPLAY_BUFFER = "replay_buffer.pkl"  # SAC's transitions, so a resumed run learns from them (tens of MB: not shipped)
_REPLY_TIMEOUT_S = 10.0  # [s] longer than one env step with its reset takes a worker


def train(
    env_id: str | None,
    algo: str | None = None,
    timesteps: int = 10_000,
    n_envs: int | None = None,
    seed: int = 0,
    out: str | Path = "out/train",
    config: str | Path = "agents",
    resume: bool = False,
    env_kwargs: dict | None = None,
    progress: bool = True,
    hyperparameters: dict | None = None,
    rerun: str | None = None,
    rerun_every: int = 50,
) -> TrainResult:
    """Train (or resume, from `out`) until `timesteps` env steps in total; Ctrl-C saves before stopping.

    `hyperparameters` override the config's entries for the algorithm (e.g. n_steps for a smoke run).
    `rerun` ("save:PATH.rrd", "spawn", ...) streams every `rerun_every`-th episode of the first env.
    """
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecNormalize

    folder = Path(out)
    meta = None
    if resume:  # the run's own settings; a given one that contradicts the checkpoint is refused
        meta = read_meta(folder)
        for name, given in (("env", env_id), ("algo", algo)):
            recorded = meta["env_id" if name == "env" else name]
            if given is not None and given != recorded:
                raise UserError(f"--{name} {given} contradicts the checkpoint in {folder}, trained with {recorded}; "
                                 f"leave --{name} out to resume it")
        env_id, algo, seed, n_envs = meta["env_id"], meta["algo"], meta["seed"], meta["n_envs"]
        env_kwargs = meta.get("env_kwargs") or env_kwargs
    elif env_id is None:
        raise UserError("an env id is needed to start a run (only --resume reads it from the checkpoint)")
    algo = algo or "ppo"
    cfg = load_agent_config(env_id, config)
    if algo not in ALGOS:
        raise UserError(f"algo must be one of {ALGOS}, got {algo!r}")
    if timesteps < 1:
        raise UserError(f"timesteps must be >= 1, got {timesteps}")
    n_envs = n_envs or cfg.n_envs
    torch.set_num_threads(1)
    folder.mkdir(parents=True, exist_ok=True)
    venv = make_vec_env(env_id, n_envs, seed, env_kwargs,
                        {"rerun": rerun, "rerun_every": rerun_every} if rerun else None)
    env_cfg = load_env_config(env_id, **(env_kwargs or {}))
    ranges, clamp = action_ranges(env_cfg), gait_clamp(env_cfg)
    cls = {"ppo": PPO, "sac": SAC}[algo]
    if resume:
        check_compatible(meta, env_id, venv.observation_space.shape, venv.action_space.shape, ranges, clamp)
        if (folder / "vecnormalize.pkl").exists():
            venv = VecNormalize.load(str(folder / "vecnormalize.pkl"), venv)
        model = cls.load(folder / "model.zip", env=venv, device="cpu")
        if (folder / REPLAY_BUFFER).exists():
            model.load_replay_buffer(folder / REPLAY_BUFFER)
        elif algo == "sac":  # e.g. a shipped tuner: refill the buffer before updating (random actions, as at the start)
            model.learning_starts += model.num_timesteps
        restore_rng(folder, venv)
        simulated = float(meta["simulated_seconds"])
    else:
        if cfg.normalize_observations or cfg.normalize_rewards:
            venv = VecNormalize(venv, norm_obs=cfg.normalize_observations, norm_reward=cfg.normalize_rewards,
                                gamma=getattr(cfg, algo).get("gamma", 0.99))
        kwargs = {**getattr(cfg, algo), **(hyperparameters or {})}
        model = cls("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **kwargs)
        _set_initial_std(model, algo, cfg.initial_action_std, venv.action_space.shape[0])
        simulated = 0.0

    def save(simulated_seconds: float) -> None:
        model.save(folder / "model.zip")
        if algo == "sac":
            model.save_replay_buffer(folder / REPLAY_BUFFER)
        if isinstance(venv, VecNormalize):
            venv.save(str(folder / "vecnormalize.pkl"))
        save_rng(folder, venv)
        write_meta(folder, {
            "env_id": env_id, "algo": algo, "seed": seed, "num_timesteps": int(model.num_timesteps),
            "simulated_seconds": simulated_seconds, "observation_shape": list(venv.observation_space.shape),
            "action_shape": list(venv.action_space.shape), "n_envs": n_envs, "env_kwargs": env_kwargs or {},
            "layout": LAYOUT, "action_ranges": ranges, "gait_clamp": clamp,
        })

    remaining = timesteps - int(model.num_timesteps)
    monitor = TrainingMonitor(save, folder, cfg.checkpoint_every, simulated, timesteps, progress)
    start, interrupted = time.perf_counter(), False
    handlers = _stop_on_signals()
    try:
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=monitor, reset_num_timesteps=not resume)
    except KeyboardInterrupt:
        interrupted = True
        inner = venv.unwrapped
        if getattr(inner, "waiting", False):
            # A step was in flight: read the replies not read yet, or the pipes stay out of step. Not
            # step_wait(): the interrupt can land between two workers' replies, and waiting again for
            # one already read hangs (seen once in the slow Ctrl-C test).
            for remote in inner.remotes:
                if remote.poll(_REPLY_TIMEOUT_S):
                    remote.recv()
            inner.waiting = False
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
        monitor.close()
        save(monitor.simulated)
        venv.close()
    return TrainResult(folder, int(model.num_timesteps), monitor.simulated, time.perf_counter() - start, interrupted,
                       _in_memory_policy(model, venv))
