"""The `quadmanip` command line: one subcommand per job; `train` and `evaluate` are added by agents.cli."""

from __future__ import annotations

import argparse
import math
import sys

from quadmanip_gym.errors import UserError
from quadmanip_gym.robots import DEFAULT_ROBOT, robot_names
from quadmanip_gym.tools.commands import (
    cmd_bench,
    cmd_demo,
    cmd_gaits,
    cmd_limits,
    cmd_model_export,
    cmd_model_info,
    cmd_reproduce,
    cmd_robustness,
    cmd_safety,
)


def _positive(kind: type, zero: bool = False):
    """An argparse type: a number of `kind` > 0 (>= 0 with `zero`); argparse prints the flag and the bad
    value in one line."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a{'n integer' if kind is int else ' number'}") from None
        if not math.isfinite(value) or value < 0 or (value == 0 and not zero):
            raise argparse.ArgumentTypeError(f"must be {'>=' if zero else '>'} 0, got {text}")
        return value

    return parse


positive_int, positive_float, count = _positive(int), _positive(float), _positive(int, zero=True)


def build_parser() -> tuple[argparse.ArgumentParser, argparse._SubParsersAction]:
    """The parser of this package's subcommands, and its subparsers (where agents.cli adds `train` and
    `evaluate`)."""
    parser = argparse.ArgumentParser(prog="quadmanip", description=__doc__)
    parser.add_argument(
        "--robot", default=DEFAULT_ROBOT,
        help=f"the robot: a shipped one ({', '.join(robot_names())}) or a YAML path (default: {DEFAULT_ROBOT})"
    )
    parser.add_argument(
        "--controller-config", default="controller", help="controller config: a YAML path or a shipped name"
    )
    parser.add_argument(
        "--no-speed-limits", action="store_true",
        help="let joints exceed their hardware speed limits (the controller config's joint_speed_limits: false)",
    )
    parser.add_argument(
        "--speed-limit-horizon", type=positive_float, metavar="SECONDS",
        help="the QP's speed bound holds |qd + T qdd| <= limit with this T (default: one control period); drives "
             "that lag want the period plus their lag, e.g. 0.005 with --plant realistic",
    )
    parser.add_argument(
        "--plant", choices=("ideal", "realistic"), default=None,
        help="sensors, actuators and estimator between controller and simulator (the robot's, configs/robots/<name>.yaml: plant); "
             "default: ideal, except in the env-based commands (train, evaluate, safety, sweep), whose envs draw "
             "their own per episode unless this is given",
    )
    parser.add_argument(
        "--force-source", choices=("sensor", "observer"), default=None,
        help="the EE force the controller renders: the wrist sensor or the arm's momentum observer "
             "(default: the controller config's force_source)",
    )
    add_terrain(parser, argparse.SUPPRESS)
    sub = parser.add_subparsers(dest="command", required=True)

    _add_runs(sub)
    _add_tools(sub)
    return parser, sub


TERRAIN_HELP = ("the ground (quadmanip_gym.terrain): flat, slope, steps, rough, slippery (each at the top of its "
                "range) or a JSON spec, e.g. '{\"kind\": \"slope\", \"angle_deg\": 10}'; robustness takes a "
                "comma-separated list of kinds (default: flat)")


def add_terrain(parser, default=argparse.SUPPRESS) -> None:
    """`--terrain`, before the subcommand or after one that takes it (the later one wins)."""
    parser.add_argument("--terrain", default=default, metavar="TERRAIN", help=TERRAIN_HELP)


def _add_runs(sub) -> None:
    """The paper's experiments, the demo and the robustness campaign."""
    rep = sub.add_parser("reproduce", help="run the paper's experiments (figures, CSVs, metrics, summary)")
    rep.add_argument("ids", nargs="*", help="figure ids (fig2 fig3 fig4 fig5) or run ids (fig2-low); none = all")
    rep.add_argument("--out", default="out/reproduce", help="output folder (default: out/reproduce)")
    rep.add_argument("--paper-config", default="paper", help="experiment definitions (default: shipped paper.yaml)")
    add_terrain(rep)
    rep.set_defaults(func=cmd_reproduce)

    demo = sub.add_parser("demo", help="trot in place, 50 N EE step, nominal gains: Rerun recording, plot, table")
    demo.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    demo.add_argument("--rerun", help="spawn | connect[:URL] | save:PATH.rrd (default: save:OUT/demo.rrd)")
    demo.add_argument("--duration", type=positive_float, default=10.0, help="simulated seconds (default 10)")
    demo.add_argument("--video", metavar="PATH.mp4", help="also write a real-time video with the markers")
    demo.add_argument("--fps", type=positive_float, default=30.0, help="video frames per simulated second (default 30)")
    demo.add_argument("--paper-config", default="paper", help="where the trot warm-up comes from (default: paper.yaml)")
    add_terrain(demo)
    demo.set_defaults(func=cmd_demo)

    rob = sub.add_parser("robustness", help="trot robustness: every GP and seed, in place and walking")
    rob.add_argument("--seeds", type=positive_int, default=5)
    rob.add_argument("--in-place", type=float, default=60.0, help="seconds of trot in place (default 60)")
    rob.add_argument("--walking", type=float, default=20.0, help="seconds of walking forward (default 20)")
    rob.add_argument("--speed", type=float, default=0.3, help="forward command [m/s] (default 0.3)")
    rob.add_argument("--n-jobs", type=positive_int, default=1, help="processes (default 1; the same rows either way)")
    rob.add_argument("--out", default="out/robustness")
    add_terrain(rob)
    rob.set_defaults(func=cmd_robustness)

    lim = sub.add_parser("limits", help="EE rendering error over wrist-sensor delay x cut-off x EE mass (a heat map)")
    lim.add_argument("--n-jobs", type=positive_int, default=1, help="processes (default 1; the same rows either way)")
    lim.add_argument("--out", default="out/limits")
    lim.set_defaults(func=cmd_limits)


def _add_tools(sub) -> None:
    """The action box's safety campaign, the gait grid, the benchmark and the model."""
    from quadmanip_gym import ENV_IDS

    saf = sub.add_parser("safety", help="every corner of an env's action box and the random policy: falls, QP failures")
    saf.add_argument("--env", choices=ENV_IDS, default="QuadManip-Trot-v0")
    saf.add_argument("--episodes", type=positive_int, default=50, help="episodes at the corners (in turn) and of random")
    saf.add_argument("--n-jobs", type=positive_int, default=1, help="worker processes")
    saf.add_argument("--out", default="out/safety")
    saf.add_argument("--env-kwargs", help="JSON overrides of the env config")
    add_terrain(saf)
    saf.set_defaults(func=cmd_safety)

    gaits = sub.add_parser("gaits", help="which trot gaits stay within the joint speed limits (a grid)")
    gaits.add_argument("--df", default="0.5:0.8:0.05", help="duty factors, start:stop:step or a,b,c")
    gaits.add_argument("--fs", default="1.0:2.6:0.2", help="step frequencies [Hz], start:stop:step or a,b,c")
    gaits.add_argument("--duration", type=positive_float, default=4.0, help="simulated seconds per run (default 4)")
    gaits.add_argument("--n-jobs", type=positive_int, default=1, help="processes (default 1)")
    gaits.add_argument("--out", default="out/gaits")
    add_terrain(gaits)
    gaits.set_defaults(func=cmd_gaits)

    bench = sub.add_parser("bench", help="controller and closed-loop speed, against a naive baseline")
    bench.add_argument("--json", help="also write the figures to this JSON file")
    bench.add_argument("--duration", type=positive_float, default=10.0, help="simulated seconds (default 10)")
    bench.add_argument("--env-steps", type=count, default=12,
                       help="env steps per env for each vector-env throughput figure (default 12; 0 skips them)")
    bench.add_argument("--mujoco-settings", action="store_true",
                       help="also time MuJoCo's step per contact setting against foot slip and rendering error")
    bench.set_defaults(func=cmd_bench)

    model = sub.add_parser("model", help="the generated model of the --robot").add_subparsers(dest="action", required=True)
    model.add_parser("info", help="DoF, masses, limits, frames").set_defaults(func=cmd_model_info)
    export = model.add_parser("export", help="write the MJCF")
    export.add_argument("--out", required=True, help="output .xml path")
    export.set_defaults(func=cmd_model_export)


def run(parser: argparse.ArgumentParser, argv: list[str] | None = None) -> int:
    """Parse and run one subcommand: a user error is one line on stderr and exit status 2."""
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UserError as err:  # a bug (any other exception) keeps its traceback
        print(f"quadmanip: error: {err}", file=sys.stderr)
        return 2


def main(argv: list[str] | None = None) -> int:
    """The simulator's commands only (the `quadmanip` script is agents.cli.main: these and the tuner's)."""
    return run(build_parser()[0], argv)


if __name__ == "__main__":
    sys.exit(main())
