"""One env step's bookkeeping: what an episode is about, the loop's counters at a segment's start, and the
segment's score (the reward's terms and every figure `info` reports), measured against the spec's template."""

from __future__ import annotations

import math

import numpy as np

from controllers.params import ImpedanceParams
from quadmanip_gym import metrics
from quadmanip_gym.config import EnvConfig
from quadmanip_gym.envs import reward
from quadmanip_gym.envs.layout import FORCE_SCALE, GROUND_SCALE, OBSERVATION, SPEC_KEYS
from quadmanip_gym.envs.sampling import push_magnitude
from quadmanip_gym.sim.closed_loop import ClosedLoop


class Episode:
    """What one episode is about (spec template, push, command) and what the observation carries over."""

    def __init__(self, spec: dict[str, float], gains: ImpedanceParams, force, command: np.ndarray, loop: ClosedLoop,
                 cfg: EnvConfig, n_actions: int):
        self.spec = dict(spec)  # and `gains`, its template
        self.force = force
        self.command = np.asarray(command, dtype=float)
        # The spec's template in the loop's bank, driven by the force that acted, and the same driven by the
        # force the controller used (what the robot knows): their rows in each TickRecord's `templates`.
        loop.templates.set("spec", gains)
        loop.templates.set("spec_sensed", gains, drive="sensed")
        self.spec_row, self.sensed_row = loop.templates.index("spec"), loop.templates.index("spec_sensed")
        self.magnitude = push_magnitude(force)
        self.scale = reward.error_scale(spec, self.magnitude, cfg.reward.scale_floor)
        self.action = np.zeros(n_actions)
        self.force_stats = np.zeros(6)
        self.errors = (0.0, 0.0)
        self.last_record = None


class Counters:
    """The loop's event counters at the start of a segment."""

    def __init__(self, loop: ClosedLoop):
        e = loop.events
        self.qp_failures, self.saturated, self.speed_hits = e.qp_failures, e.torque_limit_hits, e.velocity_limit_hits
        self.energy, self.held = e.energy, e.held_torques
        self.position = loop.sim.base_position()


def score(rows: np.ndarray, reason: str, before: Counters, loop: ClosedLoop, cfg: EnvConfig, ep: Episode,
          values: dict, clipped: bool) -> dict:
    """A segment's `info`: its reward and terms, the errors against the spec and against the commanded
    template, the commanded deviation from the spec, the actuators' figures. `rows` are the segment's
    ticks (reward.N_COLUMNS each); the episode's carried-over figures (force statistics, errors) are updated."""
    events, spec = loop.events, ep.spec
    n = len(rows)
    seconds = n * loop.params.control_period  # rates x duration: an episode's reward does not depend on its steps
    forces = rows[:, reward.FORCE]
    ep.force_stats = np.r_[forces.mean(axis=0), forces.std(axis=0)] if n else np.zeros(6)
    errors = reward.segment_errors(rows, ep.scale)
    ep.errors = errors.seen  # what the observation may carry: the robot's own view
    travel = float(np.linalg.norm((loop.sim.base_position() - before.position)[:2]))
    energy = metrics.energy_figures(events.energy - before.energy, seconds, loop.controller.weight, travel)
    qp_failures = events.qp_failures - before.qp_failures
    saturation = (events.torque_limit_hits - before.saturated) / max(n, 1)
    fell = bool(reason) and not reason.startswith("repeated")  # a diverged simulation is as bad as a fall
    speed_hits = events.velocity_limit_hits - before.speed_hits
    terms = reward.reward_terms(cfg.reward, errors, seconds, energy["energy_J"], fell, qp_failures, saturation,
                                speed_hits)
    deviation = float(np.mean([abs(math.log(values[k] / spec[k])) for k in SPEC_KEYS]))
    return {
        "reward": float(sum(terms.values())),
        "reward_terms": terms,
        "render_error": reward.combined(errors.render, cfg.reward),
        "render_error_base": errors.render[0], "render_error_ee": errors.render[1],
        "track_error": reward.combined(errors.track, cfg.reward),
        "track_error_base": errors.track[0], "track_error_ee": errors.track[1],
        "seen_error": reward.combined(errors.seen, cfg.reward),
        "render_error_mm": errors.render_mm,
        "error_scale_m": list(ep.scale),  # (base, EE) [m]: an error of 1 is this far from the spec's template
        "spec_deviation": deviation,
        "spec": dict(spec),
        "parameters": values,
        "action_clipped": clipped,
        "qp_failures": qp_failures,
        "torque_saturation": saturation,
        "velocity_limit_hits": speed_hits,
        "sensor_faults": dict(events.sensor_faults),  # ticks of failed wrist readings this episode, by kind
        "sensor_fault_reason": events.sensor_fault_reason,
        "energy_J": energy["energy_J"],
        "mechanical_power_W": energy["mean_power_W"],
        "cost_of_transport": energy["cost_of_transport"],
        "fell": fell,
        "termination_reason": reason,
        "simulated_time": loop.time,
        "segment_seconds": seconds,
    }


def observe(ep: Episode, loop: ClosedLoop, spec_gains: dict, trot: bool, episode_duration: float) -> np.ndarray:
    """The env's observation (quadmanip_gym.envs.layout.OBSERVATION) of the episode so far: what the robot can
    measure, from the controller's view."""
    dyn, ref, rec = loop.controller.dyn, loop.controller.anchor, ep.last_record
    v = loop.measured_velocity
    phase = loop.gait.phase(loop.time)[0] if trot and loop.gait is not None else None
    action = np.zeros(8)
    action[: len(ep.action)] = ep.action
    return OBSERVATION.pack(
        spec=np.log10([spec_gains[k] for k in SPEC_KEYS]),
        force_mean=ep.force_stats[:3] / FORCE_SCALE, force_std=ep.force_stats[3:] / FORCE_SCALE,
        base_displacement=10.0 * (dyn.base_pos - ref.base_pos),
        base_velocity=dyn.base_rotation @ v[:3],
        ee_displacement=10.0 * (rec.ee_seen if rec is not None else np.zeros(3)),
        ee_velocity=dyn.ee_jac @ v,
        gait_phase=(0.0, 0.0) if phase is None else (math.sin(2 * math.pi * phase), math.cos(2 * math.pi * phase)),
        stance=np.asarray(loop.stance, dtype=float),
        seen_error=ep.errors,
        action=action,
        command=ep.command,
        time=loop.time / episode_duration,
        ground=(float(loop.reads_ground), *GROUND_SCALE * loop.ground_sense.features()),
    )
