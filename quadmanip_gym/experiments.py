"""The paper's experiments: definitions (configs/paper.yaml), closed-loop runs, metrics and files.

`quadmanip reproduce` calls `reproduce`, which writes for each run
`runs/<run-id>.csv` (one row per control tick), `metrics.json`, one PNG per paper
figure, a Bode plot from the chirps, and `summary.md`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Callable

import numpy as np
from pydantic import Field

from controllers.gait import PAPER_GAITS, GaitParams
from controllers.params import ControllerParams, ImpedanceParams, Strict
from quadmanip_gym import metrics
from quadmanip_gym.metrics import AXES
from quadmanip_gym.campaign import run_jobs
from quadmanip_gym.closed_loop import ClosedLoop
from quadmanip_gym.config import UserError
from quadmanip_gym.robot import Robot
from quadmanip_gym.scenarios import ChirpForce, ForceProfile, StepForce

PositiveFinite = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Gains = tuple[PositiveFinite, PositiveFinite, PositiveFinite]  # (mass kg, stiffness N/m, damping N s/m)

CSV_COLUMNS = (
    ["t"]
    + [f"{name}_{a}" for name in ("fe", "base", "base_ref", "ee", "ee_ref", "fb_des", "fb_app") for a in "xyz"]
)

# Figures made from the runs of others: fig4 is the EE side of the fig3 chirps, fig8 the base force of fig6-7.
FIGURE_SOURCES = {"fig4": ("fig3",), "fig8": ("fig6", "fig7")}


class PaperRun(Strict):
    """One experiment: the template's gains, the EE force, the logged duration."""

    figure: str
    base: Gains = Field(description="(M_b kg, K_b N/m, D_b N s/m), the same on every axis")
    ee: Gains = Field(description="(M_e kg, K_e N/m, D_e N s/m)")
    force: ForceProfile
    duration: PositiveFinite = Field(description="[s] logged after the settle")
    gait: GaitParams | None = Field(None, description="trot while the force acts (None: stance)")

    def impedance(self) -> ImpedanceParams:
        (mb, kb, db), (me, ke, de) = self.base, self.ee
        return ImpedanceParams(
            base_mass=mb, base_stiffness=kb, base_damping=db, ee_mass=me, ee_stiffness=ke, ee_damping=de
        )


class PaperConfig(Strict):
    settle: Annotated[float, Field(ge=0, le=5)]
    trot_warmup: Annotated[float, Field(ge=0, le=10, description="[s] of trot before t = 0")] = 0.0
    runs: dict[str, PaperRun]


def select_runs(config: PaperConfig, ids: list[str]) -> list[str]:
    """Run ids for figure ids (fig2), run ids (fig2-low) or nothing (all), in config order."""
    if not ids:
        return list(config.runs)
    wanted: list[str] = []
    figures = {r.figure for r in config.runs.values()}
    for name in ids:
        sources = FIGURE_SOURCES.get(name, (name,))
        if all(f in figures for f in sources):
            wanted += [rid for rid, r in config.runs.items() if r.figure in sources]
        elif name in config.runs:
            wanted.append(name)
        else:
            valid = sorted(figures | set(FIGURE_SOURCES) | set(config.runs))
            raise UserError(f"unknown experiment {name!r}; valid: {', '.join(valid)}")
    return list(dict.fromkeys(wanted))


@dataclass
class RunResult:
    run_id: str
    run: PaperRun
    table: np.ndarray  # (ticks, len(CSV_COLUMNS))
    metrics: dict
    events: dict
    twin: np.ndarray | None = None  # trot only: the same run without the force (same columns)

    def column(self, name: str) -> np.ndarray:
        return self.table[:, CSV_COLUMNS.index(name)]

    def block(self, name: str, table: np.ndarray | None = None) -> np.ndarray:
        """(ticks, 3) of base, base_ref, ee, ee_ref, fe, fb_des or fb_app (of `table`, default the run's)."""
        i = CSV_COLUMNS.index(f"{name}_x")
        return (self.table if table is None else table)[:, i : i + 3]

    def gait_subtracted(self, name: str) -> np.ndarray:
        """Trot: displacement minus the no-force twin's, the force response without the gait's own sway."""
        n = min(len(self.table), len(self.twin))
        return self.block(name)[:n] - self.block(name, self.twin)[:n]


def simulate(
    robot: Robot,
    params: ControllerParams,
    run: PaperRun,
    settle: float,
    progress: Callable[[int], None] | None = None,
    with_force: bool = True,
    warmup: float = 0.0,
) -> tuple[np.ndarray, ClosedLoop, np.ndarray]:
    """Run one experiment (stance, or trot if the run has a gait); returns (table, the loop at the end,
    per-tick controller timings [us]). `with_force=False` runs the same experiment without the push."""
    loop = ClosedLoop(robot, params, run.impedance(), settle=settle, gait=run.gait, warmup=warmup)
    loop.reset()
    ticks = round(run.duration / params.control_period)
    table = np.empty((ticks, len(CSV_COLUMNS)))
    timings = np.empty((ticks, 4))
    no_force = np.zeros(3)
    for k in range(ticks):
        rec = loop.tick(run.force.force(loop.time) if with_force else no_force)
        c = rec.control
        table[k] = (rec.t, *rec.ee_force, *rec.base, *rec.base_ref, *rec.ee, *rec.ee_ref,
                    *c.base_force_desired, *c.base_force_applied)
        timings[k] = c.timing
        if loop.events.fell:
            table, timings = table[: k + 1], timings[: k + 1]
            break
        if progress is not None and k % 100 == 99:
            progress(100)
    return table, loop, timings


def evaluate(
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
        "foot_travel_mm": float(1e3 * np.max(np.linalg.norm((loop.controller.dyn.foot_pos - loop.feet_at_start)[:, :2], axis=1))),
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
        base_ss, ee_ss = loop.template.steady_state(force)
        m["steady_state"] = {
            "base": metrics.steady_state(t, result.block("base"), base_ss),
            "ee": metrics.steady_state(t, result.block("ee"), ee_ss),
        }
    result.metrics = m
    return result


def run_experiments(
    robot: Robot, params: ControllerParams, config: PaperConfig, run_ids: list[str], progress=None
) -> list[RunResult]:
    """Simulate and evaluate the runs in order; `progress(ticks)` is called as they advance."""
    results = []
    for rid in run_ids:
        run = config.runs[rid]
        table, loop, timings = simulate(robot, params, run, config.settle, progress, warmup=config.trot_warmup)
        twin = None
        if run.gait is not None:  # the gait-subtracted variant needs the same trot without the push
            twin = simulate(robot, params, run, config.settle, progress, with_force=False, warmup=config.trot_warmup)[0]
        results.append(evaluate(rid, run, table, loop, timings, twin))
    return results


def params_json(run: PaperRun) -> dict:
    (mb, kb, db), (me, ke, de) = run.base, run.ee
    gait = run.gait
    return {"Mb": mb, "Kb": kb, "Db": db, "Me": me, "Ke": ke, "De": de,
            "df": gait.duty_factor if gait else None, "fs": gait.step_frequency if gait else None,
            "force": run.force.model_dump()}


def write_outputs(results: list[RunResult], out: Path) -> dict:
    """CSV per run, metrics.json, figures, Bode plot and summary.md; returns the metrics document."""
    from quadmanip_gym import plots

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


def _pct(x: float) -> str:
    return "n/a" if x is None or not np.isfinite(x) else f"{100 * x:.2f} %"


def summary(results: list[RunResult], figures: list[Path]) -> str:
    """The error table and the issue's targets, as markdown."""
    lines = [
        "# Impedance rendering: robot vs template",
        "",
        "NRMSE = RMSE / max |reference displacement| along the force axis; steady state over the last 0.5 s.",
        "",
        "| run | force | base NRMSE | EE NRMSE | base peak err [mm] | EE peak err [mm] | base ss err | EE ss err "
        "| slip [mm] | falls | QP failures | torque-limit ticks |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    actuators = [
        "",
        "## Actuators: speed limits and energy",
        "",
        "Peak |qd| / qd_max over the run (HyQ 12 rad/s; Gen3 1.40 rad/s joints 1-4, 1.22 rad/s joints 5-7); "
        "speed-limit ticks: ticks with any joint over its limit in the simulator. Energy: sum of |tau qd| dt "
        "over all joints (no joint gives energy back).",
        "",
        "| run | speed-limit ticks | peak legs | peak arm joints 1-7 | energy legs / arm [J] | mean power [W] |",
        "|---|---|---|---|---|---|",
    ]
    for r in results:
        axis = _force_axis(r.run)
        m, e = r.metrics, r.events
        ss = m.get("steady_state", {})
        ss_b = ss.get("base", {}).get(axis, {}).get("rel_error")
        ss_e = ss.get("ee", {}).get(axis, {}).get("rel_error")
        f = r.run.force
        force = f"step {f.magnitude:g} N" if isinstance(f, StepForce) else f"chirp {f.amplitude:g} N {f.axis}"
        lines.append(
            f"| {r.run_id} | {force} | {_pct(m['base'][axis]['nrmse'])} | {_pct(m['ee'][axis]['nrmse'])} "
            f"| {1e3 * m['base'][axis]['peak_error']:.2f} | {1e3 * m['ee'][axis]['peak_error']:.2f} "
            f"| {_pct(ss_b)} | {_pct(ss_e)} | {m['stance_slip_mm']:.2f} | {int(e['fell'])} | {e['qp_failures']} "
            f"| {e['torque_limit_hits']} |"
        )
        peak, energy = e["peak_speed_ratio"], m["energy"]
        actuators.append(
            f"| {r.run_id} | {e['velocity_limit_hits']} | {peak['legs']:.2f} | {' '.join(f'{x:.2f}' for x in peak['arm'])} "
            f"| {energy['legs_J']:.0f} / {energy['arm_J']:.0f} | {energy['mean_power_W']:.1f} |"
        )
    lines += actuators
    lines += [
        "",
        "## Every axis: robot vs template",
        "",
        "RMSE / peak error [mm] per axis and of the 3D error vector; NRMSE = RMSE / the peak of the template's "
        "displacement magnitude (one scale for all axes).",
        "",
        "| run | base x | base y | base z | base 3D | base 3D NRMSE | EE x | EE y | EE z | EE 3D | EE 3D NRMSE |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        cells = []
        for part in ("base", "ee"):
            errors = r.metrics["rendering"][part]
            cells += [f"{1e3 * errors[a]['rmse']:.1f} / {1e3 * errors[a]['peak_error']:.1f}" for a in (*AXES, "3d")]
            cells.append(_pct(errors["3d"]["nrmse"]))
        lines.append(f"| {r.run_id} | " + " | ".join(cells) + " |")
    trots = [r for r in results if r.run.gait is not None]
    if trots:
        lines += ["", "## Trot: rendering error while trotting in place", ""] + _trot_table(trots)
        lines += ["", "### The paper's findings, checked against these numbers", ""] + _trot_findings(trots)
    lines += ["", "## Targets", ""] + _targets(results)
    lines += ["", "## Figures", ""] + [f"- `{p.name}`" for p in figures]
    return "\n".join(lines) + "\n"


def _trot_table(trots: list[RunResult]) -> list[str]:
    lines = [
        "Raw: robot minus template (the paper's measure). Gait-subtracted: the same run without the push "
        "subtracted first, which removes the gait's own sway.",
        "",
        "| run | M_e [kg] | df | fs [Hz] | base NRMSE raw | EE NRMSE raw | base NRMSE gait-sub. | EE NRMSE gait-sub. "
        "| base force NRMSE (x) | falls | QP failures |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in trots:
        m, g = r.metrics, r.metrics["gait_subtracted"]
        lines.append(
            f"| {r.run_id} | {r.run.ee[0]:g} | {r.run.gait.duty_factor:g} | {r.run.gait.step_frequency:g} "
            f"| {_pct(m['base']['x']['nrmse'])} | {_pct(m['ee']['x']['nrmse'])} | {_pct(g['base']['x']['nrmse'])} "
            f"| {_pct(g['ee']['x']['nrmse'])} | {_pct(m['base_force']['x']['nrmse'])} | {int(r.events['fell'])} "
            f"| {r.events['qp_failures']} |"
        )
    return lines


def _trot_findings(trots: list[RunResult]) -> list[str]:
    """The paper's qualitative claims, decided by the EE NRMSE (raw) of these runs."""
    def ee(r):
        return r.metrics["ee"]["x"]["nrmse"]

    lines = []
    low = [ee(r) for r in trots if r.run.figure == "fig6"]
    high = [ee(r) for r in trots if r.run.figure == "fig7"]
    if low and high:
        holds = np.mean(high) > np.mean(low)
        lines.append(f"- High EE inertia more sensitive to trot: mean EE NRMSE {_pct(np.mean(high))} (10 kg) vs "
                     f"{_pct(np.mean(low))} (0.4 kg): **{'holds' if holds else 'does not hold'}**.")
    for figure in ("fig6", "fig7"):
        runs = [r for r in trots if r.run.figure == figure]
        if len(runs) < 4:
            continue
        by = {(r.run.gait.duty_factor, r.run.gait.step_frequency): ee(r) for r in runs}
        dfs, fss = sorted({k[0] for k in by}), sorted({k[1] for k in by})
        df_effect = np.mean([by[(dfs[1], f)] - by[(dfs[0], f)] for f in fss])  # raising df
        fs_effect = np.mean([by[(d, fss[1])] - by[(d, fss[0])] for d in dfs])  # raising fs
        best = min(runs, key=ee)
        lines.append(
            f"- {figure}: raising df {dfs[0]:g} -> {dfs[1]:g} changes EE NRMSE by {100 * df_effect:+.2f} points, "
            f"raising fs {fss[0]:g} -> {fss[1]:g} by {100 * fs_effect:+.2f} points. Duty factor matters more than "
            f"step frequency: **{'holds' if abs(df_effect) > abs(fs_effect) else 'does not hold'}**. Larger df renders "
            f"better: **{'holds' if df_effect < 0 else 'does not hold'}**. Lower fs renders better: "
            f"**{'holds' if fs_effect > 0 else 'does not hold'}**. Best: {best.run_id} "
            f"(df {best.run.gait.duty_factor:g}, fs {best.run.gait.step_frequency:g}; the paper's best is GP2)."
        )
    return lines


def _force_axis(run: PaperRun) -> str:
    if isinstance(run.force, ChirpForce):
        return run.force.axis
    return "xyz"[int(np.argmax(np.abs(run.force.direction)))]


def _targets(results: list[RunResult]) -> list[str]:
    by_id = {r.run_id: r for r in results}
    checks = []
    for rid in ("fig5-low", "fig5-nominal", "fig5-high"):
        if rid in by_id:
            v = by_id[rid].metrics["ee"]["x"]["nrmse"]
            checks.append((f"{rid}: EE NRMSE {_pct(v)} <= 3 %", v <= 0.03))
    for rid in ("fig2-nominal", "fig2-high"):
        if rid in by_id:
            v = by_id[rid].metrics["base"]["x"]["nrmse"]
            checks.append((f"{rid}: base NRMSE {_pct(v)} <= 5 %", v <= 0.05))
    if "fig2-low" in by_id:
        v = by_id["fig2-low"].metrics["base"]["x"]["nrmse"]
        checks.append((f"fig2-low (4 kg base, the hard case, no target): base NRMSE {_pct(v)}", None))
    for r in results:
        if r.run.figure == "fig6":
            v = r.metrics["ee"]["x"]["nrmse"]
            checks.append((f"{r.run_id}: EE NRMSE while trotting {_pct(v)} <= 15 %", v <= 0.15))
        elif r.run.figure == "fig7":
            checks.append((f"{r.run_id}: EE NRMSE while trotting {_pct(r.metrics['ee']['x']['nrmse'])}", None))
        if r.run.gait is not None:
            after = r.table[-1, 0] - r.run.force.onset
            checks.append((f"{r.run_id}: {after:.1f} s of trot after the step (>= 10 s)", after >= 10.0 - 2e-3))
    for r in results:
        ss = r.metrics.get("steady_state")
        if ss and r.run.gait is None:
            worst = max(abs(ss["base"]["x"]["rel_error"]), abs(ss["ee"]["x"]["rel_error"]))
            checks.append((f"{r.run_id}: steady state within {_pct(worst)} of F/K (<= 3 %)", worst <= 0.03))
    for r in results:
        hits = r.events["velocity_limit_hits"]
        checks.append((f"{r.run_id}: {hits} ticks over a joint speed limit (0)", hits == 0))
    for r in results:
        e, slip = r.events, r.metrics["stance_slip_mm"]
        if r.run.gait is None:  # the slip target is the stance one
            ok = not e["fell"] and e["qp_failures"] == 0 and slip < 5.0
            checks.append((f"{r.run_id}: no fall, {e['qp_failures']} QP failures, slip {slip:.2f} mm < 5 mm", ok))
        else:
            checks.append((f"{r.run_id}: no fall, {e['qp_failures']} QP failures", not e["fell"] and e["qp_failures"] == 0))
            checks.append((f"{r.run_id}: stance feet slid {slip:.1f} mm; a stance foot was off the ground for "
                           f"{e.get('stance_contact_lost', 0)} foot-ticks", None))
    mark = {True: "PASS", False: "FAIL", None: "report"}
    return [f"- {mark[ok]}: {text}" for text, ok in checks]




def robustness(
    robot: Robot,
    params: ControllerParams,
    seeds: int = 5,
    in_place: float = 60.0,
    walking: float = 20.0,
    walk_speed: float = 0.3,
    perturbation: float = 0.1,
    settle: float = 0.5,
    progress=None,
    n_jobs: int = 1,
) -> dict:
    """The trot robustness campaign: every GP and seed, trot in place and walk forward; did it fall?

    Each run starts from the settled stance with a random velocity kick (base linear and angular
    velocity and joint velocities, uniform in +-`perturbation` m/s or rad/s) drawn from its seed.
    Runs are independent: `n_jobs` processes give the same rows; `progress(ticks)` after each run.
    """
    jobs = [(robot, params, gp, seed, mode, duration, speed, perturbation, settle)
            for gp in PAPER_GAITS for seed in range(seeds)
            for mode, duration, speed in (("in_place", in_place, 0.0), ("walk", walking, walk_speed))]
    rows = run_jobs(_robustness_run, jobs, n_jobs, progress, weight=lambda job: round(job[5] / params.control_period))
    return {"runs": rows, "falls": sum(r["fell"] for r in rows), "qp_failures": sum(r["qp_failures"] for r in rows),
            "velocity_limit_hits": sum(r["velocity_limit_hits"] for r in rows)}


def _robustness_run(job) -> dict:
    robot, params, gp, seed, mode, duration, speed, perturbation, settle = job
    df, fs = PAPER_GAITS[gp]
    loop = ClosedLoop(robot, params, ImpedanceParams.paper_nominal(), settle=settle,
                      gait=GaitParams(duty_factor=df, step_frequency=fs), command_velocity=(speed, 0.0))
    loop.reset()
    rng = np.random.default_rng(seed)
    loop.sim.kick(rng.uniform(-perturbation, perturbation, robot.mj_model.nv))
    start = loop.sim.base_position()
    for _ in range(round(duration / params.control_period)):
        loop.tick(np.zeros(3))
        if loop.events.fell:
            break
    travelled = float(loop.sim.base_position()[0] - start[0])
    events = loop.events.as_dict()
    return {
        "gp": gp, "df": df, "fs": fs, "seed": seed, "mode": mode, "duration_s": duration,
        "simulated_s": loop.time, "fell": events["fell"], "fall_reason": events["fall_reason"],
        "qp_failures": events["qp_failures"], "travelled_x_m": travelled, "expected_x_m": speed * loop.time,
        "velocity_limit_hits": events["velocity_limit_hits"], "peak_speed_ratio": events["peak_speed_ratio"],
        "energy": loop.energy(),
    }


def robustness_summary(doc: dict) -> str:
    lines = ["| GP | mode | seeds | falls | QP failures | speed-limit ticks | peak legs / arm qd/qd_max | mean power [W] "
             "| cost of transport | travelled x [m] (expected) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for gp in PAPER_GAITS:
        for mode in ("in_place", "walk"):
            rows = [r for r in doc["runs"] if r["gp"] == gp and r["mode"] == mode]
            if rows:
                cot = [r["energy"]["cost_of_transport"] for r in rows]
                cot_text = "in place" if None in cot else f"{np.mean(cot):.2f}"
                peak_legs = max(r["peak_speed_ratio"]["legs"] for r in rows)
                peak_arm = max(max(r["peak_speed_ratio"]["arm"]) for r in rows)
                lines.append(
                    f"| {gp} | {mode} | {len(rows)} | {sum(r['fell'] for r in rows)} | "
                    f"{sum(r['qp_failures'] for r in rows)} | {sum(r['velocity_limit_hits'] for r in rows)} "
                    f"| {peak_legs:.2f} / {peak_arm:.2f} | {np.mean([r['energy']['mean_power_W'] for r in rows]):.1f} "
                    f"| {cot_text} | {np.mean([r['travelled_x_m'] for r in rows]):.2f} "
                    f"({np.mean([r['expected_x_m'] for r in rows]):.2f}) |"
                )
    lines.append(f"\nTotal: {doc['falls']} falls, {doc['qp_failures']} QP failures, {doc['velocity_limit_hits']} ticks over "
                 f"a joint speed limit in {len(doc['runs'])} runs.")
    return "\n".join(lines)
