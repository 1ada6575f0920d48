"""`quadmanip bench`: controller tick time, its breakdown, the naive baseline and the real-time factor.

One 10 s stance run with a 50 N step at the EE (and a 10 s trot in place for the
trot real-time factor). Every tick's stage times are
recorded; every 10th QP is copied, and after the run the same QPs are solved the
naive way (fresh one-sided matrices and `qpsolvers.solve_qp(..., solver="piqp")`
per tick), so the baseline is measured on this machine, in this run, on the
same problems. Figures are printed; nothing here is a pass/fail test.
"""

from __future__ import annotations

import os
import platform
import time

import numpy as np

from controllers.gait import PAPER_GAITS, GaitParams
from controllers.params import ControllerParams, ImpedanceParams
from controllers.state import INDEX
from quadmanip_gym.closed_loop import ClosedLoop
from quadmanip_gym.robot import Robot
from quadmanip_gym.scenarios import StepForce

STAGES = ("dynamics", "assembly", "solve", "torques")


def naive_solve(problem) -> tuple[np.ndarray | None, float]:
    """The baseline: build fresh one-sided matrices and call qpsolvers' generic PIQP path; (x, time us)."""
    import qpsolvers

    start = time.perf_counter()
    upper, lower = np.isfinite(problem.g_hi), np.isfinite(problem.g_lo)
    G = np.vstack([problem.G[upper], -problem.G[lower]])
    h = np.concatenate([problem.g_hi[upper], -problem.g_lo[lower]])
    x = qpsolvers.solve_qp(
        problem.H.copy(), problem.c.copy(), G, h, problem.A.copy(), problem.b.copy(),
        problem.x_lo.copy(), problem.x_hi.copy(), solver="piqp",
    )
    return x, (time.perf_counter() - start) * 1e6


def _stats(values: np.ndarray) -> dict[str, float]:
    return {"median": float(np.median(values)), "p99": float(np.percentile(values, 99)), "max": float(np.max(values))}


def run_stance_benchmark(
    robot: Robot, params: ControllerParams, duration: float = 10.0, sample_every: int = 10, progress=None
) -> dict:
    """The figures of `quadmanip bench` as a dict (see the module docstring)."""
    load_before = os.getloadavg()[0]  # other work on the machine moves every figure here
    impedance = ImpedanceParams.paper_nominal()
    loop = ClosedLoop(robot, params, impedance)
    loop.reset()
    step = StepForce(magnitude=50.0, direction=(1, 0, 0), onset=0.2)
    ticks = round(duration / params.control_period)
    timings = np.empty((ticks, 4))
    sampled, ours = [], []
    start = time.perf_counter()
    for k in range(ticks):
        rec = loop.tick(step.force(loop.time))
        timings[k] = rec.control.timing
        if k % sample_every == 0:
            sampled.append(loop.controller.problem.copy())
            ours.append(rec.control.solve.x)
        if progress is not None and k % 100 == 99:
            progress(100)
    wall = time.perf_counter() - start

    # Compare what matters physically: the joint torques (the torque rows of G are the last 19), since
    # the split of the weight among four feet is set only by the tiny force regularisation.
    naive_times, disagreement = [], 0.0
    torque_rows = slice(-(INDEX.nv - 6), None)
    for problem, x_ours in zip(sampled, ours):
        x, us = naive_solve(problem)
        naive_times.append(us)
        if x is not None and x_ours is not None:
            delta = problem.G[torque_rows] @ (x - x_ours)
            disagreement = max(disagreement, float(np.max(np.abs(delta))))
    rtf_trot, trot_events = trot_real_time_factor(robot, params, impedance, duration, progress)
    tick = timings.sum(axis=1)
    non_solve = np.median(timings[:, [0, 1, 3]].sum(axis=1))
    naive_tick = float(non_solve + np.median(naive_times))
    return {
        "tick_us": _stats(tick),
        "breakdown_us": {name: float(np.median(timings[:, i])) for i, name in enumerate(STAGES)},
        "naive_tick_us": naive_tick,
        "naive_solve_us": _stats(np.array(naive_times)),
        "speedup_vs_naive": naive_tick / float(np.median(tick)),
        "naive_max_torque_difference_nm": disagreement,
        "rtf": {"stance": duration / wall, "trot": rtf_trot},
        "solver": params.solver,
        "qp_size": {"variables": int(loop.controller.problem.c.size), "equalities": int(loop.controller.problem.b.size),
                    "inequalities": int(loop.controller.problem.g_lo.size)},
        "events": loop.events.as_dict(),
        "trot_events": trot_events,
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "processor": platform.machine(),
                    "load_average_1min": load_before},
        "duration_s": duration,
    }


def trot_real_time_factor(robot, params, impedance, duration: float, progress=None) -> tuple[float, dict]:
    """Simulated / wall time of the closed loop trotting in place (GP2) with a 50 N step after 1 s, and
    the run's events (speed-limit ticks and energy among them)."""
    df, fs = PAPER_GAITS["gp2"]
    loop = ClosedLoop(robot, params, impedance, gait=GaitParams(duty_factor=df, step_frequency=fs))
    loop.reset()
    step = StepForce(magnitude=50.0, direction=(1, 0, 0), onset=1.0)
    ticks = round(duration / params.control_period)
    start = time.perf_counter()
    for k in range(ticks):
        loop.tick(step.force(loop.time))
        if progress is not None and k % 100 == 99:
            progress(100)
    return duration / (time.perf_counter() - start), loop.events.as_dict()


def env_throughput(duration: float = 5.0, tmp_dir: str | None = None) -> dict:
    """Env steps per second and real-time factor through `env.step` (Stance, zero actions), Rerun off and saving.

    The bare closed loop is timed interleaved with the env, step by step on the same loop and state
    (one env step, then as many bare ticks), so that machine noise hits both alike; the overheads
    are medians over those pairs of the env's wall time over the bare loop's (one slow moment of
    the machine then moves one pair, not the figure).
    """
    import tempfile

    import gymnasium as gym

    import quadmanip_gym  # noqa: F401  (registers the ids)

    out, ratios = {}, {}
    with tempfile.TemporaryDirectory(dir=tmp_dir) as tmp:
        for name, rerun in (("rerun_off", None), ("rerun_save", f"save:{tmp}/bench.rrd")):
            env = gym.make("QuadManip-Stance-v0", rerun=rerun, episode_duration=2 * duration + 1.0)
            env.reset(seed=0)
            action = np.zeros(env.action_space.shape)
            env.step(action)  # the first step runs Gymnasium's one-off passive checks
            loop, force = env.unwrapped.loop, env.unwrapped.force_profile
            env_walls, bare_walls = [], []
            simulated = 0.0
            while simulated < duration - 1e-9:
                start = time.perf_counter()
                _, _, terminated, truncated, info = env.step(action)
                env_walls.append(time.perf_counter() - start)
                simulated += info["segment_seconds"]
                ticks = round(info["segment_seconds"] / loop.params.control_period)
                start = time.perf_counter()
                for _ in range(ticks):
                    loop.tick(force.force(loop.time))
                bare_walls.append(time.perf_counter() - start)
                if terminated or truncated:
                    break
            env.close()
            ratios[name] = float(np.median(np.array(env_walls) / np.array(bare_walls)))
            out[name] = {"env_steps_per_s": len(env_walls) / sum(env_walls), "rtf": simulated / sum(env_walls),
                         "bare_loop_rtf": simulated / sum(bare_walls), "pairs": len(env_walls)}
    out["bare_loop_rtf"] = out["rerun_off"]["bare_loop_rtf"]
    out["env_overhead"] = ratios["rerun_off"] - 1.0  # median over pairs
    out["rerun_save_overhead"] = ratios["rerun_save"] / ratios["rerun_off"] - 1.0
    return out


def report(figures: dict) -> str:
    """Human-readable lines of the benchmark figures."""
    t, b = figures["tick_us"], figures["breakdown_us"]
    lines = [
        f"controller tick [us]: median {t['median']:.0f}, p99 {t['p99']:.0f}, max {t['max']:.0f}"
        f"   (targets: median <= 200, p99 <= 500)",
        "breakdown (median us): " + ", ".join(f"{k} {v:.0f}" for k, v in b.items()),
        f"naive path (fresh matrices + qpsolvers.solve_qp piqp) [us/tick]: {figures['naive_tick_us']:.0f}"
        f"  -> speedup {figures['speedup_vs_naive']:.2f}x   (target >= 2x)",
        f"  naive and ours give the same torques to {figures['naive_max_torque_difference_nm']:.1e} N m",
    ]
    lines += [f"real-time factor {k}: {v:.2f}   (target >= 3)" for k, v in figures["rtf"].items()]
    env = figures.get("env")
    if env:
        lines.append(
            f"env.step (Stance): {env['rerun_off']['env_steps_per_s']:.2f} steps/s, RTF {env['rerun_off']['rtf']:.2f}; "
            f"bare loop RTF {env['bare_loop_rtf']:.2f} -> env overhead {100 * env['env_overhead']:+.1f} % (target < 10 %)"
        )
        lines.append(f"  with Rerun saving: RTF {env['rerun_save']['rtf']:.2f} -> {100 * env['rerun_save_overhead']:+.1f} %"
                     f" (target < 25 %)")
    lines.append(f"solver {figures['solver']}, QP {figures['qp_size']}")
    for name in ("events", "trot_events"):
        e = figures[name]
        lines.append(f"{name.replace('_', ' ')}: falls {int(e['fell'])}, QP failures {e['qp_failures']}, ticks over a "
                     f"speed limit {e['velocity_limit_hits']}, peak qd/qd_max legs {e['peak_speed_ratio']['legs']:.2f} "
                     f"arm {max(e['peak_speed_ratio']['arm']):.2f}, energy {e['energy_J']['total']:.0f} J")
    m = figures["machine"]
    lines.append(f"machine: {m['cpus']} CPUs, 1-min load average {m['load_average_1min']:.2f} before the run "
                 "(timings are comparable only on a quiet machine, load well below the CPU count)")
    return "\n".join(lines)
