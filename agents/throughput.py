"""Env steps per second through vector envs, as a tuner sees them: SB3's `SubprocVecEnv` per env id, hot path
and number of envs (`quadmanip bench`), and Ray's actors against it with a projection to more workers
(`quadmanip bench --cluster`)."""

from __future__ import annotations

import time

import numpy as np

from agents.cluster import RayVecEnv, start_ray
from agents.common import make_env
from quadmanip_gym.tools.throughput import PATHS


def _make_env(env_id: str, controller_overrides: dict):
    """An env in a worker process (importing this module registers the ids there)."""
    import gymnasium as gym

    return gym.make(env_id, controller_overrides=controller_overrides)


def steps_per_second(venv, steps: int) -> float:
    """Env steps per second of one VecEnv (see `interleaved_steps_per_second`)."""
    return interleaved_steps_per_second({"venv": venv}, steps)["venv"]


def interleaved_steps_per_second(venvs: dict, steps: int) -> dict:
    """Env steps per second of each VecEnv over `steps` steps of every env with zero actions (the spec's gains,
    the gait box's middle), after a seeded first reset; resets of finished episodes count, as in training.

    The VecEnvs take their steps in turns, the order reversed every round (A B, B A, ...), so that a slow
    moment of the machine falls on all of them alike: their ratios are from the same stretch of time.
    """
    order = list(venvs)
    walls = dict.fromkeys(order, 0.0)
    for venv in venvs.values():
        venv.seed(0)
        venv.reset()
    for k in range(steps):
        for name in order if k % 2 == 0 else order[::-1]:
            venv = venvs[name]
            actions = np.zeros((venv.num_envs, *venv.action_space.shape), dtype=np.float32)
            start = time.perf_counter()
            venv.step(actions)
            walls[name] += time.perf_counter() - start
    return {name: venvs[name].num_envs * steps / walls[name] for name in order}


def vec_env_throughput(env_ids=("QuadManip-Trot-v0", "QuadManip-ForceDisturbance-v0"), n_envs=(1, 2),
                       steps: int = 12, progress=None) -> dict:
    """Env steps per second through SB3's SubprocVecEnv (zero actions: the spec's gains, the gait box's middle),
    per env id, path and number of envs: {env_id: {path: {str(n): steps/s}}}. Each figure counts `steps`
    steps of every env after a first reset (resets of finished episodes included, as in training); the two
    paths' VecEnvs are alive together and step in turns (`interleaved_steps_per_second`), so their ratio is
    from the same stretch of time on this machine."""
    from functools import partial

    from stable_baselines3.common.vec_env import SubprocVecEnv

    out: dict = {}
    for env_id in env_ids:
        out[env_id] = {path: {} for path in PATHS}
        for n in n_envs:
            venvs = {path: SubprocVecEnv([partial(_make_env, env_id, {"hot_path": path}) for _ in range(n)],
                                         start_method="spawn")  # as training makes them
                     for path in PATHS}
            try:
                for path, rate in interleaved_steps_per_second(venvs, steps).items():
                    out[env_id][path][str(n)] = rate
            finally:
                for venv in venvs.values():
                    venv.close()
            if progress is not None:
                progress(1)
    return out


# ----- scaling (`quadmanip bench --cluster`) -----

def scaling(env_id: str = "QuadManip-Trot-v0", n_envs=(1, 2), steps: int = 12, pings: int = 200,
            workers=(8, 32, 128), progress=None) -> dict:
    """Env steps per second through SubprocVecEnv and RayVecEnv (zero actions, a local Ray), per number of
    envs, the same run; the actor round trip (a call carrying an observation and an action) against an
    env step inside a worker; and a projection to more workers (see `project`)."""
    from functools import partial

    from stable_baselines3.common.vec_env import SubprocVecEnv

    start_ray(num_cpus=max(n_envs))
    out = {"env_id": env_id, "steps": steps, "subproc": {}, "ray": {}}
    for n in n_envs:
        for kind in ("subproc", "ray"):
            fns = [partial(make_env, env_id) for _ in range(n)]
            venv = SubprocVecEnv(fns, start_method="spawn") if kind == "subproc" else RayVecEnv(fns)
            try:
                out[kind][str(n)] = steps_per_second(venv, steps)
                if kind == "ray" and n == 1:
                    out |= _round_trip(venv, pings)
            finally:
                venv.close()
            if progress is not None:
                progress(1)
    out["ratio"] = {n: out["ray"][n] / out["subproc"][n] for n in out["ray"]}
    out["projection"] = project(out["env_step_s"], out["round_trip_s"], workers)
    return out


def _round_trip(venv: "RayVecEnv", pings: int) -> dict:
    """Median wall of an env step inside the worker, and of a call carrying an observation and an action."""
    ray, actor = venv._ray, venv.actors[0]
    action = np.zeros(venv.action_space.shape, dtype=np.float32)
    payload = (np.zeros(venv.observation_space.shape, dtype=np.float32), action)
    inside = [ray.get(actor.timed_step.remote(action)) for _ in range(8)]
    trips = []
    for _ in range(pings):
        start = time.perf_counter()
        ray.get(actor.ping.remote(payload))
        trips.append(time.perf_counter() - start)
    step, trip = float(np.median(inside)), float(np.median(trips))
    return {"env_step_s": step, "round_trip_s": trip, "round_trip_share": trip / step}


def project(env_step_s: float, round_trip_s: float, workers=(8, 32, 128)) -> dict:
    """Env steps per second for N workers, assuming one core per worker (each step costs an env step plus a
    round trip, in parallel) and a learner that sends and receives every call in turn (round_trip_s / 2 of
    its own time per worker per step: serialising the action, reading the observation). So
    N / (env_step_s + round_trip_s + N round_trip_s / 2): linear while N round_trip_s / 2 << env_step_s."""
    return {str(n): n / (env_step_s + round_trip_s + n * round_trip_s / 2) for n in workers}


def scaling_markdown(doc: dict) -> str:
    lines = [f"# {doc['env_id']}: env steps per second, SubprocVecEnv vs Ray actors (local Ray, this machine)", "",
             "| envs | SubprocVecEnv | Ray | Ray / Subproc |", "|---|---|---|---|"]
    lines += [f"| {n} | {doc['subproc'][n]:.2f} | {doc['ray'][n]:.2f} | {doc['ratio'][n]:.2f} |" for n in doc["ray"]]
    lines += ["", f"Actor round trip {1e3 * doc['round_trip_s']:.2f} ms against an env step of "
              f"{1e3 * doc['env_step_s']:.0f} ms inside the worker: {100 * doc['round_trip_share']:.2f} % (target < 5 %).",
              "", "Projection (`agents.cluster.project`: one core per worker, the learner serialises every call in "
              "turn, half a round trip of its own time per worker and step):", "",
              "| workers | env steps/s | per worker |", "|---|---|---|"]
    lines += [f"| {n} | {v:.1f} | {v / int(n):.2f} |" for n, v in doc["projection"].items()]
    return "\n".join(lines) + "\n"
