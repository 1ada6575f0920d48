"""`quadmanip robustness`: every paper gait and seed, trot in place and walk forward from a kicked start;
did it fall, did the QP fail, what did the actuators do."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controllers.gait import PAPER_GAITS, GaitParams
from controllers.params import ControllerParams, ImpedanceParams
from quadmanip_gym.experiments.jobs import run_jobs
from quadmanip_gym.sim.closed_loop import ClosedLoop
from quadmanip_gym.sim.plant_params import PlantParams
from quadmanip_gym.sim.robot import Robot
from quadmanip_gym.terrain import Flat, Terrain


class Campaign(NamedTuple):
    """What the robustness campaign runs: `seeds` seeds of each paper gait, `in_place` s trotting in place and
    `walking` s at `walk_speed` [m/s], each from a stance settled for `settle` s and kicked by `perturbation`."""

    seeds: int = 5
    in_place: float = 60.0  # [s]
    walking: float = 20.0  # [s]
    walk_speed: float = 0.3  # [m/s]
    perturbation: float = 0.1  # [m/s or rad/s]
    settle: float = 0.5  # [s]


def robustness(robot: Robot, params: ControllerParams, campaign: Campaign | None = None, progress=None, n_jobs: int = 1,
               plant: PlantParams | None = None, terrains: list[Terrain] | None = None) -> dict:
    """The trot robustness campaign: every GP and seed, trot in place and walk forward (on each of `terrains`, None:
    the flat floor); did it fall?

    Each run starts from the settled stance with a random velocity kick (base linear and angular
    velocity and joint velocities, uniform in +-`perturbation` m/s or rad/s) drawn from its seed.
    Runs are independent: `n_jobs` processes give the same rows; `progress(ticks)` after each run. A
    `plant` stands between controller and simulator (its noise seeded by the run's seed).
    """
    c = campaign or Campaign()
    jobs = [(robot, params, gp, seed, mode, duration, speed, c.perturbation, c.settle, plant, terrain)
            for terrain in terrains or [Flat()] for gp in PAPER_GAITS for seed in range(c.seeds)
            for mode, duration, speed in (("in_place", c.in_place, 0.0), ("walk", c.walking, c.walk_speed))]
    rows = run_jobs(_robustness_run, jobs, n_jobs, progress, weight=lambda job: round(job[5] / params.control_period))
    return {"runs": rows, "falls": sum(r["fell"] for r in rows), "qp_failures": sum(r["qp_failures"] for r in rows),
            "velocity_limit_hits": sum(r["velocity_limit_hits"] for r in rows)}


def _robustness_run(job) -> dict:
    robot, params, gp, seed, mode, duration, speed, perturbation, settle, plant, terrain = job
    df, fs = PAPER_GAITS[gp]
    loop = ClosedLoop(robot, params, ImpedanceParams.paper_nominal(robot.config.template), settle=settle,
                      gait=GaitParams(duty_factor=df, step_frequency=fs), terrain=terrain)
    loop.set_command((speed, 0.0))
    loop.set_plant(plant, seed)
    loop.reset()
    rng = np.random.default_rng(seed)
    loop.sim.kick(rng.uniform(-perturbation, perturbation, robot.mj_model.nv))
    start = loop.sim.base_position()
    loop.run(round(duration / params.control_period))
    travelled = float(loop.sim.base_position()[0] - start[0])
    events = loop.events.as_dict()
    return {
        "terrain": terrain.kind, "terrain_spec": terrain.model_dump(),
        "gp": gp, "df": df, "fs": fs, "seed": seed, "mode": mode, "duration_s": duration,
        "simulated_s": loop.time, "fell": events["fell"], "fall_reason": events["fall_reason"],
        "qp_failures": events["qp_failures"], "sensor_faults": events["sensor_faults"], "travelled_x_m": travelled, "expected_x_m": speed * loop.time,
        "velocity_limit_hits": events["velocity_limit_hits"], "peak_speed_ratio": events["peak_speed_ratio"],
        "energy": loop.energy(),
    }


def robustness_summary(doc: dict) -> str:
    lines = ["| terrain | GP | mode | seeds | falls | QP failures | speed-limit ticks | peak legs / arm qd/qd_max "
             "| mean power [W] | cost of transport | travelled x [m] (expected) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    kinds = list(dict.fromkeys(r.get("terrain", "flat") for r in doc["runs"]))
    for kind, gp, mode in ((k, g, m) for k in kinds for g in PAPER_GAITS for m in ("in_place", "walk")):
        rows = [r for r in doc["runs"] if r["gp"] == gp and r["mode"] == mode and r.get("terrain", "flat") == kind]
        if rows:
            cot = [r["energy"]["cost_of_transport"] for r in rows]
            cot_text = "in place" if None in cot else f"{np.mean(cot):.2f}"
            peak_legs = max(r["peak_speed_ratio"]["legs"] for r in rows)
            peak_arm = max(max(r["peak_speed_ratio"]["arm"]) for r in rows)
            lines.append(
                f"| {kind} | {gp} | {mode} | {len(rows)} | {sum(r['fell'] for r in rows)} | "
                f"{sum(r['qp_failures'] for r in rows)} | {sum(r['velocity_limit_hits'] for r in rows)} "
                f"| {peak_legs:.2f} / {peak_arm:.2f} | {np.mean([r['energy']['mean_power_W'] for r in rows]):.1f} "
                f"| {cot_text} | {np.mean([r['travelled_x_m'] for r in rows]):.2f} "
                f"({np.mean([r['expected_x_m'] for r in rows]):.2f}) |"
            )
    lines.append(f"\nTotal: {doc['falls']} falls, {doc['qp_failures']} QP failures, {doc['velocity_limit_hits']} ticks over "
                 f"a joint speed limit in {len(doc['runs'])} runs.")
    return "\n".join(lines)
