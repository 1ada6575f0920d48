"""`evaluate --headroom`: fixed vectors that span the action box, and the best of them per episode in hindsight.

The grid: the spec's gains; each gain scale moved alone and each pair of gains moved together (trot: at GP4's
gait); in trot, gaits over the box at the spec's gains; and `sobol` quasi-random joint vectors over the whole
box. The best of them per episode, in hindsight ("oracle"), bounds what a tuner that picks one vector per
episode could gain even if it knew the episode (spec, push, command) in advance.
"""

from __future__ import annotations

import itertools

from scipy.stats import qmc

from agents.suite_report import GRID
from controllers.gait import PAPER_GAITS
from quadmanip_gym.envs.env import QuadManipEnv
from quadmanip_gym.envs.layout import GAIN_ACTIONS, action_names, to_action
from quadmanip_gym.envs.sampling import clamp_gait

HEADROOM_GAITS = tuple((df, fs) for df in (0.6, 0.65, 0.7) for fs in (1.6, 1.8, 2.0, 2.3, 2.6))
HEADROOM_SCALES = (0.67, 0.8, 1.25, 1.5)  # a gain alone
HEADROOM_PAIR_SCALES = (0.75, 1.33)  # two gains together, every sign combination
HEADROOM_SOBOL = 128


def headroom_grid(env: QuadManipEnv, sobol: int = HEADROOM_SOBOL) -> dict[str, dict[str, float]]:
    """The headroom grid's policies: name -> action value per entry name (see HEADROOM_*)."""
    names, ranges = action_names(env.trot), env.cfg.actions
    gp4 = dict(zip(("duty_factor", "step_frequency"), PAPER_GAITS["gp4"])) if env.trot else {}

    def action(**physical) -> dict[str, float]:
        return {n: to_action(ranges, n, physical.get(n, 1.0)) for n in names}

    grid = {f"{GRID}spec": action(**gp4)}
    grid |= {f"{GRID}{g}={s:g}": action(**gp4, **{g: s}) for g in GAIN_ACTIONS for s in HEADROOM_SCALES}
    grid |= {f"{GRID}{g}={s:g},{h}={r:g}": action(**gp4, **{g: s, h: r})
             for g, h in itertools.combinations(GAIN_ACTIONS, 2) for s in HEADROOM_PAIR_SCALES
             for r in HEADROOM_PAIR_SCALES}
    if env.trot:
        for df, fs in HEADROOM_GAITS:  # as the env's clamp runs them (named by what runs; duplicates once)
            gait, _ = clamp_gait(env.cfg, {"duty_factor": df, "step_frequency": fs})
            df, fs = round(gait["duty_factor"], 3), round(gait["step_frequency"], 3)
            grid[f"{GRID}df{df:g}-fs{fs:g}"] = action(duty_factor=df, step_frequency=fs)
    if sobol:
        points = qmc.Sobol(d=len(names), scramble=True, seed=0).random(sobol)
        grid |= {f"{GRID}sobol{i}": {n: float(2 * p - 1) for n, p in zip(names, point)}
                 for i, point in enumerate(points)}
    return grid


def oracle(results: dict[str, list[dict]]) -> list[dict]:
    """Per episode, the grid policy's result with the highest reward (episodes in the same order for all)."""
    grid = [r for name, r in results.items() if name.startswith(GRID)]
    return [max(episode, key=lambda r: r["reward"]) for episode in zip(*grid)]
