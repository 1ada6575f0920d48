"""The tuners that ship with the package (`agents/tuners/<env-id>/`): how one gets there and how one is used.

A shipped tuner is a folder (at most 5 MB):
- `policy.npz`: the deterministic action as a NumPy forward pass (agents.export), what runs without torch;
- `model.zip`, `vecnormalize.pkl`: SB3's model and observation statistics (to inspect it or train on);
- `meta.json`: the checkpoint's meta (env id, layout, action box, gait clamp) plus what the env clamped and
  drew while it trained (`shield`, `plant_ranges`) and how it was made (`made`: command, wall, simulated time);
- `learning_curve.csv` / `.png`, `sweep.md` / `.json` (the sweep that chose it), `evaluation.md` / `.json` /
  `suite.png` (the held-out suite), and `README.md` (all of it in one page).

`ship(...)` assembles one from a sweep's best trial and an evaluation folder. `load(env_id, env)` returns its
NumPy policy, refused if the env is not the one it was trained for. `compare_on_push` plays the demo's push
with the spec's gains and with the tuner (`quadmanip demo` shows it).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from agents.common import check_for_env, read_meta
from agents.export import NumpyPolicy
from quadmanip_gym.errors import UserError
from quadmanip_gym.robots import DEFAULT_ROBOT
from quadmanip_gym.sim.plant_params import load_plant_ranges

SHIPPED = Path(__file__).parent / "tuners"
MAX_BYTES = 5 * 2**20
CHECKPOINT_FILES = ("policy.npz", "model.zip", "vecnormalize.pkl", "learning_curve.csv")
REPORT_FILES = ("sweep.md", "sweep.json", "evaluation.md", "evaluation.json", "suite.png")
SHIELD = ("sampling.clamp_to_renderable raises the commanded EE stiffness and mass to what the push may ask of the "
          "arm (info['clamped'] names them); sampling.clamp_gait keeps the trot's gait in its feasible box")


def folder_of(env_id: str) -> Path | None:
    """The shipped tuner's folder for `env_id`, or None if none ships."""
    folder = SHIPPED / env_id
    return folder if (folder / "meta.json").is_file() and (folder / "policy.npz").is_file() else None


def load(folder: str | Path, env) -> NumpyPolicy:
    """The NumPy policy in `folder`, refused (UserError) if it was not trained for `env`."""
    folder = Path(folder)
    check_for_env(read_meta(folder), env)
    if not (folder / "policy.npz").is_file():
        raise UserError(f"{folder} has no policy.npz (agents.export writes it with every checkpoint)")
    return NumpyPolicy(folder / "policy.npz")


def ship(sweep_dir: str | Path, evaluation_dir: str | Path, command: str, dest: str | Path | None = None) -> Path:
    """Copy the sweep's best trial and the evaluation of it into `dest` (default: SHIPPED / its env id) and write
    its README; returns the folder. Refuses a folder over MAX_BYTES."""
    sweep_dir, evaluation_dir = Path(sweep_dir), Path(evaluation_dir)
    missing = [str(path) for path in [sweep_dir / n for n in REPORT_FILES[:2]] + [evaluation_dir / n for n in REPORT_FILES[2:]]
               if not path.is_file()]
    if missing:
        raise UserError(f"cannot ship: missing {', '.join(missing)} (a `quadmanip sweep` folder and a "
                        f"`quadmanip evaluate --model SWEEP/best` folder are needed)")
    doc = json.loads((sweep_dir / "sweep.json").read_text())
    best = sweep_dir / "best"
    if doc.get("best") is None or not (best / "meta.json").is_file():
        raise UserError(f"{sweep_dir} has no finished best trial to ship")
    meta = read_meta(best)
    dest = Path(dest) if dest is not None else SHIPPED / meta["env_id"]
    shutil.rmtree(dest, ignore_errors=True)
    dest.mkdir(parents=True)
    for name in CHECKPOINT_FILES:
        shutil.copy2(best / name, dest / name)
    for name, source in [(n, sweep_dir) for n in REPORT_FILES[:2]] + [(n, evaluation_dir) for n in REPORT_FILES[2:]]:
        shutil.copy2(source / name, dest / name)
    wall = sum(_trial_wall(path) for path in (sweep_dir / "tune").glob("*/result.json"))
    ranges = load_plant_ranges(meta.get("robot", DEFAULT_ROBOT))
    meta |= {"shield": SHIELD, "plant_ranges": {k: list(v) for k, v in ranges.items()},
             "made": {"command": command, "sweep_trials": len(doc["trials"]), "sweep_wall_s": wall,
                      "simulated_s": meta["simulated_seconds"], "best_trial": doc["best"]["config"]}}
    (dest / "meta.json").write_text(json.dumps(meta, indent=2))
    learning_curve_figure(dest / "learning_curve.csv", dest / "learning_curve.png")
    (dest / "README.md").write_text(readme(meta, json.loads((dest / "evaluation.json").read_text())))
    size = sum(p.stat().st_size for p in dest.iterdir())
    if size > MAX_BYTES:
        raise UserError(f"{dest} is {size / 2**20:.1f} MB, over the {MAX_BYTES / 2**20:.0f} MB a shipped tuner may be")
    return dest


def _trial_wall(result_json: Path) -> float:
    """[s] a Ray Tune trial's wall time: the last `time_total_s` its result.json reports."""
    lines = [line for line in result_json.read_text().splitlines() if line.strip()]
    return float(json.loads(lines[-1]).get("time_total_s", 0.0)) if lines else 0.0


def learning_curve_figure(csv: Path, path: Path) -> Path:
    """Episode cost and rendering error against simulated time, with a running mean over 20 episodes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = np.genfromtxt(csv, delimiter=",", names=True)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    for ax, key, label in ((axes[0], "episode_reward", "episode cost (minus reward)"),
                           (axes[1], "render_error", "rendering error (dimensionless)")):
        y = -rows[key] if key == "episode_reward" else rows[key]
        window = min(20, len(y))
        ax.plot(rows["simulated_s"], y, ".", alpha=0.3, label="episode")
        if window:
            ax.plot(rows["simulated_s"][window - 1:], np.convolve(y, np.ones(window) / window, "valid"),
                    label=f"running mean ({window})")
        ax.set(xlabel="simulated time [s]", ylabel=label)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def readme(meta: dict, evaluation: dict) -> str:
    from agents.suite_report import markdown

    made = meta["made"]
    return "\n".join([
        f"# Shipped tuner: {meta['env_id']} ({meta['algo'].upper()})", "",
        f"Made by: `{made['command']}`, {made['sweep_trials']} trials in {made['sweep_wall_s'] / 3600:.1f} h of "
        f"trial wall time on a 2-core host; the chosen trial ({made['best_trial']}) trained for "
        f"{meta['num_timesteps']} env steps, {made['simulated_s']:.0f} simulated seconds.", "",
        f"Layout {meta['layout']}; action box {meta['action_ranges']}; gait clamp {meta['gait_clamp'] or 'none'}.",
        f"Shield: {meta['shield']}.", f"Plant drawn per episode from: {meta['plant_ranges']}.", "",
        _origin_line(meta.get("action_origin")), "",
        "Files: `policy.npz` (NumPy, no torch), `model.zip` + `vecnormalize.pkl` (SB3), `learning_curve.png`, "
        "`sweep.md`, `evaluation.md`, `suite.png`.", "",
        "![learning curve](learning_curve.png)", "", "## Held-out suite", "",
        markdown(evaluation).split("\n", 1)[1]])


def _origin_line(origin: dict | None) -> str:
    """What a residual tuner's zero action plays (agents.origin), for its README."""
    if origin is None:
        return "Not residual: the policy's action is the env's (zero = the spec's gains)."
    if "families" in origin:
        return ("Residual about a lookup table (agents.origin): its zero action plays, per EE-mass family of the "
                "observed spec (a `family:steady` entry from the segment after the sensed force reads a steady push, "
                f"agents.tables), {json.dumps(origin['families'])}.")
    return f"Residual about one vector (agents.origin): its zero action plays {json.dumps(origin)}."


def compare_on_push(env_id: str, folder: str | Path, seed: int = 0, options: dict | None = None,
                    env_kwargs: dict | None = None) -> dict:
    """One episode of `env_id` on the realistic plant, `options` pinned (reset options), played with the spec's
    gains (with GP4 in trot, the suite's reference: named "gp4", else "spec") and with the tuner in `folder`: per
    policy its episode summary and per segment (time, rendering error base and EE, the commanded gains)."""
    from quadmanip_gym.envs.baselines import FixedGainPolicy, run_episode
    from quadmanip_gym.envs.factory import make_env

    env = make_env(env_id, **((env_kwargs or {}) | {"plant": "realistic"}))
    try:
        out = {}
        reference = "gp4" if env.unwrapped.trot else "spec"
        for name, policy in ((reference, FixedGainPolicy(env.unwrapped, "gp4")), ("tuner", load(folder, env))):
            segments = []
            result = run_episode(env, policy, seed, options, on_step=lambda info: segments.append(
                {"t": env.loop.time, "render_base": info["render_error_base"], "render_ee": info["render_error_ee"],
                 "parameters": info["parameters"]}))
            out[name] = {"summary": result, "segments": segments}
        return out
    finally:
        env.close()


def demo_comparison(out: Path, robot: str = DEFAULT_ROBOT) -> list[Path]:
    """For each env with a shipped tuner of `robot`: `compare_on_push` on the demo's push (50 N along x at t = 1 s,
    the paper's nominal spec, the realistic plant), its table printed and written with a plot to `out`."""
    from quadmanip_gym import ENV_IDS
    from quadmanip_gym.envs.env import PAPER_SPEC
    from quadmanip_gym.experiments.demo import PUSH

    written = []
    options = {"spec": dict(PAPER_SPEC), "force": PUSH.model_dump()}
    for env_id in ENV_IDS:
        folder = folder_of(env_id)
        if folder is None:
            continue
        trained_on = read_meta(folder).get("robot", DEFAULT_ROBOT)
        if trained_on != robot:
            print(f"the tuner shipped for {env_id} is {trained_on}'s, not {robot}'s")
            continue
        doc = compare_on_push(env_id, folder, options=options | ({"command": [0.0, 0.0]} if "Trot" in env_id else {}))
        text = comparison_table(env_id, doc)
        print(text)
        out.mkdir(parents=True, exist_ok=True)
        stem = out / f"tuner-{env_id}"
        stem.with_suffix(".md").write_text(text + "\n")
        written += [stem.with_suffix(".md"), comparison_figure(env_id, doc, stem.with_suffix(".png"))]
    if not written:
        print(f"no tuner ships for {robot} (agents/tuners/): nothing to compare with the spec's gains")
    else:
        print("wrote " + ", ".join(str(p) for p in written))
    return written


def comparison_table(env_id: str, doc: dict) -> str:
    """The spec's gains and the tuner, side by side: cost, rendering error (whole episode, base, EE), energy."""
    lines = [f"{env_id}, realistic plant, the demo's push (50 N along x at t = 1 s), the paper's nominal spec:",
             f"{'policy':8s} {'cost':>7s} {'render err':>10s} {'base':>8s} {'EE':>8s} {'energy [J]':>10s} "
             f"{'falls':>5s} {'QP fail':>7s}"]
    for name, row in doc.items():
        s, seg = row["summary"], row["segments"]
        base, ee = (float(np.mean([x[k] for x in seg])) for k in ("render_base", "render_ee"))
        lines.append(f"{name:8s} {-s['reward']:7.2f} {s['render_err']:10.4f} {base:8.4f} {ee:8.4f} "
                     f"{s['energy_J']:10.1f} {int(s['fell']):5d} {s['qp_failures']:7d}")
    return "\n".join(lines)


def comparison_figure(env_id: str, doc: dict, path: Path) -> Path:
    """Per segment: the rendering error of base and EE with either policy, and the tuner's commanded gains
    relative to the spec."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from quadmanip_gym.envs.env import PAPER_SPEC

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for name, row in doc.items():
        t = [x["t"] for x in row["segments"]]
        for part, style in (("base", "--"), ("ee", "-")):
            axes[0].step(t, [x[f"render_{part}"] for x in row["segments"]], style, where="post",
                         label=f"{name}: {part.upper() if part == 'ee' else part}")
    axes[0].set(xlabel="time [s] (segment ends)", ylabel="rendering error (dimensionless)", title=env_id)
    axes[0].legend()
    segments = doc["tuner"]["segments"]
    for key in ("base_mass", "base_stiffness", "ee_mass", "ee_stiffness"):
        axes[1].step([x["t"] for x in segments], [x["parameters"][key] / PAPER_SPEC[key] for x in segments],
                     where="post", label=key)
    axes[1].set(xlabel="time [s] (segment ends)", ylabel="commanded / spec", title="the tuner's gains")
    axes[1].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
