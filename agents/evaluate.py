"""Evaluate a tuner against the paper's fixed gaits, a random policy and the Optuna baseline, on held-out contexts.

A context is a named override of the env's config (`configs/suite.yaml`); `--suite` runs them all,
without it only `train_like`. Every policy plays the same episodes (seeds 10**6 + i, which training
and Optuna never use). Writes `evaluation.md` (a table per context and overall), `evaluation.json`
and a grouped bar plot of cost (minus the reward) and rendering error per context.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from agents.common import EVAL_SEED_BASE, check_for_env, read_meta
from agents.episode_cache import check_config, job_key, played_config, read_cache
from agents.export import TunerPolicy
from agents.headroom import SwitchPolicy, headroom_grid, observable_rows, oracle, switch_jobs, switch_oracle
from agents.jobs import EvaluationJob
from agents.lookup import LOOKUPS, tune_table
from agents.optuna_baseline import fixed_policy, optimize_parallel
from agents.origin import FAMILIES
from agents.shipped import SHIPPED
from agents.suite_report import GRID, SWITCH, markdown, plot
from agents.tables import LookupPolicy
from controllers.gait import PAPER_GAITS
from quadmanip_gym.config import merge, read_yaml
from quadmanip_gym.envs.baselines import FixedGainPolicy, RandomPolicy, run_episode
from quadmanip_gym.envs.env import QuadManipEnv
from quadmanip_gym.envs.factory import env_config, make_env
from quadmanip_gym.errors import ConfigError, UserError

METRICS = ("reward_mean", "reward_std", "render_err_mean", "render_err_std", "track_err_mean", "energy_mean",
           "spec_dev_mean", "clamped_share", "falls", "qp_failures", "velocity_limit_hits")


def load_suite(env_id: str, names: list[str] | None = None, path: str | Path = "suite") -> dict[str, dict]:
    """The named contexts of an env id (`configs/suite.yaml`), all or those in `names`."""
    contexts = read_yaml(path).get(env_id)
    if not contexts:
        raise ConfigError(f"no evaluation contexts for {env_id} in {path}")
    if names is None:
        return contexts
    unknown = [n for n in names if n not in contexts]
    if unknown:
        raise ConfigError(f"unknown context(s) {unknown} for {env_id}; known: {', '.join(contexts)}")
    return {n: contexts[n] for n in names}


_process: dict = {"envs": {}, "policies": {}}


def _init_worker(env_id: str, env_kwargs: dict | None) -> None:
    import torch

    torch.set_num_threads(1)
    _process.update(env_id=env_id, env_kwargs=env_kwargs or {}, envs={}, policies={})


def _env(context: str, overrides: dict) -> QuadManipEnv:
    envs = _process["envs"]
    if context not in envs:
        envs[context] = make_env(_process["env_id"], **merge(_process["env_kwargs"], overrides))
    return envs[context]


def _episode(job: tuple) -> dict:
    """One held-out episode: (context, its overrides, policy name, what builds the policy, seed)."""
    context, overrides, name, spec, seed = job
    env = _env(context, overrides)
    if name == "random":
        return run_episode(env, RandomPolicy(env, seed=seed), seed)
    # One policy per context, name and content: a switch policy reads its own env's clock, and two tables of one
    # name are two policies.
    policies, key = _process["policies"], json.dumps([context, name, spec], sort_keys=True, default=str)
    if key not in policies:
        # A grid vector and a residual tuner's single origin are, like Optuna's, action values by name; a table
        # origin (agents.origin) is played as a lookup table.
        kind = "optuna" if name.startswith(GRID) or name == "origin" else "switch" if name.startswith(SWITCH) else name
        if name == "origin" and FAMILIES in spec:
            kind, spec = "lookup", {family: {"best_params": v} for family, v in spec[FAMILIES].items()}
        build = {"tuner": lambda: TunerPolicy(spec, env), "optuna": lambda: fixed_policy(env, spec),
                 "spec": lambda: FixedGainPolicy(env), "lookup": lambda: LookupPolicy(env, spec),
                 "switch": lambda: SwitchPolicy(env, spec)}
        policies[key] = build.get(kind, lambda: FixedGainPolicy(env, name))()
    return run_episode(env, policies[key], seed)


def _results(env_id: str, env_kwargs: dict | None, jobs: list, n_jobs: int, ray: str | None = None):
    """The jobs' episode results, yielded in job order as they finish."""
    _init_worker(env_id, env_kwargs)
    if n_jobs <= 1 and ray is None:
        try:
            for job in jobs:
                yield _episode(job)
        finally:
            for env in _process["envs"].values():
                env.close()
        return
    from agents.cluster import worker_pool

    with worker_pool(n_jobs, ray, _init_worker, (env_id, env_kwargs)) as pool:
        yield from pool.imap(_episode, jobs)


def _run(env_id: str, env_kwargs: dict | None, jobs: list, n_jobs: int, progress, ray: str | None = None,
         cache: Path | None = None, resume: bool = False) -> list[dict]:
    """Every job's episode result, in job order. With a `cache` file each result is appended to it as it comes
    (JSON lines); with `resume` the jobs it holds already (same context, policy, vector and seed) are not
    played again, so an interrupted evaluation continues where it stopped."""
    done = read_cache(cache) if cache is not None and resume else {}
    todo = [job for job in jobs if job_key(job) not in done]
    if progress is not None and len(jobs) > len(todo):
        progress(len(jobs) - len(todo))
    sink = None if cache is None else cache.open("a" if resume else "w")
    try:
        for job, result in zip(todo, _results(env_id, env_kwargs, todo, n_jobs, ray)):
            key = job_key(job)
            done[key] = result
            if sink is not None:
                sink.write(json.dumps({"key": key, "result": result}) + "\n")
                sink.flush()
            if progress is not None:
                progress(1)
    finally:
        if sink is not None:
            sink.close()
    return [done[job_key(job)] for job in jobs]


def _reset_infos(env_id: str, env_kwargs: dict | None, chosen: dict, episodes: int) -> dict[str, list[dict]]:
    """Per context, the reset `info` of each held-out episode (spec, push, plant: what its seed draws)."""
    out = {}
    for context, overrides in chosen.items():
        env = make_env(env_id, **merge(env_kwargs or {}, overrides))
        try:
            out[context] = [env.reset(seed=EVAL_SEED_BASE + i)[1] for i in range(episodes)]
        finally:
            env.close()
    return out


def summarize(results: list[dict]) -> dict:
    mean = lambda key: float(np.mean([r[key] for r in results]))  # noqa: E731
    rewards = [r["reward"] for r in results]
    return {
        "reward_mean": float(np.mean(rewards)), "reward_std": float(np.std(rewards)),
        "render_err_mean": mean("render_err"), "render_err_std": float(np.std([r["render_err"] for r in results])),
        "track_err_mean": mean("track_err"), "clamped_share": mean("clamped_share"),
        "energy_mean": mean("energy_J"), "spec_dev_mean": mean("spec_dev"),
        "falls": int(sum(r["fell"] for r in results)), "qp_failures": int(sum(r["qp_failures"] for r in results)),
        "velocity_limit_hits": int(sum(r["velocity_limit_hits"] for r in results)),
    }


def overall(contexts: dict) -> dict:
    """Per policy: the mean over contexts of each mean, the sum of the counts; reward_std is the
    standard deviation of the context means."""
    policies = next(iter(contexts.values()))["policies"]
    out = {}
    for name in policies:
        rows = [c["policies"][name] for c in contexts.values()]
        out[name] = {k: float(np.mean([r[k] for r in rows])) for k in METRICS if k not in ("falls", "qp_failures",
                                                                                            "velocity_limit_hits")}
        out[name]["reward_std"] = float(np.std([r["reward_mean"] for r in rows]))
        out[name] |= {k: int(sum(r[k] for r in rows)) for k in ("falls", "qp_failures", "velocity_limit_hits")}
    return out


def _policies(env_id: str, folder: Path, env_kwargs: dict | None, headroom: bool, sobol: int,
              shipped: bool = False) -> tuple[dict | None, dict[str, object]]:
    """(the tuner's meta or None, policy name -> what builds it): the tuner if `folder` holds one made for this
    env (and a residual tuner's origin, agents.origin), the paper's gaits (trot) or the spec (stance), random,
    and with `headroom` the grid. A `shipped` tuner that does not fit this env (e.g. a campaign on another action
    box) is left out with a message; any other tuner that does not fit is an error. The specs are picklable, for
    worker processes."""
    env = make_env(env_id, **(env_kwargs or {}))
    meta, specs = None, {}
    try:
        meta = _tuner_meta(folder, env, shipped)
        if meta is not None:
            specs["tuner"] = str(folder)
            if meta.get("action_origin") is not None:  # a residual tuner: also the vector it started from
                specs["origin"] = meta["action_origin"]
        specs |= {gp: None for gp in PAPER_GAITS} if env.trot else {"spec": None}
        if headroom:
            specs |= headroom_grid(env, sobol)
    finally:
        env.close()
    specs["random"] = None
    return meta, specs


def _tuner_meta(folder: Path, env: QuadManipEnv, shipped: bool) -> dict | None:
    """The tuner's meta, checked against the env; None (said) where the shipped one is missing or does not fit."""
    if not (folder / "meta.json").exists():
        print(f"no tuner ships for {env.env_id}: evaluating the baselines only (pass --model DIR for a trained one)")
        return None
    meta = read_meta(folder)
    try:
        check_for_env(meta, env)
    except UserError as error:
        if not shipped:
            raise
        print(f"the shipped tuner does not fit this env ({error}): evaluating the baselines only")
        return None
    return meta


def _tuned_baselines(job: EvaluationJob, budget: float, progress) -> dict[str, dict]:
    """The baselines tuned at the tuner's budget: Optuna's one vector and (with `lookup`) the engineer's table;
    name -> {"policy": what builds it, "report": what evaluation.json says of it}."""
    report = None if progress is None else (lambda s: progress("optuna", s))
    parallel = {"n_jobs": job.n_jobs, "storage": job.storage, "ray": job.ray, "paired_episodes": job.optuna_paired}
    study = optimize_parallel(**parallel, env_id=job.env_id, budget_seconds=budget, env_kwargs=job.env_kwargs,
                              progress=report)
    out = {"optuna": {"policy": study["best_params"], "report": {
        "budget_simulated_s": budget, "paired_episodes": job.optuna_paired, "trials": study["trials"],
        "best_params": study["best_params"]}}}
    if job.lookup:
        cfg = env_config(job.env_id, job.env_kwargs)
        table = tune_table(job.env_id, cfg.mode == "trot", cfg.command_speed, budget, job.env_kwargs, report,
                           push=job.lookup == "push", **parallel)
        out["lookup"] = {"policy": table, "report": {"budget_simulated_s": budget, "paired_episodes": job.optuna_paired,
                                                     "families": table}}
    return out


def _origin_is_lookup(specs: dict) -> bool:
    """Whether a residual tuner's origin is the lookup table this evaluation tuned (the same vectors per family)."""
    origin, lookup = specs.get("origin"), specs.get("lookup")
    if not isinstance(origin, dict) or FAMILIES not in origin or lookup is None:
        return False
    return origin[FAMILIES] == {family: row["best_params"] for family, row in lookup.items()}


def _headroom_rows(job: EvaluationJob, chosen: dict, specs: dict, by: dict, progress) -> None:
    """Into `by` (context -> policy -> episode rows): the grid's oracle, its switching oracle (its episodes played
    here, after the grid's, into the same cache) and the out-of-sample choice rules."""
    seeds = [EVAL_SEED_BASE + i for i in range(job.episodes)]
    for c in by:
        by[c]["oracle"] = oracle(by[c])
    jobs = switch_jobs(by, specs, chosen, seeds)
    results = _run(job.env_id, job.env_kwargs, jobs, job.n_jobs,
                   None if progress is None else (lambda n: progress("switch", n)), job.ray,
                   cache=Path(job.out) / "episodes.jsonl", resume=True)  # (appends to this run's cache)
    for c, rows in switch_oracle(by, jobs, results, seeds).items():
        by[c]["oracle:switch"] = rows
    for c, rows in observable_rows(by, _reset_infos(job.env_id, job.env_kwargs, chosen, job.episodes)).items():
        by[c] |= rows


def evaluate(job: EvaluationJob, progress=None) -> dict:
    """Compare the policies on `job.episodes` held-out episodes per context (agents.jobs.EvaluationJob); writes
    tables, JSON and a plot into `job.out`. `progress(stage, amount)`: Optuna's simulated seconds, the suite's
    episodes."""
    env_id, episodes, model = job.env_id, job.episodes, job.model
    if episodes < 1:
        raise UserError(f"episodes must be >= 1, got {episodes}")
    if job.lookup not in (None, *LOOKUPS):
        raise UserError(f"lookup must be one of {LOOKUPS} (or None), got {job.lookup!r}")
    folder = Path(model) if model is not None else SHIPPED / env_id
    if model is not None and not (folder / "meta.json").exists():
        raise UserError(f"no tuner checkpoint at {folder} (no meta.json)")
    chosen = load_suite(env_id, None if job.contexts is None else list(job.contexts))
    out = Path(job.out)
    out.mkdir(parents=True, exist_ok=True)
    # before any tuning: a cache from another env config is refused before Optuna spends its budget
    check_config(out / "episodes.jsonl", played_config(env_id, job.env_kwargs), job.resume)
    meta, specs = _policies(env_id, folder, job.env_kwargs, job.headroom, job.headroom_sobol, model is None)
    budget = job.optuna_budget if job.optuna_budget is not None else (meta["simulated_seconds"] if meta else 60.0)
    tuned = _tuned_baselines(job, budget, progress)
    specs |= {name: row["policy"] for name, row in tuned.items()}
    origin_is_lookup = _origin_is_lookup(specs)  # a residual about this very table: its origin plays as the lookup

    jobs = [(c, o, name, spec, EVAL_SEED_BASE + i) for c, o in chosen.items() for name, spec in specs.items()
            for i in range(episodes) if not (origin_is_lookup and name == "origin")]
    results = _run(env_id, job.env_kwargs, jobs, job.n_jobs,
                   None if progress is None else (lambda n: progress("suite", n)), job.ray,
                   cache=out / "episodes.jsonl", resume=job.resume)
    by = {}
    for (c, _, name, _, _), r in zip(jobs, results):
        by.setdefault(c, {}).setdefault(name, []).append(r)
    if origin_is_lookup:
        for c in by:
            by[c]["origin"] = by[c]["lookup"]
    if job.headroom:
        _headroom_rows(job, chosen, specs, by, progress)
    table = {c: {"overrides": chosen[c], "policies": {n: summarize(r) for n, r in by[c].items()}} for c in chosen}
    doc = {"env": env_id, "episodes": episodes, "contexts": table, "overall": overall(table),
           **{name: row["report"] for name, row in tuned.items()}, "tuner": meta}
    text = json.dumps(doc, indent=2)
    (out / "evaluation.json").write_text(text)
    if job.json_path is not None:
        Path(job.json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(job.json_path).write_text(text)
    (out / "evaluation.md").write_text(markdown(doc))
    plot(doc, out / "suite.png")
    return doc
