"""A paired baseline for training: each training episode is played twice on the same seed, once by the policy and
once by a fixed baseline (the residual's origin, or the env's zero action), and the policy learns from the
difference of their rewards, segment by segment.

Why: a Trot episode's cost varies by ~30 % of its mean from one episode to the next (the spec, the push, the plant
drawn), while what a tuner can gain on a context is a few per cent. On the same seed two vectors' costs differ with a
std of ~2.5 where one vector's own std is ~8.4 (the suite's rows: Optuna's vector against GP4 or a grid vector over
100 episodes), so the paired reward carries the same signal with ~11x less variance. The baseline's episode does not
depend on the policy's actions, so subtracting it leaves the optimal policy unchanged (common random numbers, a
control variate). The price is a second simulation per step, which the simulated seconds count.

What the policy sees is unchanged (its own env's observations); the env's `info["reward"]` keeps the true reward,
and the Monitor inside the wrapper records true episode rewards for the learning curve. Episodes are seeded from the
env's own RNG (saved and restored with checkpoints), so training stays deterministic and resumable.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from agents.origin import Origin

SEED_RANGE = 2**31


class Baseline:
    """The baseline's env action at an observation: the origin's (one vector, or a table's by family), or zeros."""

    def __init__(self, origin: Origin | None, n_actions: int):
        self.origin, self.n_actions = origin, n_actions

    def action(self, observation: np.ndarray) -> np.ndarray:
        if self.origin is None:
            return np.zeros(self.n_actions, dtype=np.float32)
        return np.asarray(self.origin.at(observation), dtype=np.float32)


class PairedReward(gym.Wrapper):
    """`env`'s reward minus a shadow env's, the shadow reset on the same seed and played by `baseline`."""

    def __init__(self, env: gym.Env, shadow: gym.Env, baseline: Baseline):
        super().__init__(env)
        self.shadow, self.baseline = shadow, baseline
        self._shadow_obs, self._shadow_done = None, True

    def reset(self, *, seed=None, options=None):
        if seed is None:  # the next episode's seed from the env's own stream (a checkpoint saves it)
            seed = int(self.env.unwrapped.np_random.integers(SEED_RANGE))
        observation, info = self.env.reset(seed=seed, options=options)
        self._shadow_obs, _ = self.shadow.reset(seed=seed, options=options)
        self._shadow_done = False
        return observation, info

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        baseline_reward, shadow_seconds = 0.0, 0.0
        if not self._shadow_done:  # a baseline that ended first adds nothing to the policy's later segments
            self._shadow_obs, baseline_reward, ended, cut, shadow_info = self.shadow.step(
                self.baseline.action(self._shadow_obs))
            self._shadow_done, shadow_seconds = ended or cut, shadow_info.get("segment_seconds", 0.0)
        info = {**info, "baseline_reward": float(baseline_reward),  # info["reward"] stays the env's true reward
                "segment_seconds": info.get("segment_seconds", 0.0) + shadow_seconds}
        return observation, float(reward) - float(baseline_reward), terminated, truncated, info

    def close(self):
        self.shadow.close()
        super().close()
