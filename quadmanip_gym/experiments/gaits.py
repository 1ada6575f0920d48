"""Which trot gaits can the robot (HyQ + Gen3 by default) walk within the actuators' speed limits? (`quadmanip gaits`)

For each (duty factor, step frequency) of a grid and each condition (in place or walking,
with or without a push at the EE), one trot at the paper's nominal gains is simulated
twice: with the controller's speed bounds off, to measure what the gait *asks* of the legs
(peak |qd| / qd_max), and with them on, to see whether the robot can still walk it (no
fall, no QP failure, no tick over a limit in the simulator). A gait is feasible when, in
every condition, the legs' demand stays within their limits and the limited run is clean.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controllers.gait import GaitParams
from controllers.params import ControllerParams, ImpedanceParams
from quadmanip_gym.errors import UserError
from quadmanip_gym.experiments.jobs import run_jobs
from quadmanip_gym.sim.closed_loop import ClosedLoop
from quadmanip_gym.sim.pushes import StepForce
from quadmanip_gym.sim.robot import Robot
from quadmanip_gym.terrain import Terrain


class Condition(NamedTuple):
    name: str
    speed: float  # [m/s] forward command
    push: float  # [N] step along +x at the EE, from 1 s
    terrain: Terrain | None = None  # the ground (None: the flat floor)


CONDITIONS = (
    Condition("in_place", 0.0, 0.0),
    Condition("in_place_push", 0.0, 50.0),
    Condition("walk", 0.3, 0.0),
    Condition("walk_push", 0.3, 50.0),
)
PUSH_ONSET = 1.0  # [s]


def on_terrain(terrain: Terrain | None, conditions=CONDITIONS) -> tuple[Condition, ...]:
    """The conditions on this ground."""
    return tuple(c._replace(terrain=terrain) for c in conditions)


def trot_run(robot: Robot, params: ControllerParams, gait: GaitParams, condition: Condition, duration: float,
             warmup: float = 1.0) -> dict:
    """One trot at the paper's nominal gains (on the condition's terrain): what its actuators did, and the RMS
    distance [mm] of base and EE from the template (3D)."""
    loop = ClosedLoop(robot, params, ImpedanceParams.paper_nominal(robot.config.template), gait=gait, warmup=warmup,
                      terrain=condition.terrain)
    loop.set_command((condition.speed, 0.0))
    loop.reset()
    push = StepForce(magnitude=condition.push, direction=(1.0, 0.0, 0.0), onset=PUSH_ONSET)
    squared = np.zeros(2)  # sum over ticks of |robot - template|^2 for base and EE [m^2]

    def on_tick(k: int, rec) -> None:
        squared[:] += (np.sum((rec.base - rec.base_ref) ** 2), np.sum((rec.ee - rec.ee_ref) ** 2))

    ticks = loop.run(round(duration / params.control_period), push, on_tick)
    base_rms, ee_rms = 1e3 * np.sqrt(squared / max(ticks, 1))
    e = loop.events.as_dict()
    return {"fell": e["fell"], "fall_reason": e["fall_reason"], "qp_failures": e["qp_failures"],
            "velocity_limit_hits": e["velocity_limit_hits"], "peak_leg_speed_ratio": e["peak_speed_ratio"]["legs"],
            "peak_arm_speed_ratio": max(e["peak_speed_ratio"]["arm"]), "simulated_s": loop.time,
            "base_error_mm": float(base_rms), "ee_error_mm": float(ee_rms)} | loop.energy()


def _cell(job) -> dict:
    robot, params, df, fs, condition, duration = job
    gait = GaitParams(duty_factor=df, step_frequency=fs)
    demand = trot_run(robot, params.model_copy(update={"joint_speed_limits": False}), gait, condition, duration)
    limited = trot_run(robot, params.model_copy(update={"joint_speed_limits": True}), gait, condition, duration)
    clean = not limited["fell"] and limited["qp_failures"] == 0 and limited["velocity_limit_hits"] == 0
    return {"duty_factor": df, "step_frequency": fs, "condition": condition.name,
            "unlimited": demand, "limited": limited,
            "feasible": bool(clean and not demand["fell"] and demand["peak_leg_speed_ratio"] <= 1.0)}


def gait_feasibility(robot: Robot, params: ControllerParams, duty_factors, step_frequencies,
                     conditions=CONDITIONS, duration: float = 4.0, n_jobs: int = 1, progress=None) -> dict:
    """The grid, every cell in every condition (a condition's terrain: `on_terrain`); `progress(1)` after each
    (cell, condition)."""
    jobs = [(robot, params, float(df), float(fs), c, duration) for df in duty_factors for fs in step_frequencies
            for c in conditions]
    rows = run_jobs(_cell, jobs, n_jobs, progress)
    gaits = {}
    for r in rows:
        key = (r["duty_factor"], r["step_frequency"])
        gaits[key] = gaits.get(key, True) and r["feasible"]
    return {"duration_s": duration, "conditions": [c._asdict() for c in conditions], "runs": rows,
            "feasible": [{"duty_factor": df, "step_frequency": fs} for (df, fs), ok in gaits.items() if ok]}


def feasibility_summary(doc: dict) -> str:
    """Markdown: per gait, the legs' peak demand (worst condition) and whether every condition was clean."""
    dfs = sorted({r["duty_factor"] for r in doc["runs"]})
    fss = sorted({r["step_frequency"] for r in doc["runs"]})
    by = {}
    for r in doc["runs"]:
        by.setdefault((r["duty_factor"], r["step_frequency"]), []).append(r)
    lines = [
        f"Trot at the paper's nominal gains, {doc['duration_s']:g} s per run after 1 s of warm-up trot, in the "
        f"conditions {', '.join(c['name'] for c in doc['conditions'])} (50 N step at the EE from {PUSH_ONSET:g} s; "
        "walking at 0.3 m/s). Cell: the legs' peak |qd| / qd_max with the speed bounds off (the gait's demand, worst "
        "condition) / mean mechanical power [W] with them on (in place, no push); **F** = feasible: demand <= 1 and, "
        "with the bounds on, no fall, no QP failure and no tick over a limit in every condition.",
        "",
        "| duty factor \\ step frequency [Hz] | " + " | ".join(f"{fs:g}" for fs in fss) + " |",
        "|---|" + "---|" * len(fss),
    ]
    for df in dfs:
        cells = []
        for fs in fss:
            runs = by.get((df, fs), [])
            if not runs:
                cells.append("")
                continue
            demand = max(r["unlimited"]["peak_leg_speed_ratio"] for r in runs)
            still = [r["limited"]["mean_power_W"] for r in runs if r["condition"] == "in_place"]
            power = f" / {still[0]:.0f} W" if still else ""
            ok = all(r["feasible"] for r in runs)
            cells.append(f"{'**F** ' if ok else ''}{demand:.2f}{power}")
        lines.append(f"| {df:g} | " + " | ".join(cells) + " |")
    failures = [r for r in doc["runs"] if not r["feasible"]]
    if failures:
        lines += ["", "Why the other cells are not feasible:", ""]
        for r in failures:
            lim, unl = r["limited"], r["unlimited"]
            why = []
            if unl["peak_leg_speed_ratio"] > 1.0:
                why.append(f"demand {unl['peak_leg_speed_ratio']:.2f}")
            if unl["fell"]:
                why.append(f"falls even without bounds ({unl['fall_reason']})")
            if lim["fell"]:
                why.append(f"falls with bounds ({lim['fall_reason']})")
            if lim["qp_failures"]:
                why.append(f"{lim['qp_failures']} QP failures")
            if lim["velocity_limit_hits"]:
                why.append(f"{lim['velocity_limit_hits']} ticks over a limit")
            lines.append(f"- df {r['duty_factor']:g}, fs {r['step_frequency']:g}, {r['condition']}: {'; '.join(why)}")
    return "\n".join(lines)


def grid(values: str) -> np.ndarray:
    """'0.5:0.8:0.05' (start:stop:step, stop included) or '0.55,0.65' -> values."""
    if ":" in values:
        start, stop, step = (float(x) for x in values.split(":"))
        if step <= 0 or stop < start:
            raise UserError(f"grid {values!r}: need start <= stop and step > 0")
        return np.round(np.arange(start, stop + 0.5 * step, step), 6)
    return np.array([float(x) for x in values.split(",")])
