"""The push table's steady entries, tuned within the v2 campaign's family table (session 23, issue 29).

The families are the v2 campaign's lookup table (../fd-headroom-v2/evaluation-train_like.json: Optuna per EE-mass
family, 1000 simulated s each on 6 paired episodes). Each family's steady-push entry is tuned as the table plays it
(agents.optuna_baseline.TableEntry: the family's vector until the sensed force reads steady), 1850 simulated s on
16 paired episodes of that family under steps and ramps, starting at the family's vector, the spec's gains and their
one-gain moves (23 trials), then TPE. Writes table.json ({"families": {key: {action: value}}}, an --action-origin).

    python docs/results/campaigns/fd-push-table/steady_entries.py out/fd-push-table/steady.log
"""

import json
import sys
from pathlib import Path

from agents.optuna_baseline import TableEntry, optimize_parallel
from agents.tables import families

HERE = Path(__file__).parent
ENV = "QuadManip-ForceDisturbance-v0"
BUDGET, PAIRED = 1850.0, 16

if __name__ == "__main__":
    storage = f"journal:{sys.argv[1]}"
    Path(sys.argv[1]).parent.mkdir(parents=True, exist_ok=True)
    v2 = json.loads((HERE.parent / "fd-headroom-v2" / "evaluation-train_like.json").read_text())["lookup"]["families"]
    table = {family: {"best_params": row["best_params"]} for family, row in v2.items()}
    groups = families(False, (0.0, 0.0), push=True)
    for key in [k for k in groups if ":" in k]:
        study = optimize_parallel(n_jobs=2, storage=storage, env_id=ENV, budget_seconds=BUDGET, env_kwargs=groups[key],
                                  entry=TableEntry(key, {f: table[f] for f in v2}), paired_episodes=PAIRED)
        table[key] = {"best_params": study["best_params"]}
        print(key, study["trials"], "trials, best", round(study["best_value"], 2), flush=True)
    named = {key: row["best_params"] for key, row in table.items()}
    (HERE / "table.json").write_text(json.dumps({"families": named}, indent=1) + "\n")
