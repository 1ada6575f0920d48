"""The black-box baseline: Optuna searches one fixed action vector for an env, at a simulated-time budget.

The vector is the tuner's own parametrisation (the env's action entries in [-1, 1]: gain scales
of the spec, and in trot the gait), held for every step of every episode. Each trial plays
episodes (seeds disjoint from training and evaluation) and scores their mean reward; the study stops
when the trials' simulated seconds reach the budget. A new study plays the spec's gains (GP4 in trot) and their
one-gain moves first (TableEntry.starts), then TPE's samples. By default each trial draws 2 fresh episodes;
with `paired_episodes` = N every trial plays the same N, so two trials are compared
on the same pushes and specs (paired: the episode-to-episode spread, 35-45 % of a cost, cancels) at the
price of tuning to those episodes (the suite's held-out seeds tell how far that carries).

Storage: None (in memory), "journal:PATH" (Optuna's journal file, shareable by processes on one
machine) or any Optuna RDB URL (e.g. sqlite:///study.db, postgresql://...).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.common import OPTUNA_SEED_BASE
from agents.tables import LookupPolicy
from quadmanip_gym.envs.baselines import FixedActionPolicy, FixedGainPolicy, run_episode
from quadmanip_gym.envs.env import QuadManipEnv
from quadmanip_gym.envs.factory import make_env
from quadmanip_gym.envs.layout import action_names
from quadmanip_gym.errors import UserError

FRESH_EPISODES = 2  # a trial's episodes when they are not paired (fresh seeds per trial)
PAIRED = "paired_episodes"  # the study's user attribute: its trials' pairing (None: fresh episodes)


@dataclass(frozen=True)
class TableEntry:
    """A lookup table's entry (agents.tables) that a study tunes; its key names the study (SINGLE, key "": the
    env's one vector, no table). Without `table` the entry is one vector for the whole episode. With `table` (the families' rows) the trials play
    that table with this entry in it, as it will be played (a steady-push entry: the family's vector until the
    sensed force reads steady). A study starts at its references, the spec's gains (GP4 in trot; with `table` the
    family's vector first), and at each one's moves of one gain to either edge of the box: an engineer turns one
    knob at a time first, and so does the search (TPE then samples from what they showed)."""

    key: str
    table: dict | None = None

    def study_name(self, env_id: str) -> str:
        return f"quadmanip-{env_id}" + (f"-lookup-{self.key}" if self.key else "")

    def policy(self, env: QuadManipEnv, params: dict[str, float]):
        if self.table is None:
            return fixed_policy(env, params)
        return LookupPolicy(env, self.table | {self.key: {"best_params": params}})

    def starts(self, env: QuadManipEnv) -> list[dict[str, float]]:
        """The trials a new study plays first: its references (the family's vector with a table, and the spec's
        gains, with GP4 in trot: the baseline the suite measures against, as the headroom grid's centre) and their
        one-gain moves, each vector once."""
        names = action_names(env.trot)
        starts = [dict(zip(names, FixedGainPolicy(env, "gp4").action.tolist()))]
        if self.table is not None:
            starts.insert(0, self.table[self.key.split(":")[0]]["best_params"])
        starts += [s | {n: edge} for s in starts for n in names for edge in (-1.0, 1.0)]
        return [dict(zip(names, v)) for v in dict.fromkeys(tuple(s[n] for n in names) for s in starts)]


SINGLE = TableEntry("")  # Optuna's one vector for the env: study "quadmanip-ENV"


def fixed_policy(env: QuadManipEnv, params: dict[str, float]) -> FixedActionPolicy:
    """The policy of a study's parameters (one value in [-1, 1] per action entry, by name)."""
    return FixedActionPolicy([params[name] for name in action_names(env.trot)])


def storage_from(url: str | None):
    """An Optuna storage from None, "journal:PATH" or an RDB URL."""
    if url is None:
        return None
    import optuna

    if url.startswith("journal:"):
        from optuna.storages.journal import JournalFileBackend

        return optuna.storages.JournalStorage(JournalFileBackend(url[len("journal:"):]))
    return url


def _suggest(trial, env: QuadManipEnv) -> dict[str, float]:
    """One trial's vector: every action entry in [-1, 1]."""
    return {name: trial.suggest_float(name, -1.0, 1.0) for name in action_names(env.trot)}


def optimize(
    env_id: str,
    budget_seconds: float,
    storage: str | None = None,
    entry: TableEntry = SINGLE,
    seed: int = 0,
    paired_episodes: int | None = None,
    env_kwargs: dict | None = None,
    progress=None,
) -> dict:
    """Run (or continue) a TPE study until its trials have simulated `budget_seconds`; returns best params and history.
    `entry`: what the study tunes, the env's one vector (SINGLE) or a table entry (study "...-lookup-KEY")."""
    import optuna

    _check_budget(budget_seconds)
    _check_paired(paired_episodes)
    episodes = paired_episodes or FRESH_EPISODES
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    env = make_env(env_id, **(env_kwargs or {}))
    study = _open_study(env, storage, entry, seed, paired_episodes)

    def objective(trial):
        policy = entry.policy(env, _suggest(trial, env))
        first = OPTUNA_SEED_BASE + (0 if paired_episodes else 100 * trial.number)
        results = [run_episode(env, policy, first + k) for k in range(episodes)]
        simulated = sum(r["simulated_s"] for r in results)
        trial.set_user_attr("simulated_s", simulated)
        if progress is not None:
            progress(simulated)
        return float(np.mean([r["reward"] for r in results]))

    def stop_at_budget(study, trial):
        if _spent(study) >= budget_seconds:
            study.stop()

    if _spent(study) < budget_seconds:
        study.optimize(objective, callbacks=[stop_at_budget])
    env.close()
    history, total = [], 0.0
    for t in study.trials:
        if t.value is not None:
            total += t.user_attrs.get("simulated_s", 0.0)
            history.append({"simulated_s": total, "value": t.value})
    return {"best_params": study.best_params, "best_value": study.best_value, "history": history,
            "trials": len(history), "simulated_s": total}  # played trials (a queued start is not one yet)


def _open_study(env: QuadManipEnv, storage: str | None, entry: TableEntry, seed: int, paired_episodes):
    """The study, created with its first trials queued (TableEntry.starts), or loaded if it ran with the same
    pairing (scores of other episodes do not compare)."""
    import optuna

    study = optuna.create_study(direction="maximize", storage=storage_from(storage),
                                study_name=entry.study_name(env.env_id), load_if_exists=True,
                                sampler=optuna.samplers.TPESampler(seed=seed))
    if not study.trials:
        study.set_user_attr(PAIRED, paired_episodes)  # before the first trial: a parallel worker sees both or neither
        for start in entry.starts(env):
            study.enqueue_trial(start)
    elif study.user_attrs.get(PAIRED) != paired_episodes:
        raise UserError(f"Optuna study {study.study_name!r} in {storage} ran with paired episodes = "
                        f"{study.user_attrs.get(PAIRED)}, not {paired_episodes}: give its --optuna-paired, or another "
                        f"--storage")
    return study


def _check_budget(budget_seconds: float) -> None:
    if not (isinstance(budget_seconds, (int, float)) and math.isfinite(budget_seconds) and budget_seconds > 0):
        raise UserError(f"the Optuna budget must be a finite number of simulated seconds > 0, got {budget_seconds!r}")


def _check_paired(paired_episodes) -> None:
    if paired_episodes is not None and not (isinstance(paired_episodes, int) and 1 <= paired_episodes <= 100):
        raise UserError(f"paired episodes per Optuna trial must be an integer in [1, 100], got {paired_episodes!r}")


def _worker(kwargs: dict) -> None:
    optimize(**kwargs)


def _spent(study) -> float:
    """Simulated seconds a study's trials have spent (each trial records its own)."""
    return sum(t.user_attrs.get("simulated_s", 0.0) for t in study.trials)


def _simulated_seconds(storage: str, name: str) -> float:
    """Simulated seconds the trials of a stored study have spent so far (0 before it exists)."""
    import optuna

    try:
        study = optuna.load_study(study_name=name, storage=storage_from(storage))
    except KeyError:
        return 0.0
    return _spent(study)


def optimize_parallel(n_jobs: int, storage: str, progress=None, ray: str | None = None, **kwargs) -> dict:
    """`n_jobs` processes share one study through `storage` (a journal file or an RDB URL) and one budget;
    with `ray` ("local" or an address) they are Ray actors (on a cluster, give an RDB URL all machines reach).

    The workers cannot call `progress` (it stays in this process); this process reads the study's
    spent simulated seconds from the storage every few seconds and reports their increase.
    """
    if n_jobs <= 1 and ray is None:
        return optimize(storage=storage, progress=progress, **kwargs)
    _check_budget(kwargs["budget_seconds"])  # here, not only in the workers: before any process starts
    _check_paired(kwargs.get("paired_episodes"))
    if storage is None:
        raise UserError("n_jobs > 1 needs a shared --storage (e.g. journal:study.log)")
    seed = kwargs.pop("seed", 0)
    entry = kwargs.get("entry", SINGLE)
    name = entry.study_name(kwargs["env_id"])
    env = make_env(kwargs["env_id"], **(kwargs.get("env_kwargs") or {}))
    _open_study(env, storage, entry, seed, kwargs.get("paired_episodes"))  # its starts queued once
    env.close()
    jobs = [dict(kwargs, storage=storage, seed=seed + k) for k in range(n_jobs)]
    from agents.cluster import worker_pool

    with worker_pool(n_jobs, ray) as pool:
        pending = pool.map_async(_worker, jobs)
        reported = 0.0
        while not pending.ready():
            pending.wait(5.0)
            if progress is not None:
                spent = _simulated_seconds(storage, name)
                progress(spent - reported)
                reported = spent
        pending.get()  # re-raises a worker's error here
    return optimize(storage=storage, seed=seed, **kwargs)  # reads the finished study (the budget is spent)
