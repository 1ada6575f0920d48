"""`quadmanip bench`'s env figures: env steps per second through SB3's `SubprocVecEnv` per env id, hot path
and number of envs (as a tuner sees it), and what `env.step` costs over the bare closed loop."""

from __future__ import annotations

import time

import numpy as np

PATHS = ("compiled", "reference")  # the controller's hot paths (configs/controller.yaml `hot_path`)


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


def env_throughput(duration: float = 5.0, tmp_dir: str | None = None) -> dict:
    """Env steps per second and real-time factor through `env.step` (Stance, zero actions), Rerun off and saving.

    The bare closed loop is timed interleaved with the env, step by step on the same loop and state
    (one env step, then as many bare ticks), so that machine noise hits both alike. The env's overhead
    is the median over those pairs of the env's wall time over the bare loop's (one slow moment of the
    machine then moves one pair, not the figure). Rerun's is from the totals: the logger sends its
    columns every few steps, and a median would leave those steps out.
    """
    import tempfile

    import gymnasium as gym

    import quadmanip_gym  # noqa: F401  (registers the ids)

    out, ratios, totals = {}, {}, {}
    with tempfile.TemporaryDirectory(dir=tmp_dir) as tmp:
        for name, rerun in (("rerun_off", None), ("rerun_save", f"save:{tmp}/bench.rrd")):
            env = gym.make("QuadManip-Stance-v0", rerun=rerun, episode_duration=2 * duration + 1.0)
            env.reset(seed=0)
            action = np.zeros(env.action_space.shape)
            env.step(action)  # the first step runs Gymnasium's one-off passive checks
            loop, force = env.unwrapped.loop, env.unwrapped.force_profile
            env_walls, bare_walls = [], []
            simulated = 0.0
            while simulated < duration - 1e-9:
                start = time.perf_counter()
                _, _, terminated, truncated, info = env.step(action)
                env_walls.append(time.perf_counter() - start)
                simulated += info["segment_seconds"]
                ticks = round(info["segment_seconds"] / loop.params.control_period)
                start = time.perf_counter()
                loop.run(ticks, force)
                bare_walls.append(time.perf_counter() - start)
                if terminated or truncated:
                    break
            env.close()
            ratios[name] = float(np.median(np.array(env_walls) / np.array(bare_walls)))
            totals[name] = sum(env_walls) / sum(bare_walls)
            out[name] = {"env_steps_per_s": len(env_walls) / sum(env_walls), "rtf": simulated / sum(env_walls),
                         "bare_loop_rtf": simulated / sum(bare_walls), "pairs": len(env_walls)}
    out["bare_loop_rtf"] = out["rerun_off"]["bare_loop_rtf"]
    out["env_overhead"] = ratios["rerun_off"] - 1.0  # median over pairs
    out["rerun_save_overhead"] = totals["rerun_save"] / totals["rerun_off"] - 1.0  # whole runs: sends included
    return out
