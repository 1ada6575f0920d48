"""Session 32 probe: one action vector per policy on the 4 terrain contexts' 10 suite episodes (2 processes), at
the terrain trot's 11 cm apex (b879ec5). Usage: terrain_vector_probe_s32.py OUT.jsonl (output:
terrain-vector-apex11-s32.jsonl; Optuna's vector is in ../evaluation-terrain-apex11-s32.md)."""
import json, sys
from multiprocessing import Pool
from pathlib import Path
import numpy as np
VECTORS = json.load(open(Path(__file__).with_name("keyed-origin-s32.json")))["families"]  # Optuna's, and steps' sobol46
POLICIES = {"optuna": VECTORS["light-in_place"], "sobol46": VECTORS["terrain"]}
CONTEXTS = {"slope": {"kind": "slope", "angle_deg": 10.0}, "steps": {"kind": "steps", "height_m": 0.02},
            "rough": {"kind": "rough", "amplitude_m": 0.02}, "slippery": {"kind": "slippery"}}
def job(args):
    ctx, pol, seed = args
    import gymnasium as gym, quadmanip_gym  # noqa
    from quadmanip_gym.envs.layout import action_names
    env = gym.make("QuadManip-Trot-v0", terrain=CONTEXTS[ctx])
    a = np.array([POLICIES[pol][n] for n in action_names(True)], dtype=np.float32)
    env.reset(seed=seed); cost = e = 0.0; re = []; ticks = 0
    while True:
        _, r, te, tr, info = env.step(a); cost -= r; e += info["energy_J"]; re.append(info["render_error"]); ticks += info["velocity_limit_hits"]
        if te or tr: break
    return {"context": ctx, "policy": pol, "seed": seed, "cost": cost, "render": float(np.mean(re)), "energy_J": e, "ticks": ticks, "fell": bool(info["fell"])}
if __name__ == "__main__":
    jobs = [(c, p, 1000000 + i) for c in CONTEXTS for p in ("sobol46",) for i in range(10)]
    with Pool(2) as pool, open(sys.argv[1], "a") as out:
        for row in pool.imap(job, jobs):
            out.write(json.dumps(row) + "\n"); out.flush(); print(row["context"], row["policy"], row["seed"], round(row["cost"], 2), flush=True)
