"""Training sweeps on Ray Tune (`quadmanip sweep`, the `cluster` extra).

N trainings of one env's tuner; their hyperparameters and seeds (`configs/agents.yaml`, `sweep`) are chosen
by Optuna (Ray Tune's `OptunaSearch`), and ASHA stops the weak ones early on the cost (minus the env's reward:
rendering error and the secondary energy term, what training optimises and the suite judges) of probe
episodes run every `probe_every` steps (seeds 5 * 10**6 + i, which training, the suite, the validation runs
and Optuna never use). Writes `DIR/sweep.json` and `DIR/sweep.md`, and exports the best trial's tuner to
`DIR/best`, a folder `quadmanip evaluate --model` accepts. A trial that crashes is reported with its error
and the others go on; `--resume` continues a sweep from `DIR/tune`, each unfinished trial from its last
probe's checkpoint.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from agents.cluster import start_ray
from agents.jobs import SweepJob
from quadmanip_gym.errors import UserError

PROBE_SEED_BASE = 5 * 10**6
METRIC = "cost"  # mean over the probe episodes of minus the episode reward (lower is better)
# Also reported, not chosen on: the probes' time-mean rendering error against the spec. Chosen on alone, it ranks a
# tuner that renders a little better at much more energy above one the suite's cost (the same reward) prefers.
RENDER = "render_err"
POINT = "sweep_point.json"  # in a trial's checkpoint: the probe point it was reported at
DISTRIBUTIONS = ("loguniform", "uniform", "randint", "choice")


def search_space(spec: dict[str, dict[str, list]]) -> dict:
    """Ray Tune's search space from the config's {name: {distribution: arguments}}."""
    from ray import tune

    space = {}
    for name, entry in spec.items():
        if len(entry) != 1 or next(iter(entry)) not in DISTRIBUTIONS:
            raise UserError(f"sweep entry {name!r}: expected one of {DISTRIBUTIONS} with its arguments, got {entry}")
        kind, args = next(iter(entry.items()))
        space[name] = tune.choice(list(args)) if kind == "choice" else getattr(tune, kind)(*args)
    return space


def probe(folder: Path, env_id: str, env_kwargs: dict | None, episodes: int) -> dict[str, float]:
    """The tuner in `folder` on `episodes` probe episodes: its mean cost (METRIC) and rendering error (RENDER)."""
    from agents.export import TunerPolicy
    from quadmanip_gym.envs.factory import make_env

    env = make_env(env_id, **(env_kwargs or {}))
    try:
        return probe_policy(env, TunerPolicy(folder, env), episodes)
    finally:
        env.close()


def probe_policy(env, policy, episodes: int) -> dict[str, float]:
    """`policy` on the first `episodes` probe episodes of `env`: its mean cost (METRIC) and rendering error (RENDER)
    (also what a fixed vector scores there, to read a trial's probes against)."""
    from quadmanip_gym.envs.baselines import run_episode

    results = [run_episode(env, policy, PROBE_SEED_BASE + i) for i in range(episodes)]
    return {METRIC: -float(np.mean([r["reward"] for r in results])),
            RENDER: float(np.mean([r["render_err"] for r in results]))}


def restore_trial(folder: Path, checkpoint) -> int:
    """A trial that Ray restores (`--resume`) goes on from its last reported checkpoint, not from step 0: its tuner
    is copied back into `folder` (a new Ray session's trial folder starts empty). Returns the probe point that
    checkpoint was reported at (0 for a new trial, `checkpoint` None); the tuner may have trained a few steps past
    it (PPO fills whole rollouts), and the next probe point follows the reported one, as without the restore."""
    if checkpoint is None:
        return 0
    shutil.rmtree(folder, ignore_errors=True)
    with checkpoint.as_directory() as saved:
        shutil.copytree(saved, folder)
    point = folder / POINT
    if point.is_file():
        return int(json.loads(point.read_text())["timesteps"])
    return int(json.loads((folder / "meta.json").read_text())["num_timesteps"])  # a checkpoint from before POINT


def next_point(done: int, every: int, timesteps: int) -> int:
    """The probe point after `done` (the last one reported): the next multiple of `every`, at most `timesteps`."""
    return min((done // every + 1) * every, timesteps)


def _trial(config: dict, settings: dict) -> None:
    """One training (a Ray Tune function trainable): train to each probe point, probe, report."""
    import torch
    from ray import tune

    from agents.jobs import TrainJob
    from agents.train import train

    torch.set_num_threads(1)
    hyperparameters = {k: v for k, v in config.items() if k != "seed"}
    folder = Path(tune.get_context().get_trial_dir()) / "tuner"
    done, every = restore_trial(folder, tune.get_checkpoint()), settings["probe_every"]
    while done < settings["timesteps"]:
        done = next_point(done, every, settings["timesteps"])
        train(TrainJob(settings["env_id"], algo=settings["algo"], timesteps=done, n_envs=1,
                       seed=int(config.get("seed", 0)), out=folder, config=settings["config"],
                       resume=(folder / "meta.json").exists(), env_kwargs=settings["env_kwargs"],
                       hyperparameters=hyperparameters, action_origin=settings.get("action_origin")), progress=False)
        probed = probe(folder, settings["env_id"], settings["env_kwargs"], settings["probe_episodes"])
        (folder / POINT).write_text(json.dumps({"timesteps": done}))
        tune.report(probed | {"timesteps": done}, checkpoint=tune.Checkpoint.from_directory(str(folder)))


def sweep(job: SweepJob) -> dict:
    """Run (or resume) a sweep; returns what `sweep.json` holds."""
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler
    from ray.tune.search.optuna import OptunaSearch

    from agents.common import load_agent_config

    env_id, algo, trials, timesteps, probe_episodes = job.env_id, job.algo, job.trials, job.timesteps, job.probe_episodes
    if trials < 1 or timesteps < 1 or probe_episodes < 1:
        raise UserError(f"trials, timesteps and probe_episodes must be >= 1, got {trials}, {timesteps}, {probe_episodes}")
    probe_every = job.probe_every or max(1, timesteps // 4)
    space_spec = load_agent_config(env_id, job.config).sweep.get(algo)
    if not space_spec:
        raise UserError(f"no sweep space for {algo} in the {job.config} config (section sweep.{algo})")
    out = Path(job.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    start_ray(None if job.ray in (None, "local") else job.ray, job.num_cpus)
    settings = {"env_id": env_id, "algo": algo, "timesteps": timesteps, "probe_every": probe_every,
                "probe_episodes": probe_episodes, "env_kwargs": job.env_kwargs or {}, "config": str(job.config),
                "action_origin": job.action_origin}
    trainable = tune.with_resources(tune.with_parameters(_trial, settings=settings), {"cpu": 1})
    if job.resume:
        if not tune.Tuner.can_restore(str(out / "tune")):
            raise UserError(f"no sweep to resume in {out / 'tune'}")
        tuner = tune.Tuner.restore(str(out / "tune"), trainable=trainable, resume_errored=False)
    else:
        tuner = tune.Tuner(
            trainable, param_space=search_space(space_spec),
            tune_config=tune.TuneConfig(
                search_alg=OptunaSearch(seed=0), metric=METRIC, mode="min", num_samples=trials,
                scheduler=ASHAScheduler(time_attr="timesteps", max_t=timesteps, grace_period=probe_every)),
            run_config=tune.RunConfig(name="tune", storage_path=str(out), verbose=0))
    doc = _summary(tuner.fit(), env_id, algo, timesteps, out)
    (out / "sweep.json").write_text(json.dumps(doc, indent=2))
    (out / "sweep.md").write_text(markdown(doc))
    return doc


def _summary(grid, env_id: str, algo: str, timesteps: int, out: Path) -> dict:
    """Every trial's config, metric, status and checkpoint; the best exported to out/best."""
    rows = []
    for result in grid:
        metrics = result.metrics or {}
        reached = metrics.get("timesteps", 0)
        status = "error" if result.error else ("done" if reached >= timesteps else "stopped early")
        rows.append({"config": result.config or _params(result.path), "metric": metrics.get(METRIC),
                     RENDER: metrics.get(RENDER),
                     "status": status, "timesteps": reached,
                     "checkpoint": result.checkpoint.path if result.checkpoint else None,
                     "error": str(result.error).strip().splitlines()[-1] if result.error else None})
    finished = [r for r in rows if r["metric"] is not None and r["checkpoint"] is not None]
    best = min(finished, key=lambda r: r["metric"]) if finished else None
    if best is not None:
        shutil.rmtree(out / "best", ignore_errors=True)
        shutil.copytree(best["checkpoint"], out / "best")
        best = best | {"exported": str(out / "best")}
    return {"env_id": env_id, "algo": algo, "timesteps": timesteps, "metric": METRIC, "trials": rows, "best": best}


def _params(trial_dir: str | None) -> dict:
    """A trial's config from its folder (a restored sweep's errored trials come back without one)."""
    path = Path(trial_dir or "") / "params.json"
    return json.loads(path.read_text()) if path.is_file() else {}


def markdown(doc: dict) -> str:
    lines = [f"# Sweep: {doc['env_id']}, {doc['algo']}, {len(doc['trials'])} trials to {doc['timesteps']} steps", "",
             f"metric: {doc['metric']} on the probe episodes (lower is better)", "",
             f"| trial | config | metric | {RENDER} | status | steps |", "|---|---|---|---|---|---|"]
    for i, r in enumerate(doc["trials"]):
        metric, render = ("n/a" if r.get(k) is None else f"{r[k]:.4f}" for k in ("metric", RENDER))
        config = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in r["config"].items())
        lines.append(f"| {i} | {config} | {metric} | {render} | {r['status']}{': ' + r['error'][:80] if r['error'] else ''} | "
                     f"{r['timesteps']} |")
    best = doc["best"]
    lines += ["", f"best: {best['metric']:.4f}, exported to {best['exported']}" if best else "best: none finished"]
    return "\n".join(lines) + "\n"
