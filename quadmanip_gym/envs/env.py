"""Gymnasium environments: the QP controller is the low-level policy, the agent tunes it per segment.

Each episode a user asks for a template, the *spec*: base (M_b, K_b, zeta_b) and EE (M_e, K_e,
zeta_e), sampled over `configs/envs.yaml`'s ranges or pinned by `reset(options=...)`. The agent
commands gains as scales of the spec (and, in trot, the gait); the reward compares the robot with
the spec's template, whatever it commanded (`quadmanip_gym.envs.reward`).

One env step is one control segment: a fixed window in stance (`segment_duration`), one gait
cycle (1 / fs) in trot. Inside it the whole-body controller runs at 1 kHz in MuJoCo.

Action (Box [-1, 1]^n, `quadmanip_gym.envs.layout.action_names`): the six gain scales
(commanded / spec; zero = the spec), trot only duty factor and step frequency (zero = the gait
box's centre). Every point of the box is safe (`quadmanip safety`). Observation: `quadmanip_gym.envs.layout.OBSERVATION` (`describe()` lists it).

The commanded EE gains are raised where the push would ask the arm for more than the spec's caps
allow (`sampling.clamp_to_renderable`; `info["clamped"]` names them).

reset(options=...) keys: "spec" (any of the six gains), "force" (a force profile's own fields,
e.g. {"kind": "step", "magnitude": 40, "direction": [0, 1, 0], "onset": 1.0}), "command" ([vx,
vy] m/s, trot), "plant" (any ranged value of the robot's plant, e.g. {"sensor": {"delay_ms": 3}},
or a "sensor_fault"), "terrain" (quadmanip_gym.terrain, e.g. {"kind": "slope", "angle_deg": 10}; the env's
`terrain` otherwise: flat, a spec, or random per episode). The plant (`plant`: ideal | realistic | random, per episode) stands between the
controller and MuJoCo; the reward reads the truth. `info` of reset: the spec, the force profile, the
command, the plant and the terrain; of step: every
reward term, the errors against the spec (dimensionless and per axis in mm) and against the
commanded template, the commanded deviation from the spec, and the actuators' figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from controllers.gait import PAPER_GAITS, GaitParams
from controllers.params import ControllerParams
from quadmanip_gym.config import EnvConfig
from quadmanip_gym.envs import reward
from quadmanip_gym.envs.episode import Counters, Episode, observe, score
from quadmanip_gym.envs.layout import GAIN_ACTIONS, OBSERVATION, action_names, to_physical
from quadmanip_gym.envs.sampling import (
    check_options,
    clamp_gait,
    clamp_to_renderable,
    impedance,
    sample_command,
    sample_force,
    sample_plant,
    sample_spec,
)
from quadmanip_gym.sim.closed_loop import ClosedLoop
from quadmanip_gym.sim.plant_params import PlantParams
from quadmanip_gym.sim.robot import Robot
from quadmanip_gym.sim.simulation import SimulationDiverged
from quadmanip_gym.terrain import Flat, Terrain, drawn_per_episode, sample_terrain
from quadmanip_gym.viz.rendering import RENDER_MODES, EnvRenderer, markers

PAPER_SPEC = {"base_mass": 92.0, "base_stiffness": 1000.0, "base_damping_ratio": 1.0,
              "ee_mass": 4.0, "ee_stiffness": 500.0, "ee_damping_ratio": 1.0}  # HyQ + Gen3's, before the first reset


@dataclass(frozen=True)
class EnvSetup:
    """What an env is made of, typed (`make_env` reads it from the configs): its id, its config, the robot, the
    controller's settings, the plant profile it starts from and the ranges it draws plants in."""

    env_id: str
    config: EnvConfig
    robot: Robot
    params: ControllerParams
    plant_profile: PlantParams
    plant_ranges: dict[str, tuple[float, float]]


class QuadManipEnv(gym.Env):
    """A quadrupedal manipulator (HyQ + Gen3 by default) under the whole-body impedance controller; the agent
    chooses gains (and gait).

    Args:
        setup: what the env is made of (`make_env` builds it from the configs).
        render_mode: None, "rgb_array" (a frame of the current state, headless via EGL), "rgb_array_list"
            (every frame since the last render(), `render_fps` per simulated second) or "human" (MuJoCo's
            viewer, synced at `render_fps`; needs a display). Frames carry markers (`quadmanip_gym.viz.rendering`).
        render_fps: frames per simulated second (rgb_array_list, human); also `metadata["render_fps"]`.
        render_realtime: human mode paces the run to real time (False: as fast as it goes).
        rerun: None, "spawn", "connect" / "connect:URL", or "save:PATH.rrd": stream to Rerun.
        rerun_every: with `rerun`, stream every this many episodes (1: all; a 4 s episode writes ~1.5 MB).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 30}

    def __init__(self, setup: EnvSetup, render_mode: str | None = None, rerun: str | None = None,
                 render_fps: float = 30.0, render_realtime: bool = True, rerun_every: int = 1):
        env_id = setup.env_id
        if render_mode not in (None, *RENDER_MODES):
            raise ValueError(f"{env_id}: render_mode {render_mode!r} is not one of None, "
                             f"{', '.join(map(repr, RENDER_MODES))}")
        self.env_id = env_id
        self.cfg = setup.config
        self.render_mode = render_mode
        self.trot = self.cfg.mode == "trot"
        robot = setup.robot
        self.robot_name = robot.config.name
        # The paper's nominal spec on this robot (its base mass scaled as the robot's config says).
        self.paper_spec = PAPER_SPEC | {"base_mass": PAPER_SPEC["base_mass"] * robot.config.template.base_mass_scale}
        self.params = setup.params
        self.dt = self.params.control_period
        self._plant_profile = setup.plant_profile
        self._plant_ranges = setup.plant_ranges
        self._names = action_names(self.trot)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(len(self._names),), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(OBSERVATION.size,), dtype=np.float32)
        self._robot, self._render_args = robot, (render_mode, render_fps, render_realtime)
        self.terrain, self._renderer = None, None  # the loop's terrain and renderer (`_use_terrain`)
        self._use_terrain(Flat() if drawn_per_episode(self.cfg.terrain) else self.cfg.terrain)
        self.metadata = {**self.metadata, "render_fps": self._renderer.fps}
        self._logger = None
        if rerun:
            from quadmanip_gym.viz.rerun_log import RerunLogger

            self._logger = RerunLogger(robot, rerun, app_id=env_id, episodes_every=rerun_every)
        self.spec_gains = dict(self.paper_spec)  # this episode's spec (`spec` is Gymnasium's EnvSpec)
        self._episode = None  # set by reset

    def _use_terrain(self, terrain: Terrain) -> None:
        """The loop (and its renderer) on this terrain, rebuilt only when the terrain changes."""
        if self.terrain == terrain:
            return
        if self._renderer is not None:
            self._renderer.close()
        self.terrain = terrain
        gait = _paper_gait("gp2") if self.trot else None
        self.loop = ClosedLoop(self._robot, self.params, impedance(self.paper_spec), settle=self.cfg.settle,
                               gait=gait, warmup=self.cfg.trot_warmup, terrain=terrain)
        mode, fps, realtime = self._render_args
        self._renderer = EnvRenderer(self.loop.sim, mode, fps=fps, realtime=realtime)

    # ----- mapping between actions and gains -----

    def physical(self, action: np.ndarray) -> dict[str, float]:
        """The commanded parameters of an action in [-1, 1]: each gain scale and its gain (scale x spec), the gait."""
        out = {}
        for name, a in zip(self._names, action):
            out[name] = to_physical(self.cfg.actions, name, float(a))
            if name in GAIN_ACTIONS:
                key = name.removesuffix("_scale")
                out[key] = self.spec_gains[key] * out[name]
        return out

    @property
    def renderer(self) -> EnvRenderer:
        """The env's renderer (frames, the viewer, the real-time factor of human mode)."""
        return self._renderer

    @property
    def force_profile(self):
        """This episode's push (a force profile of `quadmanip_gym.sim.pushes`)."""
        if self._episode is None:
            raise RuntimeError(f"{self.env_id}: no episode yet; call reset() first")
        return self._episode.force

    # ----- Gymnasium API -----

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng, cfg = self.np_random, self.cfg
        pinned = check_options(options, cfg, self.env_id, self._plant_ranges)
        plant, plant_seed = sample_plant(rng, self._plant_profile, self._plant_ranges, cfg.plant == "random",
                                         pinned.get("plant", {}))
        self.spec_gains = sample_spec(rng, cfg) | pinned.get("spec", {})
        force = pinned["force"] if "force" in pinned else sample_force(rng, cfg, self.spec_gains)
        command = sample_command(rng, cfg) if self.trot else np.zeros(2)
        command = pinned.get("command", command)
        # Drawn last, so that a flat env's draws are what they were before terrain existed.
        drawn = sample_terrain(rng, cfg.terrain_share, cfg.terrain) if drawn_per_episode(cfg.terrain) else None
        self._use_terrain(pinned.get("terrain") or drawn or cfg.terrain)
        self.loop.set_plant(plant, plant_seed)  # (on the terrain's loop)
        if self.trot:
            self.loop.set_command(command)
            self.loop.gait_params = _paper_gait("gp2")
        gains = impedance(self.spec_gains)
        self.loop.set_impedance(gains)
        self._episode = Episode(self.spec_gains, gains, force, command, self.loop, self.cfg, len(self._names))
        self.loop.reset()
        noise = cfg.initial_velocity_noise
        if noise > 0:
            self.loop.sim.kick(rng.uniform(-noise, noise, self.loop.sim.model.nv))
        if self._logger is not None:
            self._logger.new_episode(self.loop.sim.ground)
        if self.render_mode is not None:
            zero = np.zeros(3)
            self._renderer.restart(self.loop.time, markers(self.loop.sim, force.force(self.loop.time), zero, zero))
        return self._observation(), {"robot": self.robot_name, "spec": dict(self.spec_gains), "force_profile": force.model_dump(),
                                     "command_velocity": command.tolist(), "plant": plant.model_dump(),
                                     "terrain": self.terrain.model_dump(), "error_scale_m": list(self._episode.scale)}

    def step(self, action):
        if self._episode is None:
            raise RuntimeError(f"{self.env_id}: call reset() before step()")
        action, clipped = self._check_action(action)
        values, ticks, clamped = self._apply(action)
        before = Counters(self.loop)
        rows, reason = self._run_segment(ticks, before)
        info = score(rows, reason, before, self.loop, self.cfg, self._episode, values, clipped)
        info |= {"clamped": clamped}
        terminated = bool(reason)
        truncated = (not terminated) and self.loop.time >= self.cfg.episode_duration - 1e-9
        return self._observation(), info["reward"], terminated, truncated, info

    # ----- the stages of a step -----

    def _check_action(self, action) -> tuple[np.ndarray, bool]:
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != self.action_space.shape:
            raise ValueError(f"{self.env_id}: action has shape {a.shape}, expected {self.action_space.shape}")
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"{self.env_id}: action entry {i} ({self._names[i]}) is {a[i]}; actions must be finite, "
                             f"in [-1, 1]")
        clipped = np.clip(a, -1.0, 1.0)
        return clipped, bool(np.any(clipped != a))

    def _apply(self, action: np.ndarray) -> tuple[dict[str, float], int, list[str]]:
        """Command the action's gains (and gait), the EE's clamped to what the push may ask of the arm;
        the commanded values, the segment's length in ticks and the names of the clamped gains.

        The last segment ends at the episode's duration (a trot's last cycle cut short): every episode covers the
        same time whatever its gait. Uncut, +0.006 Hz on GP4's 1.8 Hz added a 10th cycle to 5 s: the episode 6 %
        longer, its cost 9 % higher, a sawtooth in the step frequency with no better robot (NOTES.md, session 24)."""
        self._episode.action = action
        values, clamped = self.physical(action), []
        if self.cfg.shield:
            values, clamped = clamp_to_renderable(self.cfg, values, self._episode.magnitude)
        values, clamped_gait = clamp_gait(self.cfg, values)
        clamped += clamped_gait
        self.loop.set_impedance(impedance(values))
        duration = self.cfg.segment_duration
        if self.trot:
            gait = GaitParams(duty_factor=values["duty_factor"], step_frequency=values["step_frequency"])
            self.loop.gait.set_params(gait, self.loop.time)
            duration = 1.0 / gait.step_frequency
        left = round((self.cfg.episode_duration - self.loop.time) / self.dt)
        return values, max(1, min(round(duration / self.dt), left)), clamped

    def _run_segment(self, ticks: int, before: Counters) -> tuple[np.ndarray, str]:
        """Run the loop for `ticks` (or until a fall or a divergence): per tick a row (reward.N_COLUMNS)."""
        ep, loop, renderer, logger = self._episode, self.loop, self._renderer, self._logger
        rows = np.empty((ticks, reward.N_COLUMNS))
        filled = 0

        def on_tick(k: int, rec) -> None:
            nonlocal filled
            spec, sensed = rec.templates[ep.spec_row], rec.templates[ep.sensed_row]  # at t_k
            spec_base, spec_ee = spec[:, 0], spec[:, 1]
            rows[k] = np.concatenate((rec.base, rec.ee, rec.base_ref, rec.ee_ref, spec_base, spec_ee, rec.ee_force,
                                      rec.base_seen, rec.ee_seen, sensed[:, 0], sensed[:, 1]))
            ep.last_record, filled = rec, k + 1
            frame_due = renderer.mode is not None and renderer.due(loop.time)
            if frame_due or logger is not None:
                # Markers and Rerun's targets are the *spec's* template, the one the reward measures against.
                offsets = (spec_base - rec.base, spec_ee - rec.ee)
                if frame_due:
                    renderer.capture(loop.time, markers(loop.sim, ep.force.force(rec.t), *offsets))
                if logger is not None:
                    logger.log_tick(loop, rec, offsets)

        reason = ""
        try:
            loop.run(ticks, ep.force, on_tick)
        except SimulationDiverged as err:
            reason = f"simulator divergence: {err}"
        if not reason and loop.events.fell:
            reason = f"fall: {loop.events.fall_reason}"
        held = loop.events.held_torques - before.held
        if not reason and held > self.cfg.max_failures_per_segment:
            reason = f"repeated QP failure: {held} ticks held the previous torques in one segment"
        return rows[:filled], reason

    def _observation(self) -> np.ndarray:
        return observe(self._episode, self.loop, self.spec_gains, self.trot, self.cfg.episode_duration)

    def set_rng(self, generator: np.random.Generator) -> None:
        """Continue from a saved random stream (resuming training)."""
        self.np_random = generator  # Gymnasium's public setter

    def render(self):
        return self._renderer.render()

    def close(self):
        self._renderer.close()
        if self._logger is not None:
            self._logger.close()
            self._logger = None


def _paper_gait(name: str) -> GaitParams:
    df, fs = PAPER_GAITS[name]
    return GaitParams(duty_factor=df, step_frequency=fs)
