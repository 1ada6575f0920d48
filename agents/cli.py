"""The `quadmanip` script: the simulator's subcommands (quadmanip_gym.tools.cli) plus the tuner's, `train` and
`evaluate`. The arrow points one way: agents uses quadmanip_gym, never the reverse."""

from __future__ import annotations

import sys

from agents.lookup import LOOKUPS
from agents.origin import read_origin
from quadmanip_gym import ENV_IDS
from quadmanip_gym.errors import UserError, require
from quadmanip_gym.tools.cli import add_terrain, count, positive_float, positive_int, run
from quadmanip_gym.tools.cli import build_parser as simulator_parser
from quadmanip_gym.tools.commands import env_kwargs

ORIGIN_HELP = ("a residual tuner: its zero action plays this env action, a JSON object of action name -> value in "
               "[-1, 1] (or {\"families\": {family: {...}}}, a lookup table), a file of one, or an evaluation.json: "
               "its Optuna vector, or with a #lookup suffix its lookup table (one vector per EE-mass family, and "
               "per push class if it has them)")


def _require_rl(command: str) -> None:
    """The tuner's commands need SB3, torch and Optuna: the [rl] extra."""
    for module in ("stable_baselines3", "torch", "optuna"):
        require(module, "rl", f"quadmanip {command}")


def cmd_train(args) -> int:
    """Train (or resume) an SB3 tuner; Ctrl-C saves a checkpoint."""
    _require_rl("train")
    from agents.jobs import TrainJob
    from agents.train import train

    env_id = args.env if args.env or args.resume else "QuadManip-Trot-v0"
    result = train(TrainJob(env_id, algo=args.algo, timesteps=args.timesteps, n_envs=args.n_envs, seed=args.seed,
                            out=args.resume or args.out, config=args.config, resume=bool(args.resume),
                            env_kwargs=env_kwargs(args), rerun=args.rerun, rerun_every=args.rerun_every, ray=args.ray,
                            action_origin=read_origin(args.action_origin)))
    state = "interrupted, saved" if result.interrupted else "done"
    print(f"{state}: {result.timesteps} steps, {result.simulated_seconds:.0f} simulated s in "
          f"{result.wall_seconds:.0f} s wall -> {result.folder}")
    return 0


def cmd_evaluate(args) -> int:
    """Tuner vs GP1-GP4, random and Optuna on held-out episodes."""
    if args.suite and args.contexts:
        raise UserError(f"--suite plays every context and --contexts {args.contexts} some of them: give one")
    _require_rl("evaluate")
    from tqdm import tqdm

    from agents.evaluate import evaluate
    from agents.jobs import EvaluationJob

    with tqdm(desc="evaluate", delay=1.0) as bar:  # (delay: a refused input prints only its error)
        def progress(stage, amount):  # Optuna: simulated seconds; the suite: episodes
            bar.set_postfix(stage=stage)
            bar.update(amount)

        contexts = None if args.suite else tuple(args.contexts.split(",")) if args.contexts else ("train_like",)
        job = EvaluationJob(args.env, model=args.model, episodes=args.episodes, contexts=contexts, out=args.out,
                            json_path=args.json, optuna_budget=args.optuna_budget, optuna_paired=args.optuna_paired,
                            lookup=args.lookup,
                            headroom=args.headroom, headroom_sobol=args.headroom_sobol, env_kwargs=env_kwargs(args),
                            n_jobs=args.n_jobs, ray=args.ray, storage=args.storage, resume=args.resume)
        doc = evaluate(job, progress)
    from agents.suite_report import markdown

    print(markdown(doc))
    print(f"wrote {args.out}/evaluation.md, evaluation.json, suite.png")
    return 0


def cmd_sweep(args) -> int:
    """Ray Tune trainings with Optuna's sampler and ASHA; the best exported as a tuner folder."""
    _require_rl("sweep")
    require("ray.tune", "cluster", "quadmanip sweep")
    from agents.jobs import SweepJob
    from agents.sweep import markdown, sweep

    doc = sweep(SweepJob(args.env, algo=args.algo, trials=args.trials, timesteps=args.timesteps, out=args.out,
                         ray=args.ray, resume=args.resume, config=args.config, env_kwargs=env_kwargs(args),
                         probe_every=args.probe_every, probe_episodes=args.probe_episodes,
                         action_origin=read_origin(args.action_origin)))
    print(markdown(doc))
    print(f"wrote {args.out}/sweep.json, sweep.md" + (f"; the best tuner: {doc['best']['exported']}" if doc["best"] else ""))
    return 0


def cmd_ship(args) -> int:
    """A sweep's best tuner and its evaluation into agents/tuners/<env-id>/ (agents.shipped)."""
    from agents.shipped import ship

    command = args.command or f"quadmanip sweep (see {args.sweep}/sweep.md) and quadmanip evaluate --model {args.sweep}/best"
    folder = ship(args.sweep, args.evaluation, command, args.dest)
    print(f"shipped {folder}: {', '.join(sorted(p.name for p in folder.iterdir()))}")
    return 0


def cmd_upgrade(args) -> int:
    """A PPO checkpoint of an earlier observation layout, as one of this layout that acts the same (agents.upgrade)."""
    _require_rl("upgrade")
    from agents.upgrade import upgrade_checkpoint

    print(f"upgraded {args.checkpoint} -> {upgrade_checkpoint(args.checkpoint, args.out)} (resume it with train)")
    return 0


def cmd_bench_cluster(args) -> int:
    """Ray actors against SubprocVecEnv on this machine, the actor round trip, a projection (agents.cluster)."""
    _require_rl("bench --cluster")
    require("ray", "cluster", "quadmanip bench --cluster")
    import json
    from pathlib import Path

    from tqdm import tqdm

    from agents.throughput import scaling, scaling_markdown

    with tqdm(total=4, desc="bench --cluster") as bar:
        doc = scaling(steps=args.env_steps, progress=bar.update)
    print(scaling_markdown(doc))
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=2))
    return 0


def _vec_env_figures(args) -> dict:
    """`bench`'s env steps per second through SB3's SubprocVecEnv (agents.throughput), if SB3 is installed."""
    import importlib.util

    if not args.env_steps:
        return {}
    if importlib.util.find_spec("stable_baselines3") is None:
        print("env steps/s through SB3's SubprocVecEnv skipped: they need the [rl] extra (pip install -e '.[rl]')")
        return {}
    from tqdm import tqdm

    from agents.throughput import vec_env_throughput

    with tqdm(total=2 * 2, unit="figure", desc="env steps/s (both paths in turns)") as bar:
        return {"env_throughput": vec_env_throughput(steps=args.env_steps, progress=bar.update)}


def _add_cluster_bench(sub) -> None:
    """`bench`: the simulator's bench subcommand, extended here with the vector envs' throughput and `--cluster`
    (quadmanip_gym never imports SB3 or Ray)."""
    bench = sub.choices["bench"]
    bench.add_argument("--cluster", action="store_true",
                       help="instead: Ray actors vs SubprocVecEnv, the actor round trip, a projection (.[cluster])")
    simulator_bench = bench.get_default("func")

    def dispatch(args) -> int:
        return cmd_bench_cluster(args) if args.cluster else simulator_bench(args, extra=_vec_env_figures)

    bench.set_defaults(func=dispatch)


def _add_tuner_demo(sub) -> None:
    """`demo`: the simulator's demo, then each shipped tuner against the spec's gains on the demo's push
    (agents.shipped; NumPy only, so the light install shows it too)."""
    demo = sub.choices["demo"]
    demo.add_argument("--no-tuner", action="store_true", help="skip the shipped tuners' comparison")
    simulator_demo = demo.get_default("func")

    def dispatch(args) -> int:
        code = simulator_demo(args)
        if not args.no_tuner:
            from pathlib import Path

            from agents.shipped import demo_comparison
            from quadmanip_gym.robots import load_robot_config

            demo_comparison(Path(args.out), load_robot_config(args.robot).name)
        return code

    demo.set_defaults(func=dispatch)


def build_parser():
    """The simulator's parser (quadmanip_gym.tools.cli) with the tuner's commands added."""
    parser, sub = simulator_parser()
    _add_cluster_bench(sub)
    _add_tuner_demo(sub)
    for add in (_add_train, _add_sweep, _add_ship, _add_upgrade, _add_evaluate):
        add(sub)
    return parser


def _add_train(sub) -> None:
    tr = sub.add_parser("train", help="train an SB3 tuner (PPO default) over an env")
    tr.add_argument("--env", choices=ENV_IDS, help="default QuadManip-Trot-v0 (with --resume: the checkpoint's)")
    tr.add_argument("--algo", choices=("ppo", "sac"), help="default ppo (with --resume: the checkpoint's)")
    tr.add_argument("--timesteps", type=positive_int, default=20_000, help="env steps in total (default 20000)")
    tr.add_argument("--n-envs", type=positive_int, help="parallel envs (default: configs/agents.yaml)")
    tr.add_argument("--seed", type=int, default=0, help="in [0, 1000)")
    tr.add_argument("--out", default="out/train", help="checkpoint folder")
    tr.add_argument("--config", default="agents", help="hyperparameters (default: shipped agents.yaml)")
    tr.add_argument("--resume", metavar="DIR", help="continue the run in DIR (same step count, statistics, RNG)")
    tr.add_argument("--env-kwargs", help='JSON overrides of the env config, e.g. \'{"episode_duration": 3}\' (with '
                    '--resume: the checkpoint\'s unless given; given ones start a new stage, kept in the meta)')
    tr.add_argument("--rerun", help="stream the first env to Rerun: spawn | connect[:URL] | save:PATH.rrd")
    tr.add_argument("--rerun-every", type=positive_int, default=50,
                    help="with --rerun, log every Nth episode (default 50; ~1.5 MB of file per logged 4 s episode)")
    tr.add_argument("--ray", nargs="?", const="local", metavar="ADDRESS",
                    help='the envs as Ray actors: a local Ray without ADDRESS, else that cluster\'s (".[cluster]" extra)')
    tr.add_argument("--action-origin", metavar="JSON", help=ORIGIN_HELP)
    add_terrain(tr)
    tr.set_defaults(func=cmd_train)


def _add_sweep(sub) -> None:
    sw = sub.add_parser("sweep", help="Ray Tune trainings (Optuna's sampler, ASHA on probe episodes); .[cluster]")
    sw.add_argument("--env", choices=ENV_IDS, default="QuadManip-Trot-v0")
    sw.add_argument("--algo", choices=("ppo", "sac"), default="sac")
    sw.add_argument("--trials", type=positive_int, default=4)
    sw.add_argument("--timesteps", type=positive_int, default=2048, help="env steps per trial (default 2048)")
    sw.add_argument("--probe-every", type=positive_int, help="env steps between probes (default: a quarter)")
    sw.add_argument("--probe-episodes", type=positive_int, default=2)
    sw.add_argument("--ray", nargs="?", const="local", metavar="ADDRESS", help="a Ray cluster (default: a local Ray)")
    sw.add_argument("--resume", action="store_true", help="continue the sweep in --out")
    sw.add_argument("--config", default="agents", help="hyperparameters and the sweep space (default: agents.yaml)")
    sw.add_argument("--env-kwargs", help="JSON overrides of the env config")
    sw.add_argument("--out", default="out/sweep")
    sw.add_argument("--action-origin", metavar="JSON", help=ORIGIN_HELP)
    add_terrain(sw)
    sw.set_defaults(func=cmd_sweep)


def _add_ship(sub) -> None:
    sh = sub.add_parser("ship", help="a sweep's best tuner and its evaluation into agents/tuners/<env-id>/")
    sh.add_argument("--sweep", required=True, help="the sweep's folder (sweep.json, best/, tune/)")
    sh.add_argument("--evaluation", required=True, help="the folder of `quadmanip evaluate --model SWEEP/best`")
    sh.add_argument("--command", help="the commands that made it, for its README (default: a pointer to the sweep)")
    sh.add_argument("--dest", help="where to (default: agents/tuners/<env-id>/)")
    sh.set_defaults(func=cmd_ship)


def _add_upgrade(sub) -> None:
    up = sub.add_parser("upgrade", help="a PPO checkpoint of an earlier observation layout into this one, to resume")
    up.add_argument("checkpoint", help="the checkpoint folder (left as it is)")
    up.add_argument("--out", required=True, help="a new folder for the upgraded checkpoint")
    up.set_defaults(func=cmd_upgrade)


def _add_evaluate(sub) -> None:
    ev = sub.add_parser("evaluate", help="tuner vs the paper's gaits, random and Optuna on held-out episodes")
    ev.add_argument("--env", choices=ENV_IDS, default="QuadManip-Trot-v0")
    ev.add_argument("--model", help="checkpoint folder (default: the shipped tuner)")
    ev.add_argument("--episodes", type=positive_int, default=10, help="held-out episodes per context (default 10)")
    ev.add_argument("--suite", action="store_true", help="every context of configs/suite.yaml (default: train_like)")
    ev.add_argument("--contexts", help="comma-separated context names (a subset of the suite)")
    ev.add_argument("--headroom", action="store_true",
                    help="also a grid of fixed vectors, their per-episode best in hindsight and the best switch "
                         "of vector at the push: what a tuner could gain")
    ev.add_argument("--headroom-sobol", type=count, default=128,
                    help="quasi-random joint vectors over the whole action box in the headroom grid (default 128)")
    ev.add_argument("--lookup", nargs="?", const="family", choices=LOOKUPS,
                    help="also the engineer's lookup table: Optuna per EE-mass (and walking) family at the same "
                         "budget; 'push': also a steady push's vector per family (default: family)")
    ev.add_argument("--resume", action="store_true",
                    help="play only the episodes not yet in OUT/episodes.jsonl (an interrupted run continues)")
    ev.add_argument("--json", help="also write the JSON here")
    ev.add_argument("--out", default="out/evaluate")
    ev.add_argument("--optuna-budget", type=positive_float, help="simulated seconds for Optuna (default: the tuner's)")
    ev.add_argument("--optuna-paired", type=positive_int, metavar="N",
                    help="every Optuna trial plays the same N episodes, so trials are compared paired (default: 2 "
                         "fresh episodes a trial)")
    ev.add_argument("--storage", help="Optuna storage: journal:FILE or an RDB URL (shared by processes)")
    ev.add_argument("--n-jobs", type=positive_int, default=1,
                    help="worker processes for the episodes, and for Optuna (sharing --storage)")
    ev.add_argument("--env-kwargs", help="JSON overrides of the env config")
    ev.add_argument("--ray", nargs="?", const="local", metavar="ADDRESS",
                    help="the episodes on --n-jobs Ray actors: a local Ray without ADDRESS, else that cluster's")
    add_terrain(ev)
    ev.set_defaults(func=cmd_evaluate)


def main(argv: list[str] | None = None) -> int:
    return run(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
