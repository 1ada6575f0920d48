"""The evaluation suite's report: the markdown tables, the targets' verdict, the headroom line and the bar plot
(agents.evaluate writes them)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

GRID = "grid:"  # name prefix of the headroom grid's policies (agents.evaluate.headroom_grid)
CHOICE = "choice:"  # name prefix of the out-of-sample choice rules' rows (agents.headroom.observable_rows)
SWITCH = "switch:"  # name prefix of the switching oracle's pairs (agents.headroom.switch_jobs)
SWITCH_FIRST, SWITCH_THEN = 4, 8  # its pairs: one of an episode's 4 best vectors until the push, then one of its 8 best


def _row(name: str, s: dict) -> str:
    shield = "n/a" if "clamped_share" not in s else f"{100 * s['clamped_share']:.0f}"
    return (f"| {name} | {-s['reward_mean']:.2f} +- {s['reward_std']:.2f} | {s['render_err_mean']:.4f} | "
            f"{s['track_err_mean']:.4f} | {s['energy_mean']:.0f} | {s['spec_dev_mean']:.3f} | {shield} | {s['falls']} | "
            f"{s['qp_failures']} | {s['velocity_limit_hits']} |")


HEADER = ["| policy | cost (mean +- std) | render err | track err | energy [J] | spec dev | shield binds [% of time] | "
          "falls | QP failures | ticks over a speed limit |", "|---|---|---|---|---|---|---|---|---|---|"]


def _shown(doc: dict) -> list[str]:
    """The policies of the tables and the plot: all but the headroom grid, of which only its best single vector."""
    o = doc["overall"]
    grid = [n for n in o if n.startswith(GRID)]
    best = [max(grid, key=lambda n: o[n]["reward_mean"])] if grid else []
    return [n for n in o if not n.startswith(GRID)] + best


def markdown(doc: dict) -> str:
    """Tables per context and overall; cost = minus the reward; errors are dimensionless (reward's scale)."""
    lines = [f"# {doc['env']}: {doc['episodes']} held-out episodes per context", "",
             "cost = minus the episode reward; render err = time-mean dimensionless error against the spec's "
             "template, track err = against the commanded one (quadmanip_gym.envs.reward); std = episode-to-episode.", ""]
    for c, ctx in doc["contexts"].items():
        lines += [f"## {c}", "", f"overrides: `{json.dumps(ctx['overrides'])}`", "", *HEADER]
        lines += [_row(n, ctx["policies"][n]) for n in _shown(doc)]
        lines.append("")
    lines += ["## overall (mean over contexts; std = across contexts)", "", *HEADER]
    lines += [_row(n, doc["overall"][n]) for n in _shown(doc)]
    lines += ["", *headroom_lines(doc), *verdict(doc)]
    return "\n".join(lines) + "\n"


def _best_fixed(o: dict) -> str:
    return min((n for n in o if n.startswith("gp") or n == "spec"), key=lambda n: -o[n]["reward_mean"])


def headroom_table(doc: dict) -> list[str]:
    """Per context: the reference (GP4 in trot, the spec's gains in stance), the grid's best single vector and the
    per-episode best (oracle), each with its cost, rendering error and energy."""
    reference = "gp4" if "gp4" in doc["overall"] else "spec"
    lines = ["| context | reference cost / render / energy [J] | best vector | its cost / render / energy | "
             "oracle cost / render / energy | oracle vs reference |", "|---|---|---|---|---|---|"]
    for c, ctx in doc["contexts"].items():
        p = ctx["policies"]
        grid = [n for n in p if n.startswith(GRID)]
        best = max(grid, key=lambda n: p[n]["reward_mean"])
        cells = [f"{-p[n]['reward_mean']:.2f} / {p[n]['render_err_mean']:.4f} / {p[n]['energy_mean']:.0f}"
                 for n in (reference, best, "oracle")]
        change = 100 * (p["oracle"]["reward_mean"] / p[reference]["reward_mean"] - 1)  # costs' ratio - 1
        lines.append(f"| {c} | {cells[0]} | {best.removeprefix(GRID)} | {cells[1]} | {cells[2]} | {change:+.1f} % |")
    return lines


def headroom_lines(doc: dict) -> list[str]:
    """What the headroom grid says a tuner could gain over the best fixed gait at most (one vector per episode)."""
    o = doc["overall"]
    if "oracle" not in o:
        return []
    best, cost = _best_fixed(o), {n: -o[n]["reward_mean"] for n in o}
    grid_best = _shown(doc)[-1]
    lines = [f"Headroom: the grid's best vector per episode, in hindsight (oracle), costs {cost['oracle']:.2f}: "
             f"{100 * (1 - cost['oracle'] / cost[best]):+.1f} % below the best fixed gait ({best}, {cost[best]:.2f}); "
             f"the grid's best single vector ({grid_best.removeprefix(GRID)}) {cost[grid_best]:.2f}, "
             f"{100 * (1 - cost[grid_best] / cost[best]):+.1f} %.", ""]
    if "oracle:switch" in o:
        lines += [f"Switching oracle (per episode, the best of its oracle and of the pairs of its {SWITCH_FIRST} best "
                  f"grid vectors until the push and its {SWITCH_THEN} best from the first step at or after the onset; "
                  f"greedy over those pairs, not all the grid's): {cost['oracle:switch']:.2f}, "
                  f"{100 * (1 - cost['oracle:switch'] / cost[best]):+.1f} % below {best}.", ""]
    gain = cost[best] - cost["oracle"]
    rules = [f"{n.removeprefix(CHOICE)} {cost[n]:.2f} ({100 * (cost[best] - cost[n]) / gain:.0f} %)"
             for n in o if n.startswith(CHOICE) and gain > 0]
    if rules:
        lines += ["What a tuner that observes more of an episode could learn of it: a grid vector picked out of sample "
                  "(leave one seed out over all contexts' episodes; the share of the oracle's headroom in brackets) by "
                  "what the rule sees: " + "; ".join(rules) + " (agents.headroom.observable_rows).", ""]
    return [*lines, *headroom_table(doc), ""]


LIGHT_EE_CONTEXTS = ("light_ee",)  # step or ramp pushes on a spec EE mass <= 1.5 kg (issue 29's 12 % target)


def verdict(doc: dict) -> list[str]:
    """The tuner against issue 29's targets: the reference (GP4 in trot, the spec's gains in stance), the oracle's
    headroom (with --headroom), Optuna's one vector, the lookup table, the light-EE contexts, rendering and energy
    per context, and the safety counts."""
    o = doc["overall"]
    if "tuner" not in o:
        return []
    ref = "gp4" if "gp4" in o else "spec"
    cost = {n: -o[n]["reward_mean"] for n in o}
    t = cost["tuner"]
    lines = [f"Tuner cost {t:.2f} against {ref} {cost[ref]:.2f}: {100 * (1 - t / cost[ref]):+.1f} % below."]
    if "oracle" in o:
        gain = cost[ref] - cost["oracle"]
        share = (cost[ref] - t) / gain if gain > 0 else float("nan")
        lines.append(f"- oracle {cost['oracle']:.2f}: the tuner takes {100 * share:.0f} % of its headroom (target >= 60 %)")
    if "optuna" in o:
        lines.append(f"- Optuna's best single vector {cost['optuna']:.2f}: tuner {'below' if t < cost['optuna'] else 'NOT below'}"
                     " it (target: below)")
    if "lookup" in o:
        lines.append(f"- lookup table {cost['lookup']:.2f}: tuner at {t / cost['lookup']:.3f}x (target <= 1.02x)")
    n = doc["episodes"]
    for c, ctx in doc["contexts"].items():
        p = ctx["policies"]
        if c in LIGHT_EE_CONTEXTS:
            change = 100 * (1 - p["tuner"]["reward_mean"] / p[ref]["reward_mean"])
            lines.append(f"- {c}: tuner {change:+.1f} % below {ref} (target >= 12 %)")
        worse = p["tuner"]["render_err_mean"] - p[ref]["render_err_mean"]
        render_noise = math.hypot(p["tuner"]["render_err_std"], p[ref]["render_err_std"]) / math.sqrt(n)
        if worse > render_noise:
            lines.append(f"- {c}: tuner's render err {p['tuner']['render_err_mean']:.4f} > {ref}'s "
                         f"{p[ref]['render_err_mean']:.4f} by more than the noise ({render_noise:.4f})")
        energy = p["tuner"]["energy_mean"] / max(p[ref]["energy_mean"], 1e-9)
        if energy > 2.5:
            lines.append(f"- {c}: tuner's energy {energy:.2f}x {ref}'s (target <= 2.5x)")
    lines.append(f"- falls {o['tuner']['falls']}, ticks over a speed limit {o['tuner']['velocity_limit_hits']} "
                 f"({ref}: {o[ref]['velocity_limit_hits']}), QP failures {o['tuner']['qp_failures']} ({ref}: "
                 f"{o[ref]['qp_failures']}) (targets: 0, 0, <= {ref}'s)")
    return lines


def plot(doc: dict, path: Path) -> None:
    """Grouped bars per context: cost and rendering error of each policy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    contexts = list(doc["contexts"])
    policies = _shown(doc)
    width = 0.8 / len(policies)
    fig, axes = plt.subplots(2, 1, figsize=(max(7, 1.1 * len(contexts) + 3), 6), sharex=True)
    x = np.arange(len(contexts))
    colours = plt.get_cmap("tab10").colors  # one per policy (the default cycle gave the tuner's green to gp3 too)
    for k, name in enumerate(policies):
        rows = [doc["contexts"][c]["policies"][name] for c in contexts]
        for ax, key in zip(axes, ("reward_mean", "render_err_mean")):
            values = [-r[key] if key == "reward_mean" else r[key] for r in rows]
            ax.bar(x + (k - (len(policies) - 1) / 2) * width, values, width, label=name,
                   color=colours[k % len(colours)])
    axes[0].set_ylabel("cost (-reward)")
    axes[0].set_yscale("log")
    axes[1].set_ylabel("render err (vs spec)")
    axes[1].set_xticks(x, contexts, rotation=30, ha="right")
    axes[0].legend(ncol=min(len(policies), 4), fontsize=8)
    axes[0].set_title(f"{doc['env']}: {doc['episodes']} held-out episodes per context")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
