"""A PPO checkpoint of the layout before the ground entry (v4) upgrades to this one, acts the same, and resumes."""

import json
import pickle
import shutil

import numpy as np
import pytest
import torch

from agents.common import read_meta
from agents.export import NumpyPolicy, TunerPolicy, export_policy
from agents.jobs import TrainJob
from agents.train import train
from agents.upgrade import upgrade_checkpoint
from quadmanip_gym.envs.layout import EARLIER_LAYOUTS, LAYOUT, OBSERVATION
from quadmanip_gym.errors import UserError

TINY = {"episode_duration": 0.6, "settle": 0.1, "segment_duration": 0.2}
SMOKE = {"n_steps": 32, "batch_size": 32, "n_epochs": 1}
V4 = "v4-measured"


def _as_v4(folder, out):
    """The checkpoint cut back to the v4 layout (its first layers and statistics without the ground entry's columns):
    a tuner as one trained before the entry existed would be."""
    from stable_baselines3 import PPO

    shutil.copytree(folder, out)
    n = EARLIER_LAYOUTS[V4]
    model = PPO.load(folder / "model.zip", device="cpu")
    for net in (model.policy.mlp_extractor.policy_net, model.policy.mlp_extractor.value_net):
        narrow = torch.nn.Linear(n, net[0].out_features)
        with torch.no_grad():
            narrow.weight.copy_(net[0].weight[:, :n])
            narrow.bias.copy_(net[0].bias)
        net[0] = narrow
    model.observation_space = model.policy.observation_space = type(model.observation_space)(
        -np.inf, np.inf, shape=(n,), dtype=np.float32)
    model.save(out / "model.zip")
    with open(folder / "vecnormalize.pkl", "rb") as f:
        normalizer = pickle.load(f)
    normalizer.obs_rms.mean, normalizer.obs_rms.var = normalizer.obs_rms.mean[:n], normalizer.obs_rms.var[:n]
    normalizer.observation_space, normalizer.class_attributes, normalizer.returns = model.observation_space, {}, None
    with open(out / "vecnormalize.pkl", "wb") as f:
        pickle.dump(normalizer, f)
    meta = read_meta(folder) | {"layout": V4, "observation_shape": [n]}
    (out / "meta.json").write_text(json.dumps(meta))
    export_policy(out)
    return out


@pytest.fixture(scope="module")
def v4(tmp_path_factory):
    folder = tmp_path_factory.mktemp("v5")
    train(TrainJob("QuadManip-Stance-v0", timesteps=32, n_envs=1, seed=3, out=folder, env_kwargs=TINY,
                   hyperparameters=SMOKE), progress=False)
    return _as_v4(folder, tmp_path_factory.mktemp("v4") / "ckpt")


def test_a_v4_tuner_upgrades_acts_the_same_and_resumes(v4, tmp_path, make_env):
    env = make_env("QuadManip-Stance-v0", **TINY).unwrapped
    with pytest.raises(UserError, match="it can be played, not trained on"):
        train(TrainJob("QuadManip-Stance-v0", timesteps=64, out=v4, resume=True), progress=False)
    out = upgrade_checkpoint(v4, tmp_path / "up")
    assert read_meta(out)["layout"] == LAYOUT and read_meta(out)["upgraded_from"] == V4
    old, new, npz = TunerPolicy(v4, env), TunerPolicy(out, env), NumpyPolicy(out / "policy.npz")
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    for _ in range(50):  # whatever the ground entry holds, the upgraded tuner acts as the v4 one
        o = (obs + rng.normal(0.0, 0.5, obs.shape)).astype(np.float32)
        o[OBSERVATION.slices["ground"]] = rng.normal(0.0, 3.0, 4)
        np.testing.assert_allclose(new(o), old(o), atol=1e-6)
        np.testing.assert_allclose(npz(o), old(o), atol=1e-6)
    result = train(TrainJob("QuadManip-Stance-v0", timesteps=64, out=out, resume=True), progress=False)
    assert result.timesteps == 64 and read_meta(out)["layout"] == LAYOUT


def test_an_upgrade_refuses_this_layout_an_existing_folder_and_sac(v4, tmp_path):
    out = upgrade_checkpoint(v4, tmp_path / "up")
    with pytest.raises(UserError, match="already of layout"):
        upgrade_checkpoint(out, tmp_path / "again")
    with pytest.raises(UserError, match="exists"):
        upgrade_checkpoint(v4, out)
    sac = tmp_path / "sac"
    shutil.copytree(v4, sac)
    (sac / "meta.json").write_text(json.dumps(read_meta(v4) | {"algo": "sac"}))
    with pytest.raises(UserError, match="only PPO"):
        upgrade_checkpoint(sac, tmp_path / "sac-up")
