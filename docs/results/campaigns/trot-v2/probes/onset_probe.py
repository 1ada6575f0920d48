"""Does the Trot oracle's per-episode choice survive a shifted push onset? (issue 29 probe, session 26)"""
import json, sys
import numpy as np
import quadmanip_gym.envs.env as envmod
from agents import evaluate as ev
from agents.headroom import headroom_grid
from menu_probe import suite_costs  # (this folder is the script's: on sys.path)

SHIFT = {"d": 0.0}
_orig = envmod.sample_force
def shifted(rng, cfg, spec):
    f = _orig(rng, cfg, spec)
    return f.model_copy(update={"onset": f.onset + SHIFT["d"]})
envmod.sample_force = shifted

def main():
    contexts = sys.argv[1].split(",")
    shifts = [float(x) for x in sys.argv[2].split(",")]
    rows = suite_costs("out/trot-v2/headroom/episodes.jsonl")
    suite = ev.load_suite("QuadManip-Trot-v0", contexts)
    ev._init_worker("QuadManip-Trot-v0", None)
    env = ev._env(contexts[0], suite[contexts[0]])
    grid = headroom_grid(env.unwrapped if hasattr(env, "unwrapped") else env)
    out = []
    for ctx in contexts:
        g = {p: v for (c, p), v in rows.items() if c == ctx and p in grid and len(v) == 10}
        seeds = sorted(g["grid:spec"])
        names = sorted(g)
        M = np.array([[g[p][s] for s in seeds] for p in names])
        single = names[int(M.mean(1).argmin())]
        for i, s in enumerate(seeds):
            orc = names[int(M[:, i].argmin())]
            for d in shifts:
                SHIFT["d"] = d
                for pol in dict.fromkeys([orc, single, "grid:spec"]):
                    res = ev._episode((ctx, suite[ctx], pol, grid[pol], s))
                    out.append({"ctx": ctx, "seed": s, "shift": d, "policy": pol, "role":
                                "oracle" if pol == orc else "single" if pol == single else "gp4",
                                "cost": -res["reward"], "cost0": g[pol][s], "render": res["render_err"]})
                    print(json.dumps(out[-1]), flush=True)
    json.dump(out, open(sys.argv[3], "w"))

if __name__ == "__main__":
    main()
