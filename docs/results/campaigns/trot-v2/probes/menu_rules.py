"""Issue 29 probe (session 26), stage 2: rules that pick a menu vector from what the robot observes, fitted on the
menu's training-distribution episodes (menu_probe.py) and scored on the suite's grid rows (out of sample: other
seeds). Prints each rule's suite-mean cost and its share of the oracle's headroom (the full grid's, GP4 = 0 %)."""
import collections, json
import numpy as np
from agents.headroom import episode_features
from agents.tables import family_of  # noqa: F401  (the lookup's families, mirrored below from the reset info)

from menu_probe import CONTEXTS, suite_costs as costs  # (this folder is the script's: on sys.path)

def keys(info):
    f, sp = info["force_profile"], info["spec"]
    fam = "light" if sp["ee_mass"] < 1.5 else "medium" if sp["ee_mass"] < 5 else "heavy"
    walk = "walk" if info["command_velocity"][0] > 0.05 else "place"
    d = np.eye(3)["xyz".index(f["axis"])] if f["kind"] == "chirp" else np.asarray(f["direction"])
    ax = int(np.argmax(np.abs(d))); axis = "xyz"[ax]; sign = "+" if d[ax] > 0 else "-"
    steady = "steady" if f["kind"] in ("step", "ramp") else "varying"
    return {"single": "", "family": fam + walk, "kind": f["kind"], "steady": steady, "axis": axis,
            "axis+sign": axis + sign, "steady+axis": steady + axis, "kind+axis": f["kind"] + axis,
            "family+axis": fam + walk + axis, "ee+axis": fam + axis, "steady+axis+sign": steady + axis + sign}

def main():
    menu = json.load(open("out/trot-v2/menu/menu.json"))
    names = list(menu["specs"])
    train_rows = costs("out/trot-v2/menu/episodes.jsonl")
    infos = json.load(open("out/trot-v2/menu/infos.json"))
    seeds = [7 * 10**6 + i for i in range(len(infos))]
    ok = [i for i, s in enumerate(seeds) if all(s in train_rows[("train_like", n)] for n in names)]
    T = np.array([[train_rows[("train_like", n)][seeds[i]] for n in names] for i in ok])
    Ti = [infos[i] for i in ok]
    suite = costs("out/trot-v2/headroom/episodes.jsonl")
    grid = sorted(p for (c, p), v in suite.items() if c == "train_like" and p.startswith("grid:") and len(v) == 10)
    S = np.array([[suite[(c, n)][1000000 + i] for n in names] for c in CONTEXTS for i in range(10)])
    full = np.array([[suite[(c, n)][1000000 + i] for n in grid] for c in CONTEXTS for i in range(10)])
    from agents import evaluate as ev
    ev._init_worker("QuadManip-Trot-v0", None)
    Si = []
    for c, o in ev.load_suite("QuadManip-Trot-v0", CONTEXTS).items():
        env = ev._env(c, o); Si += [env.reset(seed=1000000 + i)[1] for i in range(10)]
    gp4, orc = S[:, names.index("grid:spec")].mean(), full.min(1).mean()
    share = lambda v: 100 * (gp4 - v) / (gp4 - orc)
    print(f"{len(ok)} training episodes, {len(names)} menu vectors; suite ({len(S)} episodes): GP4 {gp4:.2f}, "
          f"grid oracle {orc:.2f}, menu oracle {S.min(1).mean():.2f} ({share(S.min(1).mean()):.0f} %), "
          f"Optuna {S[:, names.index('optuna')].mean():.2f} ({share(S[:, names.index('optuna')].mean()):.0f} %); "
          f"on the training episodes GP4 {T[:, 0].mean():.2f}, menu oracle {T.min(1).mean():.2f}")
    single = int(T.mean(0).argmin())
    for rule in keys(Si[0]):
        by = collections.defaultdict(list)
        for i, info in enumerate(Ti):
            by[keys(info)[rule]].append(i)
        table = {k: int(T[v].mean(0).argmin()) for k, v in by.items() if len(v) >= 4}
        pick = [table.get(keys(info)[rule], single) for info in Si]
        v = S[np.arange(len(S)), pick].mean()
        halves = []
        for half in (slice(0, len(Ti) // 2), slice(len(Ti) // 2, len(Ti))):
            hb = collections.defaultdict(list)
            for i in range(len(Ti))[half]:
                hb[keys(Ti[i])[rule]].append(i)
            hs = int(T[half].mean(0).argmin())
            ht = {k: int(T[w].mean(0).argmin()) for k, w in hb.items() if len(w) >= 4}
            halves.append(share(S[np.arange(len(S)), [ht.get(keys(info)[rule], hs) for info in Si]].mean()))
        print(f"{rule:18s} {len(table):2d} keys: suite {v:.2f} ({share(v):4.0f} %; fitted on either half "
              f"{halves[0]:.0f} / {halves[1]:.0f} %)  per context " +
              " ".join(f"{S[np.arange(10 * j, 10 * j + 10), pick[10 * j:10 * j + 10]].mean():.2f}" for j in range(len(CONTEXTS))))
        if rule in ("single", "kind", "steady"):
            print("    ", {k: names[j].removeprefix("grid:") for k, j in sorted(table.items())})
    F = np.array([episode_features(i, True) for i in Ti]); G = np.array([episode_features(i, True) for i in Si])
    mu, sd = F.mean(0), np.where(F.std(0) > 0, F.std(0), 1)
    for part, cols in (("push", slice(6, 15)), ("spec+push", slice(0, 15))):
        for k in (5, 10, 20):
            a, b = (F[:, cols] - mu[cols]) / sd[cols], (G[:, cols] - mu[cols]) / sd[cols]
            pick = [int(T[np.argsort(np.linalg.norm(a - x, axis=1))[:k]].mean(0).argmin()) for x in b]
            v = S[np.arange(len(S)), pick].mean()
            print(f"kNN {part:10s} k={k:2d}: suite {v:.2f} ({share(v):4.0f} %)")

if __name__ == "__main__":
    main()
