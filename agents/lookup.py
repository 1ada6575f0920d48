"""How the engineer tunes a lookup table (agents.tables): Optuna per family, on that family's episodes (the env's
distribution restricted to it), the total budget split evenly; with `push`, also each family's steady-push entry,
tuned after the families and as the table plays it (agents.optuna_baseline.TableEntry).
"""

from __future__ import annotations

from agents.optuna_baseline import TableEntry, optimize_parallel
from agents.tables import families
from quadmanip_gym.config import merge

LOOKUPS = ("family", "push")  # the tables evaluate tunes: per family, or also per family and push class


def tune_table(env_id: str, trot: bool, command_speed, budget_seconds: float, env_kwargs: dict | None = None,
               progress=None, push: bool = False, **parallel) -> dict:
    """Optuna per family (and with `push` per push class) at budget / groups simulated seconds each:
    {key: {"best_params", "best_value"}}. `parallel`: optimize_parallel's n_jobs, storage and ray."""
    table = {}
    groups = families(trot, command_speed, push)
    for name, overrides in groups.items():  # the families first: a push entry is tuned within their table
        entry = TableEntry(name, dict(table) if ":" in name else None)
        study = optimize_parallel(**parallel, env_id=env_id, budget_seconds=budget_seconds / len(groups),
                                  env_kwargs=merge(env_kwargs or {}, overrides), entry=entry, progress=progress)
        table[name] = {"best_params": study["best_params"], "best_value": study["best_value"],
                       "trials": study["trials"]}
    return table


