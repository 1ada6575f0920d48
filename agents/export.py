"""A trained tuner's deterministic action as a small NumPy forward pass, so that a tuner runs without torch.

`export_policy(folder)` writes `folder/policy.npz` from `model.zip` (PPO or SAC with an MLP policy) and
`vecnormalize.pkl` (the observation normalisation); `NumpyPolicy(path)` acts from it as
`TunerPolicy` (below) does with SB3's `predict(obs, deterministic=True)`: normalise the
observation, the actor's layers, then PPO's mean clipped to the action box or SAC's tanh-squashed mean
scaled onto it. Tested equal to SB3's to 1e-5.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np

from agents.common import check_for_env, read_meta
from agents.origin import Origin, make_origin
from quadmanip_gym.envs.layout import action_names

ACTIVATIONS = {"Tanh": np.tanh, "ReLU": lambda x: np.maximum(x, 0.0), "Identity": lambda x: x}


def _names(n_actions: int) -> list[str]:
    return action_names(trot=n_actions > 6)


def _layers(sequential) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """(weight, bias, activation after it) of each Linear of a torch Sequential."""
    layers = []
    for module in sequential:
        name = type(module).__name__
        if name == "Linear":
            layers.append([module.weight.detach().numpy().astype(np.float64),
                           module.bias.detach().numpy().astype(np.float64), "Identity"])
        elif name in ACTIVATIONS:
            layers[-1][2] = name
        else:
            raise ValueError(f"cannot export a policy layer of type {name}")
    return [tuple(layer) for layer in layers]


def export_policy(folder: str | Path) -> Path:
    """Write `folder/policy.npz` (see the module docstring) and return its path."""
    import pickle

    from stable_baselines3 import PPO, SAC

    folder = Path(folder)
    meta = json.loads((folder / "meta.json").read_text())
    algo = meta["algo"]
    model = {"ppo": PPO, "sac": SAC}[algo].load(folder / "model.zip", device="cpu")
    if algo == "ppo":
        layers = _layers(model.policy.mlp_extractor.policy_net) + _layers([model.policy.action_net])
    else:
        layers = _layers(model.policy.actor.latent_pi) + _layers([model.policy.actor.mu])
    space = model.action_space
    arrays = {"low": space.low.astype(np.float64), "high": space.high.astype(np.float64),
              "squash": np.array(algo == "sac"), "activations": np.array([a for _, _, a in layers])}
    for i, (w, b, _) in enumerate(layers):
        arrays[f"w{i}"], arrays[f"b{i}"] = w, b
    origin = make_origin(meta.get("action_origin"), _names(space.shape[0]))
    if origin is not None:  # a residual tuner (agents.origin), in the action order
        arrays |= origin.arrays()
    normalizer = folder / "vecnormalize.pkl"
    if normalizer.exists():  # trusted input: SB3's own pickle, written by agents.train
        with normalizer.open("rb") as f:
            vec = pickle.load(f)
        if vec.norm_obs:
            arrays |= {"obs_mean": vec.obs_rms.mean.astype(np.float64), "obs_var": vec.obs_rms.var.astype(np.float64),
                       "obs_epsilon": np.array(vec.epsilon), "obs_clip": np.array(vec.clip_obs)}
    path = folder / "policy.npz"
    np.savez(path, **arrays)
    return path


class NumpyPolicy:
    """The deterministic action of an exported tuner (policy.npz), from an observation; no torch needed."""

    def __init__(self, path: str | Path):
        with np.load(path) as data:
            arrays = {k: data[k] for k in data.files}
        n = len(arrays["activations"])
        self.layers = [(arrays[f"w{i}"], arrays[f"b{i}"], ACTIVATIONS[str(arrays["activations"][i])]) for i in range(n)]
        self.low, self.high, self.squash = arrays["low"], arrays["high"], bool(arrays["squash"])
        self.n_observation = self.layers[0][0].shape[1]  # an earlier layout's policy reads the first entries
        self.origin = Origin.from_arrays(arrays, _names(self.low.size))  # a residual tuner's (agents.origin), or None
        self.normalize = "obs_mean" in arrays
        if self.normalize:
            self.mean, self.scale = arrays["obs_mean"], 1.0 / np.sqrt(arrays["obs_var"] + float(arrays["obs_epsilon"]))
            self.clip = float(arrays["obs_clip"])

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        x = np.asarray(observation, dtype=np.float32)[..., : self.n_observation].astype(np.float64)
        if self.normalize:
            x = np.clip((x - self.mean) * self.scale, -self.clip, self.clip).astype(np.float32).astype(np.float64)
        for w, b, activation in self.layers:
            x = activation(w @ x + b)
        if self.squash:
            x = self.low + 0.5 * (np.tanh(x) + 1.0) * (self.high - self.low)
        else:
            x = np.clip(x, self.low, self.high)
        return (x if self.origin is None else self.origin.to_env(x, observation)).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self(observation), None


class TunerPolicy:
    """A trained model with its observation normalisation, acting deterministically."""

    def __init__(self, folder: str | Path, env):
        from stable_baselines3 import PPO, SAC

        folder = Path(folder)
        self.meta = read_meta(folder)
        check_for_env(self.meta, env)
        self.n_observation = int(self.meta["observation_shape"][0])  # an earlier layout's reads the first entries
        self.model = {"ppo": PPO, "sac": SAC}[self.meta["algo"]].load(folder / "model.zip", device="cpu")
        self.origin = make_origin(self.meta.get("action_origin"), action_names(env.trot))  # agents.origin
        self.normalizer = None
        if (folder / "vecnormalize.pkl").exists():  # trusted input: SB3's VecNormalize pickle (it normalises alone)
            with open(folder / "vecnormalize.pkl", "rb") as f:
                self.normalizer = pickle.load(f)
            self.normalizer.training = False

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float32)[..., : self.n_observation]
        if self.normalizer is not None and self.normalizer.norm_obs:
            obs = self.normalizer.normalize_obs(obs)
        action, _ = self.model.predict(obs.astype(np.float32), deterministic=True)
        return action if self.origin is None else self.origin.to_env(action, observation)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self(observation), None
