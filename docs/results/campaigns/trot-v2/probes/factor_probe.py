"""Which part of a Trot episode makes its oracle vector best: its plant, its spec or its push? (issue 29, session 26)
Per episode e, its oracle vector, the grid's best single vector and GP4 are replayed with one factor taken from
another episode (a donor); the rest (command, kick, noise seeds) stays e's."""
import json, sys
import numpy as np
import quadmanip_gym.envs.env as envmod
from agents import evaluate as ev
from agents.headroom import headroom_grid
from menu_probe import suite_costs  # (this folder is the script's: on sys.path)
from quadmanip_gym.envs.baselines import run_episode

STATE = {"force": None, "last": None}
_orig = envmod.sample_force
def patched(rng, cfg, spec):
    f = _orig(rng, cfg, spec)  # the draws are consumed either way
    STATE["last"] = f
    return STATE["force"] if STATE["force"] is not None else f
envmod.sample_force = patched

def main():
    ctx, out_path = sys.argv[1], sys.argv[2]
    rows = {pol: v for (c, pol), v in suite_costs("out/trot-v2/headroom/episodes.jsonl").items() if c == ctx}
    suite = ev.load_suite("QuadManip-Trot-v0", [ctx])
    ev._init_worker("QuadManip-Trot-v0", None)
    env = ev._env(ctx, suite[ctx])
    grid = headroom_grid(env)
    g = {p: v for p, v in rows.items() if p in grid and len(v) == 10}
    seeds, names = sorted(g["grid:spec"]), sorted(g)
    M = np.array([[g[p][s] for s in seeds] for p in names])
    single = names[int(M.mean(1).argmin())]
    infos, forces = {}, {}
    for s in seeds:
        _, infos[s] = env.reset(seed=s); forces[s] = STATE["last"]
    ranges = env._plant_ranges
    out = []
    for i, s in enumerate(seeds):
        orc = names[int(M[:, i].argmin())]
        for k in (1, 2):
            d = seeds[(i + k) % len(seeds)]
            for factor in ("plant", "spec", "push"):
                opts = {}
                if factor == "plant":
                    opts = {"plant": {n: infos[d]["plant"][n.split(".")[0]][n.split(".")[1]] for n in ranges}}
                if factor == "spec":
                    opts = {"spec": infos[d]["spec"]}
                STATE["force"] = forces[d] if factor == "push" else (forces[s] if factor == "spec" else None)
                for pol in dict.fromkeys([orc, single, "grid:spec"]):
                    res = run_episode(env, ev.fixed_policy(env, grid[pol]), s, opts)
                    out.append({"ctx": ctx, "seed": s, "donor": d, "factor": factor, "policy": pol,
                                "role": "oracle" if pol == orc else "single" if pol == single else "gp4",
                                "cost": -res["reward"], "cost0": g[pol][s]})
                    print(json.dumps(out[-1]), flush=True)
                STATE["force"] = None
    json.dump(out, open(out_path, "w"))

if __name__ == "__main__":
    main()
