"""Issue 29 probe (session 27): a table keyed by the push's class as the sensed force shows it (agents.tables:
quiet before any push, "steady", "onset", "varying", "after" an impulse), each key's vector the menu vector (menu_probe.py)
of lowest mean cost over the fresh training-distribution episodes of the kinds that key stands for; then played
(agents.tables.LookupPolicy, the class read each segment from the observation) on the suite's episodes of the
contexts given, and scored against the full grid's oracle there. Usage: push_table.py CONTEXTS [N_JOBS]."""
import json, sys
from pathlib import Path
import numpy as np
from agents import evaluate as ev
from menu_probe import suite_costs

KINDS = {"*:steady": ("step", "ramp"), "*:varying": ("chirp",), "*:after": ("impulse",)}

def fit(T, infos, names, quiet):
    """Per key the menu vector of lowest mean cost on the training episodes of its kinds; `*` = `quiet`'s pick."""
    def best(rows):
        return names[int(T[rows].mean(0).argmin())]
    every = np.arange(len(infos))
    table = {"*": quiet if quiet in names else best(every)}
    for key, kinds in KINDS.items():
        table[key] = best([i for i, info in enumerate(infos) if info["force_profile"]["kind"] in kinds])
    return table

def main():
    contexts, n_jobs = sys.argv[1].split(","), int(sys.argv[2]) if len(sys.argv) > 2 else 1
    menu = json.load(open("out/trot-v2/menu/menu.json"))
    names, specs = list(menu["specs"]), menu["specs"]
    rows = suite_costs("out/trot-v2/menu/episodes.jsonl")
    infos = json.load(open("out/trot-v2/menu/infos.json"))
    T = np.array([[rows[("train_like", n)][7 * 10**6 + i] for n in names] for i in range(len(infos))])
    tables = {"kind": fit(T, infos, names, None), "kind, optuna when quiet": fit(T, infos, names, "optuna")}
    tables["kind, optuna when quiet, the onset as varying"] = dict(tables["kind, optuna when quiet"])
    tables["kind, optuna when quiet, the onset as varying"]["*:onset"] = tables["kind"]["*:varying"]
    suite = ev.load_suite("QuadManip-Trot-v0", contexts)
    jobs = [(c, ov, "lookup", {k: {"best_params": specs[v]} for k, v in t.items()}, 10**6 + i)
            for t in tables.values() for c, ov in suite.items() for i in range(10)]
    out = Path("out/trot-v2/pushtable"); out.mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm
    with tqdm(total=len(jobs), desc="push table") as bar:
        res = ev._run("QuadManip-Trot-v0", None, jobs, n_jobs, bar.update, cache=out / "episodes.jsonl", resume=True)
    grid = suite_costs("out/trot-v2/headroom/episodes.jsonl")
    full = {c: np.array([[v[10**6 + i] for (cc, p), v in grid.items() if cc == c and p.startswith("grid:")
                          and len(v) == 10] for i in range(10)]) for c in contexts}
    ref = {p: np.array([[grid[(c, p)][10**6 + i] for i in range(10)] for c in contexts]) for p in ("gp4", "tuner")}
    orc = np.array([full[c].min(1) for c in contexts])
    share = lambda v: 100 * (ref["gp4"].mean() - v) / (ref["gp4"].mean() - orc.mean())
    print(f"contexts {contexts}: GP4 {ref['gp4'].mean():.2f}, oracle {orc.mean():.2f}, "
          f"tuner {ref['tuner'].mean():.2f} ({share(ref['tuner'].mean()):.0f} %)")
    for j, (name, table) in enumerate(tables.items()):
        block = res[j * len(contexts) * 10:(j + 1) * len(contexts) * 10]
        cost = np.array([-r["reward"] for r in block]).reshape(len(contexts), 10)
        render = np.mean([r["render_err"] for r in block]); energy = np.mean([r["energy_J"] for r in block])
        events = sum(r["fell"] + r["qp_failures"] + r["velocity_limit_hits"] for r in block)
        print(f"{name}: {cost.mean():.2f} ({share(cost.mean()):.0f} %), render {render:.4f}, energy {energy:.0f} J, "
              f"falls+QP failures+speed ticks {events}; per context " +
              " ".join(f"{c} {x:.2f}" for c, x in zip(contexts, cost.mean(1))))
        print("   ", {k: v.removeprefix("grid:") for k, v in table.items()})

if __name__ == "__main__":
    main()
