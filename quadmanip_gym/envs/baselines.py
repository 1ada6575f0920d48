"""Fixed policies to compare a tuner with (the paper's gaits at the spec's gains, a fixed vector, random), and
one episode of any policy.

Each is called on an observation and returns an action; `predict` is SB3's form of the same.
"""

from __future__ import annotations

import numpy as np

from controllers.gait import PAPER_GAITS
from quadmanip_gym.envs.layout import GAIN_ACTIONS, action_names, to_action


class _Policy:
    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self(observation), None


class FixedActionPolicy(_Policy):
    """One action vector, whatever the observation (e.g. Optuna's best)."""

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)

    def __call__(self, observation) -> np.ndarray:
        return self.action.copy()


class FixedGainPolicy(FixedActionPolicy):
    """The spec's gains (every gain scale 1, the zero entries) and, in trot, one of the paper's gaits."""

    def __init__(self, env, gait: str = "gp2"):
        if gait not in PAPER_GAITS:
            raise ValueError(f"gait {gait!r} is not one of {sorted(PAPER_GAITS)}")
        names = action_names(env.trot)
        gait_values = dict(zip(("duty_factor", "step_frequency"), PAPER_GAITS[gait]))
        super().__init__([0.0 if n in GAIN_ACTIONS else to_action(env.cfg.actions, n, gait_values[n]) for n in names])
        self.gait = gait


class RandomPolicy(_Policy):
    """Uniform actions; seeded per episode, so an episode's draws do not depend on which process runs it."""

    def __init__(self, env, seed: int = 0):
        self.space = env.action_space
        self.space.seed(seed)

    def __call__(self, observation):
        return self.space.sample()


def run_episode(env, policy, seed: int, options: dict | None = None, on_step=None) -> dict:
    """One episode: its total reward, time-weighted mean errors (against the spec, against the commanded
    template), energy, commanded deviation from the spec, the share of time a shield clamped a commanded gain, falls,
    QP failures and simulated seconds.
    `on_step(info)`, if given, sees every step's info."""
    obs, _ = env.reset(seed=seed, options=options)
    total, steps, simulated, energy, failures, speed_hits, fell, reason = 0.0, 0, 0.0, 0.0, 0, 0, False, ""
    sums = {"render_err": 0.0, "track_err": 0.0, "spec_dev": 0.0, "clamped_share": 0.0}
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        if on_step is not None:
            on_step(info)
        total += reward
        steps += 1
        seconds = info["segment_seconds"]
        simulated += seconds
        sums["render_err"] += info["render_error"] * seconds
        sums["track_err"] += info["track_error"] * seconds
        sums["spec_dev"] += info["spec_deviation"] * seconds
        sums["clamped_share"] += bool(info["clamped"]) * seconds  # the shield bound some commanded gain
        energy += info["energy_J"]
        failures += info["qp_failures"]
        speed_hits += info["velocity_limit_hits"]
        fell |= bool(info["fell"])
        reason = reason or info["termination_reason"]
        if terminated or truncated:
            break
    return {"reward": total, "steps": steps, "simulated_s": simulated, "energy_J": energy, "fell": fell,
            "qp_failures": failures, "velocity_limit_hits": speed_hits, "termination_reason": reason,
            **{k: v / max(simulated, 1e-9) for k, v in sums.items()}}
