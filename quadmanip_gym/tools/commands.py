"""What each `quadmanip` subcommand does, given its parsed arguments (the parser is quadmanip_gym.tools.cli).
Heavy imports stay inside the commands, so `quadmanip --help` is quick."""

from __future__ import annotations

from pathlib import Path

from quadmanip_gym.errors import UserError


def _robot(args):
    from quadmanip_gym.robots import load_robot_config
    from quadmanip_gym.sim.robot import build_robot

    return build_robot(load_robot_config(args.robot))


def _controller_params(args):
    from controllers.params import ControllerParams
    from quadmanip_gym.config import load
    from quadmanip_gym.robots import load_robot_config

    params = load(ControllerParams, args.controller_config, **load_robot_config(args.robot).controller)
    if args.no_speed_limits:
        params = params.model_copy(update={"joint_speed_limits": False})
    if args.force_source:
        params = params.model_copy(update={"force_source": args.force_source})
    if args.speed_limit_horizon:
        params = params.model_copy(update={"speed_limit_horizon": args.speed_limit_horizon})
    return params


def _plant(args):
    """The `--plant` profile of the `--robot` (ideal when not given)."""
    from quadmanip_gym.sim.plant_params import load_plant

    return load_plant(args.plant or "ideal", args.robot)


def terrains(args) -> list:
    """The `--terrain` value's terrains (quadmanip_gym.terrain): one spec, or a comma-separated list of kinds."""
    from quadmanip_gym.terrain import Flat, parse_terrain

    text = getattr(args, "terrain", None)
    if text is None:
        return [Flat()]
    parts = [text] if text.strip().startswith("{") else [p for p in text.split(",") if p.strip()]
    try:
        return [parse_terrain(p.strip()) for p in parts]
    except ValueError as err:  # a ConfigError names the bad kind or value; bad JSON is a ValueError too
        raise UserError(f"--terrain {text!r}: {err}") from None


def _terrain(args):
    """The one terrain of a command that runs on one ground."""
    found = terrains(args)
    if len(found) > 1:
        raise UserError(f"--terrain {args.terrain!r}: {args.command} runs on one terrain (robustness takes a list)")
    return found[0]


def cmd_reproduce(args) -> int:
    """Run the paper's experiments and write CSVs, metrics.json, figures and summary.md."""
    from tqdm import tqdm

    from quadmanip_gym.config import load
    from quadmanip_gym.experiments.paper import PaperConfig, scaled, select_runs
    from quadmanip_gym.experiments.runs import run_experiments, write_outputs

    robot, params = _robot(args), _controller_params(args)
    config = scaled(load(PaperConfig, args.paper_config), robot.config.template)
    run_ids = select_runs(config, args.ids)
    # A trot also runs its no-force twin (for the gait-subtracted error): twice the ticks.
    total = sum(round(config.runs[i].duration / params.control_period) * (1 + (config.runs[i].gait is not None))
                for i in run_ids)
    with tqdm(total=total, unit="tick", desc=f"{len(run_ids)} runs", smoothing=0.05) as bar:
        results = run_experiments(robot, params, config, run_ids, progress=bar.update, plant=_plant(args),
                                  terrain=_terrain(args))
    out = Path(args.out)
    write_outputs(results, out)
    print((out / "summary.md").read_text())
    print(f"wrote {out}/runs/*.csv, metrics.json, summary.md and figures")
    return 0


def cmd_model_info(args) -> int:
    """Print DoF, masses, joint limits and named frames of the generated model."""
    import numpy as np

    from quadmanip_gym.sim.mjcf import EE_SITE, FORCE_SENSOR, TORQUE_SENSOR

    robot = _robot(args)
    m = robot.mj_model
    index = robot.index
    print(f"model {robot.config.name}: {m.nq} qpos, {m.nv} DoF (6 base + {index.n_leg_joints} legs + "
          f"{index.n_arm_joints} arm), {m.nu} torque actuators")
    print(f"total mass: {m.body_mass.sum():.3f} kg; foot sphere radius {robot.foot_radius * 1e3:.2f} mm")
    print(f"timestep: {m.opt.timestep * 1e3:g} ms; floor friction {m.geom('floor').friction[0]:g}")
    print("\nbodies (mass kg):")
    for b in range(1, m.nbody):
        print(f"  {m.body(b).name:28s} {m.body_mass[b]:9.4f}")
    print("\nactuated joints: range [rad], torque limit [N m]")
    for a in range(m.nu):
        j = m.actuator_trnid[a, 0]
        rng = f"[{m.jnt_range[j, 0]:+.3f}, {m.jnt_range[j, 1]:+.3f}]" if m.jnt_limited[j] else "continuous"
        print(f"  {m.joint(j).name:16s} {rng:18s} {m.actuator_ctrlrange[a, 1]:6.1f}")
    print("\nsites:", ", ".join((*robot.foot_sites, EE_SITE)))
    print(f"sensors: {FORCE_SENSOR}, {TORQUE_SENSOR} (wrist F/T at {EE_SITE}, site frame)")
    key = robot.stand_state()[0]
    print(f"standing keyframe: base height {key[2]:.4f} m, arm {np.round(key[index.arm_q], 4).tolist()}")
    return 0


def cmd_model_export(args) -> int:
    """Write the generated MJCF (loadable by `python -m mujoco.viewer --mjcf FILE`)."""
    robot = _robot(args)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(robot.xml)
    m = robot.mj_model
    print(f"wrote {out} (nv {m.nv}, nu {m.nu}, mass {m.body_mass.sum():.2f} kg)")
    return 0


def cmd_bench(args, extra=None) -> int:
    """Controller tick time (compiled and reference paths), breakdown, naive baseline, real-time factors and env
    throughput; `extra(args)`, if given, adds figures (agents' vector-env throughput); prints, optionally writes
    JSON."""
    import json

    from tqdm import tqdm

    from quadmanip_gym.tools.bench import report, run_benchmark
    from quadmanip_gym.tools.throughput import PATHS, env_throughput

    robot, params = _robot(args), _controller_params(args)
    ticks = 2 * len(PATHS) * round(args.duration / params.control_period)  # stance, then trot, both paths
    with tqdm(total=ticks, unit="tick", desc="bench") as bar:
        figures = run_benchmark(robot, params, duration=args.duration, progress=bar.update)
    from quadmanip_gym.sim.plant_params import load_plant
    from quadmanip_gym.tools.yardstick import loop_yardstick

    with tqdm(total=2 * round(args.duration / params.control_period), unit="tick", desc="loop vs mj_step") as bar:
        figures["yardstick"] = loop_yardstick(robot, params, load_plant("realistic", robot.config), args.duration,
                                              progress=bar.update)
    print("timing env.step (Rerun off, then saving) ...")
    figures["env"] = env_throughput(duration=args.duration)
    if extra is not None:
        figures |= extra(args)
    if args.mujoco_settings:
        from quadmanip_gym.robots import load_robot_config
        from quadmanip_gym.tools.bench import MUJOCO_VARIANTS, mujoco_settings

        with tqdm(total=2 * len(MUJOCO_VARIANTS), unit="run", desc="MuJoCo settings") as bar:
            figures["mujoco_settings"] = mujoco_settings(load_robot_config(args.robot), params,
                                                         progress=bar.update)
    print(report(figures))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(figures, indent=2))
        print(f"wrote {args.json}")
    return 0


def cmd_robustness(args) -> int:
    """Trot in place and walking for every GP and seed from perturbed starts; writes robustness.json/.md."""
    import json

    from tqdm import tqdm

    from controllers.gait import PAPER_GAITS
    from quadmanip_gym.experiments.robustness import Campaign, robustness, robustness_summary

    robot, params = _robot(args), _controller_params(args)
    per_seed = round((args.in_place + args.walking) / params.control_period)
    grounds = terrains(args)
    with tqdm(total=len(grounds) * len(PAPER_GAITS) * args.seeds * per_seed, unit="tick", desc="robustness") as bar:
        campaign = Campaign(seeds=args.seeds, in_place=args.in_place, walking=args.walking, walk_speed=args.speed)
        doc = robustness(robot, params, campaign, progress=bar.update, n_jobs=args.n_jobs, plant=_plant(args),
                         terrains=grounds)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "robustness.json").write_text(json.dumps(doc, indent=2))
    text = robustness_summary(doc)
    (out / "robustness.md").write_text(text + "\n")
    print(text)
    return 0 if doc["falls"] == 0 else 1


def cmd_limits(args) -> int:
    """The rendering-limits grid (quadmanip_gym.experiments.limits); writes limits.json/.md/.png."""
    import json

    from tqdm import tqdm

    from quadmanip_gym.experiments.limits import CUTOFFS_HZ, DELAYS_MS, EE_MASSES_KG, limits_markdown, rendering_limits
    from quadmanip_gym.experiments.plots import limits_figure

    robot, params = _robot(args), _controller_params(args)
    with tqdm(total=len(CUTOFFS_HZ) * len(DELAYS_MS) * len(EE_MASSES_KG), unit="run", desc="limits") as bar:
        doc = rendering_limits(robot, params, n_jobs=args.n_jobs, progress=bar.update)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "limits.json").write_text(json.dumps(doc, indent=2))
    text = limits_markdown(doc)
    (out / "limits.md").write_text(text)
    limits_figure(doc, out / "limits.png")
    print(text)
    print(f"wrote {out}/limits.json, limits.md, limits.png")
    return 0


def cmd_gaits(args) -> int:
    """Which (duty factor, step frequency) keep the legs within their speed limits; writes gaits.json/.md/.png."""
    import json

    from tqdm import tqdm

    from quadmanip_gym.experiments.gaits import CONDITIONS, feasibility_summary, gait_feasibility, grid, on_terrain
    from quadmanip_gym.experiments.plots import gait_feasibility_figure

    robot, params = _robot(args), _controller_params(args)
    dfs, fss = grid(args.df), grid(args.fs)
    with tqdm(total=len(dfs) * len(fss) * len(CONDITIONS), unit="run", desc="gaits") as bar:
        doc = gait_feasibility(robot, params, dfs, fss, on_terrain(_terrain(args)), duration=args.duration,
                               n_jobs=args.n_jobs, progress=bar.update)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "gaits.json").write_text(json.dumps(doc, indent=2))
    text = feasibility_summary(doc)
    (out / "gaits.md").write_text(text + "\n")
    gait_feasibility_figure(doc, out / "gaits.png")
    print(text)
    print(f"wrote {out}/gaits.json, gaits.md, gaits.png")
    return 0


def cmd_safety(args) -> int:
    """Every corner of an env's action box and the random policy: falls and failed QP solves."""
    import json

    from tqdm import tqdm

    from quadmanip_gym.experiments.safety import box_safety, is_safe, markdown

    with tqdm(total=2 * args.episodes, unit="episode", desc="safety") as bar:
        doc = box_safety(args.env, episodes=args.episodes, n_jobs=args.n_jobs,
                         env_kwargs=env_kwargs(args), progress=bar.update)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "safety.json").write_text(json.dumps(doc, indent=2))
    text = markdown(doc)
    (out / "safety.md").write_text(text)
    print(text)
    print(f"wrote {out}/safety.json, safety.md")
    return 0 if is_safe(doc) else 1


def cmd_demo(args) -> int:
    from quadmanip_gym.config import load
    from quadmanip_gym.experiments.demo import DemoOutputs, run_demo
    from quadmanip_gym.experiments.paper import PaperConfig

    warmup = load(PaperConfig, args.paper_config).trot_warmup
    outputs = DemoOutputs(Path(args.out), args.rerun, args.video, args.fps)
    return run_demo(_robot(args), _controller_params(args), outputs, args.duration, warmup=warmup, plant=_plant(args),
                    terrain=_terrain(args))


def env_kwargs(args) -> dict:
    """An env-based command's env config overrides: `--env-kwargs`, and `--plant` and `--terrain` when given (the
    envs' own otherwise)."""
    from quadmanip_gym.robots import DEFAULT_ROBOT

    robot = {} if args.robot == DEFAULT_ROBOT else {"robot": args.robot}  # the default's kwargs stay as they were
    ground = {"terrain": _terrain(args).model_dump()} if getattr(args, "terrain", None) is not None else {}
    return json_kwargs(args.env_kwargs) | ({"plant": args.plant} if args.plant else {}) | robot | ground


def json_kwargs(text: str | None) -> dict:
    import json

    if not text:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise UserError(f"--env-kwargs is not valid JSON ({err}): {text!r}") from None
    if not isinstance(value, dict):
        raise UserError(f"--env-kwargs must be a JSON object, got {text!r}")
    return value
