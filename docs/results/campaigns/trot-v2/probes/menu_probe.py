"""Issue 29 probe (session 26): a small menu of grid vectors, played on fresh training-distribution episodes, so a
rule that picks one of them from what the robot observes can be fitted on those and scored on the suite's grid.

Stage 1 (this script): the menu = GP4 + Optuna's vector + the K vectors a greedy cover picks over the suite's grid
rows of CONTEXTS (the pool is chosen on suite seeds: a mild leak, said wherever it is reported); then every menu
vector on N episodes of QuadManip-Trot-v0's own distribution (seeds 7e6 + i, disjoint from training, Optuna and
the suite), cached (resumable) in out/trot-v2/menu/episodes.jsonl, and their reset infos in infos.json."""
import collections, json, sys
from pathlib import Path
import numpy as np
from agents import evaluate as ev
from agents.headroom import headroom_grid

CONTEXTS = ["train_like", "walking_push", "light_soft", "heavy_stiff"]
SEED = 7 * 10**6

def suite_costs(path):
    rows = collections.defaultdict(dict)
    for line in open(path):
        r = json.loads(line); c, ov, pol, m, s = json.loads(r["key"])
        rows[(c, pol)][s] = -r["result"]["reward"]
    return rows

def greedy_menu(C, K):
    menu = []
    for _ in range(K):
        menu.append(min((j for j in range(C.shape[1]) if j not in menu), key=lambda j: C[:, menu + [j]].min(1).mean()))
    return menu

def main():
    K, N = int(sys.argv[1]), int(sys.argv[2])
    rows = suite_costs("out/trot-v2/headroom/episodes.jsonl")
    names = sorted(p for (c, p), v in rows.items() if c == "train_like" and p.startswith("grid:") and len(v) == 10)
    C = np.array([[rows[(c, p)][1000000 + i] for p in names] for c in CONTEXTS for i in range(10)])
    menu = [names[j] for j in greedy_menu(C, K)]
    out = Path("out/trot-v2/menu"); out.mkdir(parents=True, exist_ok=True)
    ev._init_worker("QuadManip-Trot-v0", None)
    env = ev._env("train_like", {})
    grid = headroom_grid(env)
    optuna = json.load(open("docs/results/campaigns/trot-v2/evaluation-baselines.json"))["optuna"]["best_params"]
    specs = {n: grid[n] for n in dict.fromkeys(["grid:spec", *menu])} | {"optuna": optuna}
    json.dump({"menu": menu, "specs": specs}, open(out / "menu.json", "w"), indent=1)
    infos = [env.reset(seed=SEED + i)[1] for i in range(N)]
    json.dump(infos, open(out / "infos.json", "w"))
    jobs = [("train_like", {}, n, s, SEED + i) for i in range(N) for n, s in specs.items()]
    from tqdm import tqdm
    with tqdm(total=len(jobs), desc="menu") as bar:
        ev._run("QuadManip-Trot-v0", None, jobs, 2, bar.update, cache=out / "episodes.jsonl", resume=True)

if __name__ == "__main__":
    main()
