"""`quadmanip bench`'s env figure: what `env.step` costs over the bare closed loop (Rerun off and saving), and
the controller's hot paths the bench compares. Env steps per second through SB3's vector envs are agents'
business (agents.throughput)."""

from __future__ import annotations

import time

import numpy as np

PATHS = ("numba", "numpy")  # the controller's hot paths (configs/controller.yaml `hot_path`)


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
