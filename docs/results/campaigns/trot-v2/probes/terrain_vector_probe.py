"""Session 31 probe: the steps grid's best single vector (sobol46) on the other terrain contexts, 10 suite seeds each,
against Optuna's vector (its costs checked against the campaign's cached rows).

Usage: python terrain_vector_probe.py CACHE.jsonl OUT.jsonl (CACHE: a copy of the campaign's rows, with the steps grid)."""
import json
import sys

import gymnasium as gym
import numpy as np

import quadmanip_gym  # noqa: F401
from quadmanip_gym.envs.layout import action_names

VECTORS = {}
for line in open(sys.argv[1]):
    key = json.loads(json.loads(line)["key"])
    if key[2] in ("grid:sobol46", "optuna") and key[2] not in VECTORS:
        VECTORS[key[2]] = key[3]
CONTEXTS = {"slope": {"kind": "slope", "angle_deg": 10.0}, "rough": {"kind": "rough", "amplitude_m": 0.02},
            "slippery": {"kind": "slippery"}}


def play(env, action, seed):
    env.reset(seed=seed)
    cost, done = 0.0, False
    while not done:
        _, r, term, trunc, _ = env.step(action)
        cost -= r
        done = term or trunc
    return cost


if __name__ == "__main__":
    names = action_names(True)
    out = open(sys.argv[2], "a")
    for ctx, terrain in CONTEXTS.items():
        env = gym.make("QuadManip-Trot-v0", terrain=terrain)
        for pol in ("grid:sobol46", "optuna"):
            a = np.array([VECTORS[pol][n] for n in names], dtype=np.float32)
            for i in range(10 if pol != "optuna" else 2):
                c = play(env, a, 1000000 + i)
                out.write(json.dumps({"context": ctx, "policy": pol, "seed": 1000000 + i, "cost": c}) + "\n")
                out.flush()
                print(ctx, pol, i, round(c, 2), flush=True)
