"""Is every point of an env's action box safe? (`quadmanip safety`)

Plays episodes of an env at every corner of its action box (each entry at -1 or +1, held for the
whole episode; the corners in turn, so `episodes` >= 2^n visits each at least once) and of the
random policy, on seeds that training and evaluation never use. Safe: no fall and failed QP
solves on at most `MAX_FAILURE_RATE` of the ticks, for the corners and for the random policy.
"""

from __future__ import annotations

import itertools

import numpy as np

from quadmanip_gym.envs.baselines import FixedActionPolicy, RandomPolicy, run_episode
from quadmanip_gym.experiments.jobs import run_jobs

MAX_FAILURE_RATE = 1e-4  # failed QP solves per tick
SEED_BASE = 3 * 10**6  # disjoint from training (s * 1000 + k), evaluation (10**6 + i) and Optuna (2 * 10**6 + ...)


def corners(n: int) -> list[tuple[float, ...]]:
    """The 2^n corners of [-1, 1]^n in a fixed shuffled order, so that a partial campaign still spreads over the box."""
    box = list(itertools.product((-1.0, 1.0), repeat=n))
    return [box[i] for i in np.random.default_rng(0).permutation(len(box))]


_envs: dict = {}  # one env per process and config, built once


def _episode(job: tuple) -> dict:
    env_id, env_kwargs, policy, seed = job
    from quadmanip_gym.envs.factory import make_env

    key = (env_id, repr(sorted(env_kwargs.items())))
    if key not in _envs:
        _envs[key] = make_env(env_id, **env_kwargs)
    env = _envs[key]
    act = RandomPolicy(env, seed=seed) if policy == "random" else FixedActionPolicy(policy)
    r = run_episode(env, act, seed)
    return {"policy": "random" if policy == "random" else list(policy), "seed": seed,
            "ticks": round(r["simulated_s"] / env.dt), "qp_failures": r["qp_failures"],
            "velocity_limit_hits": r["velocity_limit_hits"], "fell": r["fell"], "reason": r["termination_reason"]}


def box_safety(env_id: str, episodes: int = 50, n_jobs: int = 1, env_kwargs: dict | None = None,
               progress=None) -> dict:
    """`episodes` at the corners (in turn) and `episodes` of the random policy; the verdict per group."""
    from quadmanip_gym.envs.factory import make_env

    env = make_env(env_id, **(env_kwargs or {}))
    n = env.action_space.shape[0]
    env.close()
    box = corners(n)
    jobs = [(env_id, env_kwargs or {}, box[i % len(box)], SEED_BASE + i) for i in range(episodes)]
    jobs += [(env_id, env_kwargs or {}, "random", SEED_BASE + 10**5 + i) for i in range(episodes)]
    results = run_jobs(_episode, jobs, n_jobs=n_jobs, progress=progress)
    groups = {"corners": results[:episodes], "random": results[episodes:]}
    summary = {}
    for name, rows in groups.items():
        ticks = sum(r["ticks"] for r in rows)
        failures = sum(r["qp_failures"] for r in rows)
        falls = sum(r["fell"] for r in rows)
        summary[name] = {"episodes": len(rows), "ticks": ticks, "falls": falls, "qp_failures": failures,
                         "failure_rate": failures / max(ticks, 1),
                         "velocity_limit_hits": sum(r["velocity_limit_hits"] for r in rows),
                         "corners_visited": len({tuple(r["policy"]) for r in rows}) if name == "corners" else None,
                         "safe": falls == 0 and failures <= MAX_FAILURE_RATE * ticks}
    worst = sorted((r for r in results if r["fell"] or r["qp_failures"]), key=lambda r: -r["qp_failures"])[:10]
    return {"env": env_id, "corners_in_box": len(box), "max_failure_rate": MAX_FAILURE_RATE, "groups": summary,
            "worst_episodes": worst, "episodes": results}


def markdown(doc: dict) -> str:
    lines = [f"# {doc['env']}: action-box safety", "",
             f"Safe = 0 falls and failed QP solves on at most {doc['max_failure_rate']:g} of the ticks.", "",
             "| group | episodes | ticks | falls | QP failures | rate | ticks over a speed limit | safe |",
             "|---|---|---|---|---|---|---|---|"]
    for name, g in doc["groups"].items():
        label = f"{name} ({g['corners_visited']} of {doc['corners_in_box']})" if g["corners_visited"] else name
        lines.append(f"| {label} | {g['episodes']} | {g['ticks']} | {g['falls']} | {g['qp_failures']} | "
                     f"{g['failure_rate']:.2e} | {g['velocity_limit_hits']} | {'yes' if g['safe'] else 'NO'} |")
    if doc["worst_episodes"]:
        lines += ["", "Worst episodes:", ""]
        lines += [f"- {r['policy']} seed {r['seed']}: {r['qp_failures']} QP failures, fell {r['fell']} {r['reason']}"
                  for r in doc["worst_episodes"]]
    return "\n".join(lines) + "\n"


def is_safe(doc: dict) -> bool:
    return all(g["safe"] for g in doc["groups"].values())



