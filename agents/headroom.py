"""`evaluate --headroom`: fixed vectors that span the action box, and the best of them per episode in hindsight.

The grid: the spec's gains; each gain scale moved alone and each pair of gains moved together (trot: at GP4's
gait); in trot, gaits over the box at the spec's gains; and `sobol` quasi-random joint vectors over the whole
box. The best of them per episode, in hindsight ("oracle"), bounds what a tuner that picks one vector per
episode could gain even if it knew the episode (spec, push, command) in advance. The switching oracle
("oracle:switch") bounds what one that also changes its vector when it sees the push could gain, over the pairs of
each episode's best vectors (SWITCH_*).
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.stats import qmc

from agents.optuna_baseline import fixed_policy
from agents.suite_report import CHOICE, GRID, SWITCH, SWITCH_FIRST, SWITCH_THEN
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


class SwitchPolicy:
    """One vector until the push's onset, another from the first step at or after it: what a tuner that reacts to
    the push on the step it first sees it could play. `spec`: {"first": ..., "then": ...}, action values by name."""

    def __init__(self, env: QuadManipEnv, spec: dict[str, dict[str, float]]):
        self.env, self.first, self.then = env, fixed_policy(env, spec["first"]), fixed_policy(env, spec["then"])

    def __call__(self, observation) -> np.ndarray:
        pushed = self.env.loop.time >= self.env.force_profile.onset - 1e-9
        return (self.then if pushed else self.first)(observation)


def switch_jobs(by: dict[str, dict[str, list[dict]]], specs: dict, chosen: dict, seeds: list[int]) -> list[tuple]:
    """The switching oracle's episodes (evaluate's job tuples): per context and episode, every pair of its
    SWITCH_FIRST best grid vectors before the push and its SWITCH_THEN best from it on (the pair's two differ; a
    vector kept throughout is the grid's own row). by: context -> policy -> episode rows; specs: name -> vector."""
    jobs = []
    for c, rows in by.items():
        grid = [name for name in rows if name.startswith(GRID)]
        for i, seed in enumerate(seeds):
            ranked = sorted(grid, key=lambda name: -rows[name][i]["reward"])
            jobs += [(c, chosen[c], f"{SWITCH}{a}>{b}", {"first": specs[a], "then": specs[b]}, seed)
                     for a in ranked[:SWITCH_FIRST] for b in ranked[:SWITCH_THEN] if a != b]
    return jobs


def switch_oracle(by: dict[str, dict[str, list[dict]]], jobs: list[tuple], results: list[dict],
                  seeds: list[int]) -> dict[str, list[dict]]:
    """Per context, per episode the best of its oracle row and its switched pairs' rows."""
    best = {c: list(rows["oracle"]) for c, rows in by.items()}
    for (c, _, _, _, seed), row in zip(jobs, results):
        i = seeds.index(seed)
        if row["reward"] > best[c][i]["reward"]:
            best[c][i] = row
    return best


PUSH_KINDS = ("step", "impulse", "ramp", "chirp")
SPEC_KEYS = ("base_mass", "base_stiffness", "base_damping_ratio", "ee_mass", "ee_stiffness", "ee_damping_ratio")


def episode_features(info: dict, push: bool) -> np.ndarray:
    """What a tuner observes of an episode, from its reset `info`: the spec (log of its six values), and with `push`
    the push as its onset reveals it (kind, magnitude, unit direction, onset time)."""
    spec = np.log([info["spec"][k] for k in SPEC_KEYS])
    if not push:
        return spec
    f = info["force_profile"]
    kind = np.array([f["kind"] == k for k in PUSH_KINDS], dtype=float)
    if f["kind"] == "chirp":
        size, direction = f["amplitude"], np.eye(3)["xyz".index(f["axis"])]
    else:
        size, direction = f["magnitude"], np.asarray(f["direction"], dtype=float)
    return np.r_[spec, kind, size, direction / max(np.linalg.norm(direction), 1e-12), f["onset"]]


def observable_choice(costs: np.ndarray, features: np.ndarray | None = None, k: int = 5,
                      groups: np.ndarray | None = None) -> np.ndarray:
    """Per episode, out of sample (leave one group out), the index of the grid vector a rule picks without seeing
    that episode's outcome: the vector of least mean cost over the `k` episodes of other groups nearest in
    `features` (standardised); with no features, over all of them (the best single vector, chosen out of sample).
    The share of the oracle's headroom such a rule takes says how much of it a tuner observing those features
    could learn. costs: (episodes, vectors); groups: per episode, a label it shares with the episodes it must not
    learn from (the suite's contexts play the same seeds, so one seed's spec and plant recur in every context;
    default: each episode its own group)."""
    n = costs.shape[0]
    groups = np.arange(n) if groups is None else np.asarray(groups)
    distinct = np.unique(groups).size
    if distinct < 2:
        raise ValueError(f"a leave-one-out choice needs at least 2 episodes (groups), got {distinct}")
    if features is not None:
        spread = features.std(axis=0)
        scaled = (features - features.mean(axis=0)) / np.where(spread > 0, spread, 1.0)
    out = np.empty(n, dtype=int)
    for i in range(n):
        others = np.flatnonzero(groups != groups[i])
        if features is not None:
            near = np.argsort(np.linalg.norm(scaled[others] - scaled[i], axis=1), kind="stable")[:k]
            others = others[near]
        out[i] = np.argmin(costs[others].mean(axis=0))
    return out


def observable_rows(by: dict[str, dict[str, list[dict]]], infos: dict[str, list[dict]], k: int = 5
                    ) -> dict[str, dict[str, list[dict]]]:
    """What a tuner that observes more and more of an episode could take of the grid's headroom, measured out of
    sample over all contexts' episodes pooled (leave one seed out: one seed's episodes in every context share its
    spec and plant, `observable_choice`): per context, the rows of the
    grid vectors that these rules pick:
    - `single`: one vector for every episode (the best single vector, out of sample);
    - `context`: the context's own best vector (chosen on its other episodes);
    - `spec`: the best vector of the k episodes nearest in spec, which a tuner sees from the first step;
    - `spec+push`: nearest in spec and push (kind, size, direction, onset), which it sees only from the onset on,
      so this bounds from above what switching at the onset could take.
    by: context -> policy -> episode rows (the grid's policies named GRID...); infos: context -> reset infos."""
    contexts = list(by)
    grid = [name for name in by[contexts[0]] if name.startswith(GRID)]
    pairs = [(c, i) for c in contexts for i in range(len(infos[c]))]
    seeds = np.array([i for _, i in pairs])  # episode i of every context is played on the same seed
    if np.unique(seeds).size < 2:  # one seed: nothing to choose out of sample from
        return {c: {} for c in contexts}
    costs = np.array([[-by[c][name][i]["reward"] for name in grid] for c, i in pairs])
    context = np.array([[c == d for d in contexts] for c, _ in pairs], dtype=float)
    per_context = max(1, min(len(infos[c]) for c in contexts) - 1)
    rules = {"single": (None, k), "context": (context, per_context),
             "spec": (np.array([episode_features(infos[c][i], push=False) for c, i in pairs]), k),
             "spec+push": (np.array([episode_features(infos[c][i], push=True) for c, i in pairs]), k)}
    out = {c: {} for c in contexts}
    for rule, (features, neighbours) in rules.items():
        for (c, i), j in zip(pairs, observable_choice(costs, features, neighbours, seeds)):
            out[c].setdefault(f"{CHOICE}{rule}", []).append(by[c][grid[j]][i])
    return out
