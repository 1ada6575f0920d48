"""The sweep's probe episodes (agents.sweep.probe_policy, what the trials are ranked on) played by fixed vectors: what
a trial's probe cost compares with. Usage: python probe_reference.py EPISODES [NAME=VECTOR_JSON ...]; GP4 always,
and the residuals' origin unless vectors are given."""
import json
import sys
from pathlib import Path

from agents.optuna_baseline import fixed_policy
from agents.sweep import probe_policy
from quadmanip_gym.envs.baselines import FixedGainPolicy
from quadmanip_gym.envs.factory import make_env

episodes = int(sys.argv[1])
here = Path(__file__).parent
vectors = dict(arg.split("=", 1) for arg in sys.argv[2:]) or {"origin": str(here.parent / "paired-ppo-s28/origin.json")}
env = make_env("QuadManip-Trot-v0")
policies = {"gp4": FixedGainPolicy(env, "gp4")} | {
    name: fixed_policy(env, json.loads(Path(path).read_text())) for name, path in vectors.items()}
for name, policy in policies.items():
    probed = probe_policy(env, policy, episodes)
    print(f"{name}: cost {probed['cost']:.4f}, render_err {probed['render_err']:.4f} over {episodes} probe episodes")
