"""What each of the tuner's commands runs, as one record: `train`, `sweep` and `evaluate` take one of these
(the CLI builds them from its flags; a script builds them by keyword)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from agents.headroom import HEADROOM_SOBOL


@dataclass(frozen=True)
class TrainJob:
    """What `train` runs: `timesteps` env steps in total of `algo` on `env_id`, checkpointed in `out`.

    On `resume` the checkpoint's env, algorithm, seed, env count and env kwargs hold (a given env or algorithm that
    contradicts them is refused). `hyperparameters` override the config's entries for the algorithm (e.g. n_steps
    for a smoke run). `rerun` ("save:PATH.rrd", "spawn", ...) streams every `rerun_every`-th episode of the first
    env. `ray` ("local" or a Ray cluster's address) runs the envs as Ray actors (agents.cluster). `action_origin`
    (action name -> env action in [-1, 1]) makes a residual tuner whose zero action plays it (agents.origin).
    """

    env_id: str | None = None  # None only on resume: the checkpoint's
    algo: str | None = None  # "ppo" (a new run's default) or "sac"
    timesteps: int = 10_000
    n_envs: int | None = None  # None: the agents config's
    seed: int = 0
    out: str | Path = "out/train"
    config: str | Path = "agents"  # the agents config (a name in configs/ or a path)
    resume: bool = False
    env_kwargs: dict | None = None
    hyperparameters: dict | None = None
    rerun: str | None = None
    rerun_every: int = 50
    ray: str | None = None
    action_origin: dict | None = None


@dataclass(frozen=True)
class SweepJob:
    """What `sweep` runs: `trials` trainings of `algo` on `env_id` to `timesteps` env steps each, probed every
    `probe_every` steps (None: a quarter of them) on `probe_episodes` episodes, into `out`; on Ray (`ray`: None or
    "local" for this machine, with `num_cpus` of it, or a cluster's address); `resume` continues `out`'s sweep.
    Every trial trains a residual tuner about `action_origin` if one is given (agents.origin)."""

    env_id: str
    algo: str = "sac"
    trials: int = 4
    timesteps: int = 2048
    out: str | Path = "out/sweep"
    ray: str | None = None
    resume: bool = False
    config: str | Path = "agents"  # the agents config, whose sweep.<algo> section is the search space
    env_kwargs: dict | None = None
    probe_every: int | None = None
    probe_episodes: int = 2
    num_cpus: int | None = None
    action_origin: dict | None = None


@dataclass(frozen=True)
class EvaluationJob:
    """What `evaluate` plays: the tuner at `model` (None: the shipped one, agents/tuners/<env-id>/) against the
    paper's gaits, a random policy, Optuna's one vector (tuned for `optuna_budget` simulated s; None: the tuner's
    own simulated time; `optuna_paired` = N: every trial plays the same N episodes, agents.optuna_baseline) and,
    with `lookup`, the engineer's lookup table at the same budget ("family": a vector per context family, "push":
    also per family and push class, agents.lookup); `episodes` held-out
    episodes per context of `contexts` (None: every context of configs/suite.yaml). With `headroom`, also every
    vector of the headroom grid (`headroom_sobol` Sobol points), their per-episode best ("oracle") and the
    switching oracle ("oracle:switch": pairs of each episode's best vectors, one until the push, one from it on).

    Results go to `out` (and a copy of evaluation.json to `json_path`); every episode's result to
    `out/episodes.jsonl` as it finishes, and `resume` plays only those not in it. `n_jobs` processes (or Ray
    actors with `ray`: "local" or a cluster's address) give the same results; `storage` is Optuna's study."""

    env_id: str
    model: str | Path | None = None
    episodes: int = 10
    contexts: tuple[str, ...] | None = ("train_like",)
    out: str | Path = "out/evaluate"
    json_path: str | Path | None = None
    optuna_budget: float | None = None
    optuna_paired: int | None = None
    lookup: str | None = None
    headroom: bool = False
    headroom_sobol: int = HEADROOM_SOBOL
    env_kwargs: dict | None = None
    n_jobs: int = 1
    ray: str | None = None
    storage: str | None = None
    resume: bool = False
