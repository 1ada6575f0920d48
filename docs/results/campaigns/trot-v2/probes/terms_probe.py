"""Issue 29 probe (session 30): the reward's terms, summed per episode and averaged over the suite's first 4 episodes
of `steps` and `slippery`, of a residual tuner (argv[1], a checkpoint folder) against its origin (Optuna's vector,
docs/results/campaigns/trot-v2/paired-ppo-s28/origin.json). Output: terms-s30.txt."""
import json, sys
import numpy as np
import torch
from agents.export import TunerPolicy
from agents.optuna_baseline import fixed_policy
from agents.common import EVAL_SEED_BASE
from quadmanip_gym.envs.baselines import run_episode
from quadmanip_gym.envs.factory import make_env

torch.set_num_threads(1)
ckpt = sys.argv[1]
origin = json.load(open("docs/results/campaigns/trot-v2/paired-ppo-s28/origin.json"))
origin = origin.get("best_params", origin)
for ctx, terrain in (("steps", {"kind": "steps", "height_m": 0.02}), ("slippery", {"kind": "slippery"})):
    env = make_env("QuadManip-Trot-v0", terrain=terrain)
    for name, pol in (("origin", fixed_policy(env, origin)), ("tuner", TunerPolicy(ckpt, env))):
        sums = {}
        def add(info):
            for k, v in info["reward_terms"].items():
                sums[k] = sums.get(k, 0.0) - v
            sums["ticks"] = sums.get("ticks", 0) + info["velocity_limit_hits"]
        for i in range(4):
            run_episode(env, pol, EVAL_SEED_BASE + i, on_step=add)
        print(ctx, name, {k: round(v / 4, 2) for k, v in sums.items()}, flush=True)
