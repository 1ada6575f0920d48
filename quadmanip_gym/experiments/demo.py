"""`quadmanip demo`: trot in place with a 50 N EE step at the paper's nominal gains (GP2), after the paper
runs' warm-up trot (so t = 0 is mid-trot, not the first steps); a Rerun recording, a plot, optionally a
real-time video with the markers, and a table of the rendering error per axis."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
from tqdm import tqdm

from controllers.gait import PAPER_GAITS, GaitParams
from controllers.params import ControllerParams, ImpedanceParams
from quadmanip_gym import metrics
from quadmanip_gym.experiments.plots import demo_figure
from quadmanip_gym.sim.closed_loop import ClosedLoop
from quadmanip_gym.sim.plant_params import PlantParams
from quadmanip_gym.sim.pushes import StepForce
from quadmanip_gym.sim.robot import Robot
from quadmanip_gym.terrain import Terrain
from quadmanip_gym.viz.rendering import EnvRenderer, markers, write_video
from quadmanip_gym.viz.rerun_log import RerunLogger

PUSH = StepForce(magnitude=50.0, direction=(1, 0, 0), onset=1.0)


class DemoOutputs(NamedTuple):
    """Where the demo writes: its plot (and its Rerun recording unless `rerun` names another sink) in `folder`, and
    a video at `video` (None: no video) with `fps` frames per simulated second."""

    folder: Path
    rerun: str | None = None
    video: str | None = None
    fps: float = 30.0


def run_demo(robot: Robot, params: ControllerParams, outputs: DemoOutputs, duration: float, warmup: float = 2.0,
             plant: PlantParams | None = None, terrain: Terrain | None = None) -> int:
    """Run the demo (after `warmup` s of trot, through `plant`, None: ideal, on `terrain`, None: flat) and write its
    files (`outputs`); 1 if the robot fell, else 0."""
    out, rerun, video, fps = outputs
    out.mkdir(parents=True, exist_ok=True)
    df, fs = PAPER_GAITS["gp2"]
    loop = ClosedLoop(robot, params, ImpedanceParams.paper_nominal(robot.config.template), gait=GaitParams(duty_factor=df, step_frequency=fs),
                      warmup=warmup, plant=plant, terrain=terrain)
    where = rerun or f"save:{out / 'demo.rrd'}"
    logger = RerunLogger(robot, where, app_id="quadmanip-demo")
    logger.log_ground(loop.sim.ground)
    loop.reset()
    records = []
    renderer = EnvRenderer(loop.sim, "rgb_array_list" if video else None, fps=fps)
    zero = np.zeros(3)
    renderer.restart(loop.time, markers(loop.sim, PUSH.force(loop.time), zero, zero))

    def on_tick(k: int, rec) -> None:
        logger.log_tick(loop, rec)
        if renderer.mode is not None and renderer.due(loop.time):
            renderer.capture(loop.time, markers(loop.sim, PUSH.force(rec.t), rec.base_ref - rec.base, rec.ee_ref - rec.ee))
        records.append(rec)

    ticks = round(duration / params.control_period)
    with tqdm(total=ticks, unit="tick", desc="demo (trot, 50 N step)") as bar:
        loop.run(ticks, PUSH, on_tick, bar.update)
    logger.close()
    if video:
        write_video(renderer.render(), video, fps)
        renderer.close()
        print(f"wrote {video} ({fps:g} frames per simulated second, real time)")
    t = np.array([r.t for r in records])
    blocks = {name: np.array([getattr(r, name) for r in records]) for name in ("base", "base_ref", "ee", "ee_ref")}
    figure = demo_figure(t, blocks, out / "demo.png")
    print(f"rendering error (robot vs template), trot in place GP2 after {warmup:g} s of warm-up, 50 N step along x "
          "at t = 1 s:")
    print(error_table(blocks))
    events, energy = loop.events.as_dict(), loop.energy()
    print(f"actuators: {events['velocity_limit_hits']} ticks over a joint speed limit; peak |qd| / qd_max legs "
          f"{events['peak_speed_ratio']['legs']:.2f}, arm {max(events['peak_speed_ratio']['arm']):.2f}; mechanical "
          f"work {energy['energy_J']:.0f} J (legs {energy['legs_J']:.0f}, arm {energy['arm_J']:.0f}), mean power "
          f"{energy['mean_power_W']:.1f} W")
    print(f"events: {events}")
    print(f"wrote {figure}; Rerun: {where}" + ("  (open it with: rerun " + where[5:] + ")" if where.startswith("save:") else ""))
    return 1 if loop.events.fell else 0


def error_table(blocks: dict[str, np.ndarray]) -> str:
    """RMSE, peak and NRMSE per axis and in 3D, base and EE, of the robot against the template."""
    lines = ["(NRMSE: RMSE / the peak of the template's displacement magnitude, the same scale for every axis)",
             f"{'':6s} {'axis':4s} {'RMSE [mm]':>10s} {'peak [mm]':>10s} {'NRMSE':>8s}"]
    for part in ("base", "ee"):
        for axis, e in metrics.rendering_errors(blocks[part], blocks[f"{part}_ref"]).items():
            nrmse = "n/a" if not np.isfinite(e["nrmse"]) else f"{100 * e['nrmse']:.2f} %"
            lines.append(f"{part:6s} {axis:4s} {1e3 * e['rmse']:10.2f} {1e3 * e['peak_error']:10.2f} {nrmse:>8s}")
    return "\n".join(lines)
