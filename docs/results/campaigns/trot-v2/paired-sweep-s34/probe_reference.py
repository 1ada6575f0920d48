"""The sweep's probe episodes (agents.sweep.probe's seeds) played by fixed vectors: what a trial's probe cost compares
with. Usage: python probe_reference.py EPISODES [NAME=ORIGIN_JSON ...] (default: GP4 and the residuals' origin)."""
import json
import sys
from pathlib import Path

import numpy as np

from agents.optuna_baseline import fixed_policy
from agents.sweep import PROBE_SEED_BASE
from quadmanip_gym.envs.baselines import FixedGainPolicy, run_episode
from quadmanip_gym.envs.factory import make_env

episodes = int(sys.argv[1])
here = Path(__file__).parent
vectors = dict(arg.split("=", 1) for arg in sys.argv[2:]) or {"origin": str(here.parent / "paired-ppo-s28/origin.json")}
env = make_env("QuadManip-Trot-v0")
policies = {"gp4": FixedGainPolicy(env, "gp4")} | {
    name: fixed_policy(env, json.loads(Path(path).read_text())) for name, path in vectors.items()}
for name, policy in policies.items():
    results = [run_episode(env, policy, PROBE_SEED_BASE + i) for i in range(episodes)]
    print(f"{name}: cost {-np.mean([r['reward'] for r in results]):.4f}, "
          f"render_err {np.mean([r['render_err'] for r in results]):.4f} over {episodes} probe episodes")
