"""Evaluate a tuner against the paper's fixed gaits, a random policy and the Optuna baseline, on the same episodes.

Episodes use fixed evaluation seeds (10**6 + i) that training and Optuna never use. Writes a
markdown and JSON table, a bar plot of the rewards and learning curves (reward against
simulated seconds: the tuner's training episodes and the Optuna trials).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from agents.common import EVAL_SEED_BASE, check_compatible, read_meta
from agents.optuna_baseline import SpecRelativePolicy, optimize_parallel, run_episode
from controllers.gait import PAPER_GAITS
from quadmanip_gym.envs import FixedGainPolicy, QuadManipEnv, action_ranges

SHIPPED = Path(__file__).parent / "tuners"


def check_for_env(meta: dict, env: QuadManipEnv) -> None:
    """Refuse a checkpoint that was not trained for this env (id, layout, action ranges)."""
    check_compatible(meta, env.env_id, env.observation_space.shape, env.action_space.shape, action_ranges(env.cfg))


class TunerPolicy:
    """A trained model with its observation normalisation, acting deterministically."""

    def __init__(self, folder: str | Path, env: QuadManipEnv):
        import pickle

        from stable_baselines3 import PPO, SAC

        folder = Path(folder)
        self.meta = read_meta(folder)
        check_for_env(self.meta, env)
        self.model = {"ppo": PPO, "sac": SAC}[self.meta["algo"]].load(folder / "model.zip", device="cpu")
        self.obs_rms, self.clip, self.epsilon = None, 10.0, 1e-8
        if (folder / "vecnormalize.pkl").exists():
            with open(folder / "vecnormalize.pkl", "rb") as f:  # trusted input: SB3's own pickle
                normalizer = pickle.load(f)
            if normalizer.norm_obs:
                self.obs_rms, self.clip, self.epsilon = normalizer.obs_rms, normalizer.clip_obs, normalizer.epsilon

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float64)
        if self.obs_rms is not None:
            obs = np.clip((obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon), -self.clip, self.clip)
        action, _ = self.model.predict(obs.astype(np.float32), deterministic=True)
        return action


class RandomPolicy:
    """Uniform actions; seeded per episode, so an episode's draws do not depend on which process runs it."""

    def __init__(self, env: QuadManipEnv, seed: int = 0):
        self.space = env.action_space
        self.space.seed(seed)

    def __call__(self, observation):
        return self.space.sample()


_process_env: QuadManipEnv | None = None
_worker_policies: dict[str, object] = {}


def _init_worker(env_id: str, env_kwargs: dict | None) -> None:
    """One env per process, and its policies built once (a tuner loads its model once)."""
    global _process_env
    import torch

    torch.set_num_threads(1)
    _process_env = QuadManipEnv(env_id, **(env_kwargs or {}))
    _worker_policies.clear()


def _episode(job: tuple[str, object, int]) -> dict:
    """One held-out episode of one policy (name, what builds it, seed) in this process's env."""
    name, spec, seed = job
    env = _process_env
    if name == "random":
        return run_episode(env, RandomPolicy(env, seed=seed), seed)
    if name not in _worker_policies:
        build = {"tuner": lambda: TunerPolicy(spec, env), "optuna": lambda: SpecRelativePolicy(env, spec)}
        _worker_policies[name] = build.get(name, lambda: FixedGainPolicy(env, name))()
    return run_episode(env, _worker_policies[name], seed)


def _run_episodes(env_id: str, env_kwargs: dict | None, jobs: list, n_jobs: int):
    """Results of the episodes, in the jobs' order, from `n_jobs` processes (episodes are independent:
    each is seeded, so the results do not depend on n_jobs)."""
    if n_jobs <= 1:
        _init_worker(env_id, env_kwargs)
        try:
            yield from map(_episode, jobs)
        finally:
            _process_env.close()
        return
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(n_jobs, initializer=_init_worker, initargs=(env_id, env_kwargs)) as pool:
        yield from pool.imap(_episode, jobs)


def summarize(results: list[dict]) -> dict:
    rewards = [r["reward"] for r in results]
    return {
        "reward_mean": float(np.mean(rewards)), "reward_std": float(np.std(rewards)),
        "base_err_mean": float(np.mean([r["base_err"] for r in results])),
        "ee_err_mean": float(np.mean([r["ee_err"] for r in results])),
        "spec_dev_mean": float(np.mean([r["spec_dev"] for r in results])),
        "falls": int(sum(r["fell"] for r in results)), "qp_failures": int(sum(r["qp_failures"] for r in results)),
    }


def evaluate(
    env_id: str,
    model: str | Path | None = None,
    episodes: int = 50,
    out: str | Path = "out/evaluate",
    json_path: str | Path | None = None,
    optuna_budget: float | None = None,
    storage: str | None = None,
    n_jobs: int = 1,
    env_kwargs: dict | None = None,
    progress=None,
) -> dict:
    """Compare the policies on `episodes` held-out episodes; writes table, JSON and plots into `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env = QuadManipEnv(env_id, **(env_kwargs or {}))
    folder = Path(model) if model is not None else SHIPPED / env_id
    meta = None
    specs: dict[str, object] = {}  # policy name -> what builds it (picklable, for worker processes)
    if (folder / "meta.json").exists():
        meta = read_meta(folder)
        check_for_env(meta, env)
        specs["tuner"] = str(folder)
    elif model is not None:
        raise FileNotFoundError(f"no tuner checkpoint at {folder}")
    else:
        print(f"no tuner ships for {env_id}: evaluating the baselines only (pass --model DIR for a trained one)")
    env.close()
    specs |= {gp: None for gp in PAPER_GAITS}
    specs["random"] = None
    budget = optuna_budget if optuna_budget is not None else (meta["simulated_seconds"] if meta else 60.0)
    study = optimize_parallel(
        n_jobs, storage, env_id=env_id, budget_seconds=budget, env_kwargs=env_kwargs,
        progress=None if progress is None else (lambda s: progress("optuna", s)),
    )
    specs["optuna"] = study["best_params"]

    jobs = [(name, spec, EVAL_SEED_BASE + i) for name, spec in specs.items() for i in range(episodes)]
    results: dict[str, list[dict]] = {name: [] for name in specs}
    for (name, _, _), result in zip(jobs, _run_episodes(env_id, env_kwargs, jobs, n_jobs)):
        results[name].append(result)
        if progress is not None:
            progress(name, result["simulated_s"])
    table = {name: summarize(r) for name, r in results.items()}
    doc = {"policies": table, "episodes": episodes, "env": env_id,
           "optuna": {"budget_simulated_s": budget, "trials": study["trials"], "best_params": study["best_params"]},
           "tuner": meta}
    (out / "evaluation.json").write_text(json.dumps(doc, indent=2))
    if json_path is not None:
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(json_path).write_text(json.dumps(doc, indent=2))
    (out / "evaluation.md").write_text(markdown(doc))
    _plots(doc, study, folder if meta else None, meta["algo"].upper() if meta else "", out)
    return doc


def markdown(doc: dict) -> str:
    lines = [f"# {doc['env']}: {doc['episodes']} held-out episodes", "",
             "| policy | reward (mean +- std) | base err [mm] | EE err [mm] | spec dev | falls | QP failures |",
             "|---|---|---|---|---|---|---|"]
    for name, s in doc["policies"].items():
        lines.append(f"| {name} | {s['reward_mean']:.2f} +- {s['reward_std']:.2f} | {s['base_err_mean']:.2f} | "
                     f"{s['ee_err_mean']:.2f} | {s['spec_dev_mean']:.3f} | {s['falls']} | {s['qp_failures']} |")
    p = doc["policies"]
    if "tuner" in p:
        best_gp = max(("gp1", "gp2", "gp3", "gp4"), key=lambda g: p[g]["reward_mean"])
        gain = 1.0 - p["tuner"]["reward_mean"] / p[best_gp]["reward_mean"] if p[best_gp]["reward_mean"] else float("nan")
        lines += ["", f"Tuner vs best fixed gait ({best_gp}): reward {100 * gain:+.1f} % closer to zero "
                      f"(target >= 20 %); vs Optuna: {p['tuner']['reward_mean'] - p['optuna']['reward_mean']:+.2f}."]
    return "\n".join(lines) + "\n"


def _plots(doc: dict, study: dict, tuner_folder: Path | None, algo: str, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(doc["policies"])
    means = [doc["policies"][n]["reward_mean"] for n in names]
    stds = [doc["policies"][n]["reward_std"] for n in names]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.bar(names, means, yerr=stds, color=["tab:green" if n == "tuner" else "tab:gray" for n in names])
    ax.set_ylabel("episode reward")
    ax.set_title(f"{doc['env']}: {doc['episodes']} held-out episodes")
    fig.tight_layout()
    fig.savefig(out / "rewards.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3.5))
    if tuner_folder is not None and (tuner_folder / "learning_curve.csv").exists():
        with open(tuner_folder / "learning_curve.csv") as f:
            rows = list(csv.DictReader(f))
        x = np.array([float(r["simulated_s"]) for r in rows])
        y = np.array([float(r["episode_reward"]) for r in rows])
        ax.plot(x, y, ".", color="tab:green", alpha=0.3, ms=3)
        if len(y) >= 20:
            k = 20
            ax.plot(x[k - 1:], np.convolve(y, np.ones(k) / k, mode="valid"), color="tab:green", label=f"tuner ({algo})")
    hx = [h["simulated_s"] for h in study["history"]]
    hy = np.maximum.accumulate([h["value"] for h in study["history"]]) if study["history"] else []
    ax.plot(hx, hy, color="tab:blue", label="Optuna best so far")
    ax.set_yscale("symlog", linthresh=10.0)  # early exploration costs thousands; the end is tens
    ax.set_xlabel("simulated seconds of training")
    ax.set_ylabel("episode reward (symlog)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "learning_curves.png", dpi=110)
    plt.close(fig)
