"""A PPO checkpoint of an earlier observation layout (quadmanip_gym.envs.layout.EARLIER_LAYOUTS: this one with
entries added at its end), made one of this layout that acts the same, so that it can be trained on (resumed).

The actor's and the critic's first layers take the new entries with zero weights, and the observation statistics
(vecnormalize.pkl) hold them at mean 0 and variance 1, so the new entries move nothing until training gives them
weight. Adam's moments start afresh (the old ones are for the narrower layers); everything else (weights, step
count, statistics, RNG streams, origin, stages) is the checkpoint's. SAC is refused: its critics take the
observation together with the action, and no SAC tuner of an earlier layout ships.
"""

from __future__ import annotations

import pickle
import shutil
from pathlib import Path

import numpy as np

from agents.common import read_meta, write_meta
from agents.export import export_policy
from quadmanip_gym.envs.layout import EARLIER_LAYOUTS, LAYOUT, OBSERVATION
from quadmanip_gym.errors import UserError


def upgrade_checkpoint(folder: str | Path, out: str | Path) -> Path:
    """Copy the checkpoint in `folder` to `out` in this layout (the new observation entries with zero weight);
    returns `out`. Refuses a checkpoint already of this layout, of a layout this one does not extend, or of SAC."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO

    folder, out = Path(folder), Path(out)
    meta = read_meta(folder)
    layout, old = meta["layout"], int(meta["observation_shape"][0])
    if layout == LAYOUT:
        raise UserError(f"{folder} is already of layout {LAYOUT}: resume it as it is")
    if layout not in EARLIER_LAYOUTS or EARLIER_LAYOUTS[layout] != old:
        raise UserError(f"{folder} has layout {layout!r} (observation {old}); only {sorted(EARLIER_LAYOUTS)} "
                        f"upgrade to {LAYOUT}: retrain")
    if meta["algo"] != "ppo":
        raise UserError(f"{folder} is a {meta['algo']} checkpoint; only PPO checkpoints upgrade")
    if out.exists():
        raise UserError(f"{out} exists: upgrade into a new folder")
    shutil.copytree(folder, out)
    model = PPO.load(folder / "model.zip", device="cpu")
    policy, new = model.policy, OBSERVATION.size
    for net in (policy.mlp_extractor.policy_net, policy.mlp_extractor.value_net):
        wider = torch.nn.Linear(new, net[0].out_features)
        with torch.no_grad():
            wider.weight.zero_()
            wider.weight[:, :old] = net[0].weight
            wider.bias.copy_(net[0].bias)
        net[0] = wider
    space = gym.spaces.Box(-np.inf, np.inf, shape=(new,), dtype=np.float32)
    model.observation_space = policy.observation_space = space  # (a load rebuilds the policy from it)
    policy.optimizer = policy.optimizer_class(policy.parameters(), lr=policy.optimizer.param_groups[0]["lr"],
                                              **policy.optimizer_kwargs)
    model.save(out / "model.zip")
    if (folder / "vecnormalize.pkl").exists():  # trusted input: SB3's own pickle
        with open(folder / "vecnormalize.pkl", "rb") as f:
            normalizer = pickle.load(f)
        rms = normalizer.obs_rms
        rms.mean, rms.var = np.r_[rms.mean, np.zeros(new - old)], np.r_[rms.var, np.ones(new - old)]
        normalizer.observation_space = space
        normalizer.class_attributes, normalizer.returns = {}, None  # what its pickling drops (it holds no env)
        with open(out / "vecnormalize.pkl", "wb") as f:
            pickle.dump(normalizer, f)
    write_meta(out, meta | {"layout": LAYOUT, "observation_shape": [new], "upgraded_from": layout})
    export_policy(out)
    return out
