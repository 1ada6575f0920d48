"""What training, evaluation and the Optuna baseline share: configs, seeds, env construction, checkpoints."""

from __future__ import annotations

import json
import pickle
import random
import warnings
from pathlib import Path
from typing import Annotated, Any

import gymnasium as gym
import numpy as np
from pydantic import Field

import quadmanip_gym  # noqa: F401  (registers the env ids)
from controllers.params import Strict
from quadmanip_gym.config import load_section
from quadmanip_gym.errors import UserError
from quadmanip_gym.robots import DEFAULT_ROBOT

# Seeds: training env k of run seed s resets from s * 1000 + k; evaluation episodes use 10**6 + i;
# Optuna trials 2 * 10**6 + trial * 100 + episode. The three never meet.
TRAIN_SEED_STRIDE = 1000
EVAL_SEED_BASE = 10**6
OPTUNA_SEED_BASE = 2 * 10**6
ALGOS = ("ppo", "sac")


class AgentConfig(Strict):
    """Per-env training settings (`configs/agents.yaml`: `common` merged with the env id's section)."""

    n_envs: Annotated[int, Field(ge=1, le=64)]
    normalize_observations: bool
    normalize_rewards: bool
    checkpoint_every: Annotated[int, Field(ge=1)]
    ppo: dict[str, Any]
    sac: dict[str, Any]
    # Initial exploration std per action entry (by name, in action units; agents.train._set_initial_policy): PPO's
    # log std (overriding `log_std_init`), SAC's log-std head (the same std in every state at the start).
    initial_action_std: dict[str, Annotated[float, Field(gt=0.0, le=2.0)]] = {}
    # Pair each training episode with the baseline's on the same seed and learn from the reward difference
    # (agents.paired: the residual's origin, or the zero action, as the baseline; twice the simulation).
    paired_baseline: bool = False
    # `quadmanip sweep` (agents.sweep): per algorithm, {hyperparameter or "seed": {distribution: arguments}}.
    sweep: dict[str, dict[str, dict[str, list]]] = {}


def load_agent_config(env_id: str, name_or_path: str | Path = "agents") -> AgentConfig:
    """Training settings of one env id (`configs/agents.yaml`)."""
    return load_section(AgentConfig, env_id, name_or_path)


def make_env(env_id: str, env_kwargs: dict | None = None, paired=None) -> gym.Env:
    """A Monitor-wrapped env; with `paired` (an agents.paired.Baseline) its reward is paired with that baseline's
    on the same seed (agents.paired.PairedReward; the Monitor keeps the true reward)."""
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gym.make(env_id, **(env_kwargs or {})))
    if paired is None:
        return env
    from agents.paired import PairedReward

    quiet = {k: v for k, v in (env_kwargs or {}).items() if k not in ("rerun", "rerun_every", "render_mode")}
    return PairedReward(env, gym.make(env_id, **quiet), paired)  # the shadow neither streams nor renders


def _worker_env(env_id: str, env_kwargs: dict | None, paired=None) -> gym.Env:
    """An env in a SubprocVecEnv worker, which leaves Ctrl-C to the main process.

    The main process then stops, collects the step in flight and saves, asking the still
    living workers for their RNG states.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    return make_env(env_id, env_kwargs, paired)


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict | None = None,
                 first_env_kwargs: dict | None = None, ray: str | None = None, paired=None):
    """n_envs Monitor-wrapped envs (subprocesses if more than one), seeded for training; the first env also
    gets `first_env_kwargs` (e.g. a Rerun recording, so that one file has one writer). With `ray` ("local"
    or a cluster's address) the envs are Ray actors (agents.cluster.RayVecEnv), the same trajectories. With
    `paired` (agents.paired.Baseline) each env's reward is paired with that baseline's (make_env)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if not 0 <= seed < TRAIN_SEED_STRIDE:
        raise UserError(f"seed must be in [0, {TRAIN_SEED_STRIDE}), got {seed}")
    kwargs = [{**(env_kwargs or {}), **(first_env_kwargs or {} if i == 0 else {})} for i in range(n_envs)]
    if ray is not None:
        from agents.cluster import RayVecEnv

        venv = RayVecEnv([(lambda k=k: make_env(env_id, k, paired)) for k in kwargs],
                         address=None if ray == "local" else ray, num_cpus=None)
    elif n_envs > 1:
        fns = [(lambda k=k: _worker_env(env_id, k, paired)) for k in kwargs]
        venv = SubprocVecEnv(fns, start_method="spawn")
    else:
        venv = DummyVecEnv([lambda: make_env(env_id, kwargs[0], paired)])
    venv.seed(seed * TRAIN_SEED_STRIDE)
    return venv


# ----- checkpoints -----

def write_meta(folder: Path, meta: dict) -> None:
    (folder / "meta.json").write_text(json.dumps(meta, indent=2))


META_KEYS = ("env_id", "algo", "layout", "observation_shape", "action_shape", "num_timesteps")  # every checkpoint's


def read_meta(folder: Path) -> dict:
    path = Path(folder) / "meta.json"
    if not path.is_file():
        raise UserError(f"{folder} is not a quadmanip checkpoint (no meta.json)")
    try:
        meta = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise UserError(f"{path} is not valid JSON: {err}") from None
    missing = [key for key in META_KEYS if key not in meta] if isinstance(meta, dict) else list(META_KEYS)
    if missing:
        raise UserError(f"{path} lacks {', '.join(missing)}: not a checkpoint this version wrote")
    return meta


def check_compatible(meta: dict, env_id: str, observation_shape, action_shape, ranges: dict,
                     clamp: dict | None = None, robot: str = DEFAULT_ROBOT, play: bool = False) -> None:
    """Refuse a checkpoint made for another env id, robot, observation / action layout, action ranges or gait clamp.

    `play`: the checkpoint is only to act (not to be trained on), so a layout this one extends is accepted
    (`quadmanip_gym.envs.layout.EARLIER_LAYOUTS`: the policy reads the observation's first entries).

    `ranges`: the env's `quadmanip_gym.envs.layout.action_ranges`; an action of the same shape means
    other gains under other ranges, so a policy trained on one set would act wrongly on another.
    `clamp`: the env's `gait_clamp`; a checkpoint from before clamps were recorded is accepted with a warning.
    """
    from quadmanip_gym.envs.layout import EARLIER_LAYOUTS, LAYOUT

    if meta["env_id"] != env_id:
        raise UserError(f"checkpoint was trained on {meta['env_id']}, not {env_id}")
    trained_robot = meta.get("robot", DEFAULT_ROBOT)  # checkpoints from before robots were recorded: HyQ + Gen3's
    if trained_robot != robot:
        raise UserError(f"checkpoint was trained on the robot {trained_robot}, not {robot}")
    layout = meta.get("layout")
    if layout in EARLIER_LAYOUTS and play:
        observation_shape = (EARLIER_LAYOUTS[layout],)  # the first entries of this layout's observation
    elif layout != LAYOUT:
        remedy = ("it can be played, not trained on (`quadmanip upgrade` makes a copy that can)"
                  if layout in EARLIER_LAYOUTS else "retrain")
        raise UserError(f"checkpoint has observation/action layout {layout!r}; this version uses {LAYOUT!r} (v5: the "
                        f"observation also holds the ground as the feet found it): {remedy}")
    if tuple(meta["observation_shape"]) != tuple(observation_shape) or tuple(meta["action_shape"]) != tuple(action_shape):
        raise UserError(
            f"checkpoint layout obs {tuple(meta['observation_shape'])}, action {tuple(meta['action_shape'])} does not "
            f"match {env_id}'s obs {tuple(observation_shape)}, action {tuple(action_shape)}"
        )
    trained = meta.get("action_ranges")
    if trained != ranges:
        what = "records no action ranges (made before they were recorded)" if trained is None else (
            f"was trained with action ranges {trained}")
        raise UserError(f"checkpoint {what}; this env's are {ranges} (configs/envs.yaml): retrain, or use the same ranges")
    recorded = meta.get("gait_clamp")
    if recorded is None and clamp:
        warnings.warn(f"checkpoint records no gait clamp (made before session 8); this env clamps the gait at {clamp}",
                      stacklevel=2)
    elif recorded is not None and recorded != (clamp or {}):
        raise UserError(f"checkpoint was trained with the gait clamp {recorded}; this env's is {clamp} "
                        f"(configs/envs.yaml actions): retrain, or use the same clamp")


def check_for_env(meta: dict, env) -> None:
    """Refuse a checkpoint that was not trained for this env (id, layout, action ranges, gait clamp) to play on it."""
    from quadmanip_gym.envs.layout import action_ranges, gait_clamp

    env = env.unwrapped
    check_compatible(meta, env.env_id, env.observation_space.shape, env.action_space.shape, action_ranges(env.cfg),
                     gait_clamp(env.cfg), env.robot_name, play=True)


def save_rng(folder: Path, venv) -> None:
    import torch

    state = {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": torch.get_rng_state(),
        "envs": venv.get_attr("np_random"),
    }
    with open(folder / "rng.pkl", "wb") as f:
        pickle.dump(state, f)


def restore_rng(folder: Path, venv) -> None:
    """Restore the RNG streams of a checkpoint (trusted input only: this unpickles)."""
    import torch

    with open(folder / "rng.pkl", "rb") as f:
        state = pickle.load(f)
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])
    for i, generator in enumerate(state["envs"][: venv.num_envs]):
        venv.env_method("set_rng", generator, indices=[i])
