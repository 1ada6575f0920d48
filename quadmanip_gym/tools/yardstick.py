"""`quadmanip bench`'s yardstick: the whole closed-loop tick against MuJoCo's own mj_step of the same model and
state, timed in the same run (so the ratio holds across hosts of different speed), with and without a plant."""

from __future__ import annotations

import time

import mujoco
import numpy as np

from controllers.gait import PAPER_GAITS, GaitParams
from controllers.params import ControllerParams, ImpedanceParams
from quadmanip_gym.sim.closed_loop import ClosedLoop
from quadmanip_gym.sim.plant_params import PlantParams
from quadmanip_gym.sim.pushes import StepForce
from quadmanip_gym.sim.robot import Robot
from quadmanip_gym.tools.bench import CHUNK, stats


def _bare_steps_us(sim, steps: int) -> np.ndarray:
    """[us] MuJoCo's own mj_step of the same model from the same state, on a scratch copy (restored every 10
    steps, so the passive robot stays in the contact state the loop is in)."""
    scratch = mujoco.MjData(sim.model)
    out = np.empty(steps)
    for k in range(steps):
        if k % 10 == 0:
            mujoco.mj_copyData(scratch, sim.model, sim.data)
        start = time.perf_counter()
        mujoco.mj_step(sim.model, scratch)
        out[k] = time.perf_counter() - start
    return 1e6 * out


def loop_yardstick(robot: Robot, params: ControllerParams, plant: PlantParams, duration: float = 4.0,
                   progress=None) -> dict:
    """The whole closed-loop tick [us] (controller, plant, MuJoCo, bookkeeping), median and p99, in stance (50 N
    step) and trot (GP2), with no plant (the ideal one is none) and with `plant`; MuJoCo's bare mj_step of the
    same model and state, timed in the same chunks; and the ratios (loop / mj_step, plant / ideal)."""
    ticks = round(duration / params.control_period)
    step = StepForce(magnitude=50.0, direction=(1, 0, 0), onset=0.2)
    df, fs = PAPER_GAITS["gp2"]
    out = {}
    for scenario, gait in (("stance", None), ("trot", GaitParams(duty_factor=df, step_frequency=fs))):
        loops = {name: ClosedLoop(robot, params, ImpedanceParams.paper_nominal(), gait=gait, plant=p)
                 for name, p in (("ideal", None), ("plant", plant))}
        times = {name: [] for name in loops} | {"mj_step": []}
        for loop in loops.values():
            loop.reset()
        for start in range(0, ticks, CHUNK):
            n = min(CHUNK, ticks - start)
            for name, loop in loops.items():
                last = [time.perf_counter()]

                def on_tick(k: int, rec, last=last, into=times[name]) -> None:
                    now = time.perf_counter()
                    into.append(now - last[0])
                    last[0] = now

                loop.run(n, step, on_tick, stop_on_fall=False)
            times["mj_step"].extend(_bare_steps_us(loops["ideal"].sim, n) * 1e-6)
            if progress is not None:
                progress(n)
        tick = {name: stats(1e6 * np.array(t)) for name, t in times.items()}
        out[scenario] = {"loop_tick_us": {n: tick[n] for n in loops}, "mujoco_step_us": tick["mj_step"],
                         "loop_vs_mujoco": tick["ideal"]["median"] / tick["mj_step"]["median"],
                         "plant_vs_ideal": tick["plant"]["median"] / tick["ideal"]["median"],
                         "falls": {n: int(loop.events.fell) for n, loop in loops.items()}}
    return out
