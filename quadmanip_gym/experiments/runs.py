"""The paper's experiments run: closed-loop runs of quadmanip_gym.experiments.paper's definitions, their metrics and files.

`quadmanip reproduce` runs `run_experiments` and `write_outputs`, which writes for each run
`runs/<run-id>.csv` (one row per control tick), `metrics.json`, one PNG per paper
figure, a Bode plot from the chirps, and `summary.md` (quadmanip_gym.experiments.report).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np

from controllers.params import ControllerParams
from quadmanip_gym import metrics
from quadmanip_gym.experiments.paper import PaperConfig, PaperRun
from quadmanip_gym.experiments.report import summary
from quadmanip_gym.experiments.results import CSV_COLUMNS, RunResult
from quadmanip_gym.sim.closed_loop import ClosedLoop
from quadmanip_gym.sim.plant_params import PlantParams
from quadmanip_gym.sim.pushes import ChirpForce, StepForce
from quadmanip_gym.sim.robot import Robot
from quadmanip_gym.terrain import Terrain


class World(NamedTuple):
    """Where a run happens besides the paper's ideal: the plant between controller and simulator (None: the ideal
    one) and the ground (None: the flat floor)."""

    plant: PlantParams | None = None
    terrain: Terrain | None = None


def simulate(
    robot: Robot,
    params: ControllerParams,
    run: PaperRun,
    settle: float,
    progress: Callable[[int], None] | None = None,
    with_force: bool = True,
    warmup: float = 0.0,
    world: World | None = None,
) -> tuple[np.ndarray, ClosedLoop, np.ndarray]:
    """Run one experiment (stance, or trot if the run has a gait) in `world` (None: the ideal plant on the flat
    floor); returns (table, the loop at the end, per-tick controller timings [us]). `with_force=False` runs the same
    experiment without the push."""
    world = world or World()
    loop = ClosedLoop(robot, params, run.impedance(), settle=settle, gait=run.gait, warmup=warmup, plant=world.plant,
                      terrain=world.terrain)
    loop.reset()
    ticks = round(run.duration / params.control_period)
    table = np.empty((ticks, len(CSV_COLUMNS)))
    timings = np.empty((ticks, 4))

    def on_tick(k: int, rec) -> None:
        c = rec.control
        table[k] = (rec.t, *rec.push, *rec.base, *rec.base_ref, *rec.ee, *rec.ee_ref,
                    *c.base_force_desired, *c.base_force_applied, *rec.ee_force)
        timings[k] = c.timing

    done = loop.run(ticks, run.force if with_force else None, on_tick, progress)
    return table[:done], loop, timings[:done]


def run_metrics(
    run_id: str, run: PaperRun, table: np.ndarray, loop: ClosedLoop, timings: np.ndarray, twin: np.ndarray | None = None
) -> RunResult:
    """Metrics of one finished run (and of its no-force twin, for a trot)."""
    result = RunResult(run_id, run, table, {}, loop.events.as_dict(), twin)
    t = result.column("t")
    m = {
        "base": metrics.axis_errors(result.block("base"), result.block("base_ref")),
        "ee": metrics.axis_errors(result.block("ee"), result.block("ee_ref")),
        # every axis and the 3D error, normalised by the template's peak displacement magnitude
        "rendering": {part: metrics.rendering_errors(result.block(part), result.block(f"{part}_ref"))
                      for part in ("base", "ee")},
        "base_force": metrics.force_tracking(result.block("fb_des"), result.block("fb_app")),
        "stance_slip_mm": float(1e3 * np.max(np.linalg.norm(loop.slip[:, :2], axis=1))),
        "foot_travel_mm": float(1e3 * np.max(np.linalg.norm((loop.controller.dyn.contact_points - loop.feet_at_start)[:, :2], axis=1))),
        "controller_tick_us": {"median": float(np.median(timings.sum(1))), "p99": float(np.percentile(timings.sum(1), 99))},
        "energy": loop.energy(),
    }
    if twin is not None:
        n = min(len(table), len(twin))
        m["gait_subtracted"] = {
            "base": metrics.axis_errors(result.gait_subtracted("base"), result.block("base_ref")[:n]),
            "ee": metrics.axis_errors(result.gait_subtracted("ee"), result.block("ee_ref")[:n]),
        }
    if isinstance(run.force, StepForce):
        force = np.asarray(run.force.direction) * run.force.magnitude
        base_ss, ee_ss = loop.templates["commanded"].steady_state(force)
        m["steady_state"] = {
            "base": metrics.steady_state(t, result.block("base"), base_ss),
            "ee": metrics.steady_state(t, result.block("ee"), ee_ss),
        }
    result.metrics = m
    return result


def run_experiments(
    robot: Robot, params: ControllerParams, config: PaperConfig, run_ids: list[str], progress=None,
    plant: PlantParams | None = None, terrain: Terrain | None = None,
) -> list[RunResult]:
    """Simulate and evaluate the runs in order (through `plant`, None: ideal; on `terrain`, None: flat);
    `progress(ticks)` as they advance."""
    results = []
    for rid in run_ids:
        run = config.runs[rid]
        world = World(plant, terrain)
        table, loop, timings = simulate(robot, params, run, config.settle, progress, warmup=config.trot_warmup,
                                        world=world)
        twin = None
        if run.gait is not None:  # the gait-subtracted variant needs the same trot without the push
            twin = simulate(robot, params, run, config.settle, progress, with_force=False, warmup=config.trot_warmup,
                            world=world)[0]
        results.append(run_metrics(rid, run, table, loop, timings, twin))
    return results


def params_json(run: PaperRun) -> dict:
    (mb, kb, db), (me, ke, de) = run.base, run.ee
    gait = run.gait
    return {"Mb": mb, "Kb": kb, "Db": db, "Me": me, "Ke": ke, "De": de,
            "df": gait.duty_factor if gait else None, "fs": gait.step_frequency if gait else None,
            "force": run.force.model_dump()}


def write_outputs(results: list[RunResult], out: Path) -> dict:
    """CSV per run, metrics.json, figures, Bode plot and summary.md; returns the metrics document."""
    from quadmanip_gym.experiments import plots

    (out / "runs").mkdir(parents=True, exist_ok=True)
    doc = {"runs": {}}
    for r in results:
        for suffix, table in (("", r.table), ("-noforce", r.twin)):
            if table is not None:
                np.savetxt(out / "runs" / f"{r.run_id}{suffix}.csv", table, delimiter=",",
                           header=",".join(CSV_COLUMNS), comments="", fmt="%.9g")
        doc["runs"][r.run_id] = {"params": params_json(r.run), "metrics": r.metrics, "events": r.events}
    (out / "metrics.json").write_text(json.dumps(doc, indent=2))
    figures = plots.paper_figures(results, out)
    chirps = [r for r in results if isinstance(r.run.force, ChirpForce)]
    if chirps:
        figures.append(plots.bode(chirps, out / "bode.png"))
    (out / "summary.md").write_text(summary(results, figures))
    return doc
