"""Gymnasium environments: the QP controller is the low-level policy, the agent tunes it per segment.

One env step is one control segment: a fixed window in stance (`segment_duration`), one
gait cycle (1 / fs) in trot. Inside it the whole-body controller runs at 1 kHz in MuJoCo.

Action (Box [-1, 1]^n, mapped onto the ranges of `configs/envs.yaml`, log-uniform for
masses, stiffnesses and ratios):
    0 M_b, 1 K_b, 2 zeta_b, 3 M_e / M_e^spec, 4 K_e / K_e^spec, 5 zeta_e  (D = 2 zeta sqrt(M K)),
    trot only: 6 df, 7 fs.
The shipped ranges are centred so that the zero action is the spec's EE gains, the nominal base
(92 kg, 1000 N/m), critical damping and the centre of the gait box (df 0.6, fs 2.0 Hz); the gait
box is the region where the robot trots within its joint speed limits (configs/envs.yaml). Each
episode starts trotting at the paper's GP2 (df 0.65, fs 1.4), which lies inside it.

Observation (Box, 38 entries, the same layout in every env; unused entries are 0):
    0:2   spec: log10 M_e^spec [kg], log10 K_e^spec [N/m]
    2:5   EE force over the last segment, mean [N] / 50
    5:8   EE force over the last segment, standard deviation [N] / 50
    8:11  base displacement from its desired position [m] x 10
    11:14 base velocity [m/s]
    14:17 EE displacement from its desired position [m] x 10
    17:20 EE velocity [m/s]
    20:22 gait phase of leg LF as (sin, cos) (trot)
    22:26 stance flags of legs lf, lh, rf, rh (1 stance)
    26:28 last segment's base and EE rendering errors [mm] / 10
    28:36 the parameters in force, as action values in [-1, 1] (entries 34:36 trot only)
    36:38 commanded planar velocity [m/s] (trot)

Reward = -(w_base base_err + w_ee ee_err + w_spec spec_dev) T - penalties, where the errors are the
segment's RMS distance between robot and template [mm] (the template renders the chosen gains,
driven by the measured force), spec_dev the mean |log| ratio of the chosen M_e, K_e to the spec's,
T the segment's duration [s] (so an episode's reward is a time integral, whatever the step
frequency), and the penalties count a fall, failed QP solves, torque saturation and the
actuators' mechanical work over the segment (w_energy per joule of sum |tau qd| dt: the cost of a
stiff, fast gait). Each term is in `info["reward_terms"]`, and they sum to the reward.
`info` also reports the segment's ticks over a joint speed limit, energy [J], mean mechanical
power [W] and cost of transport (None when the base moved less than 5 cm).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from controllers.gait import PAPER_GAITS, GaitParams
from controllers.params import ControllerParams, ImpedanceParams
from quadmanip_gym import metrics
from quadmanip_gym.closed_loop import ClosedLoop
from quadmanip_gym.config import ConfigError, EnvConfig, load, load_env_config, load_robot_config
from quadmanip_gym.robot import build_robot
from quadmanip_gym.scenarios import ChirpForce, ImpulseForce, RampForce, StepForce
from quadmanip_gym.sim import SimulationDiverged

ACTION_NAMES = ("base_mass", "base_stiffness", "base_damping_ratio", "ee_mass_ratio", "ee_stiffness_ratio", "ee_damping_ratio",
                "duty_factor", "step_frequency")
LOG_SCALED = {"base_mass", "base_stiffness", "ee_mass_ratio", "ee_stiffness_ratio"}
SPEC_RELATIVE = {"ee_mass_ratio": "ee_mass", "ee_stiffness_ratio": "ee_stiffness"}  # ratio to the episode's spec
LAYOUT = "v2-spec-relative"  # observation/action layout id, stored with checkpoints
OBS_SIZE = 38
NOMINAL = {"base_mass": 92.0, "base_stiffness": 1000.0, "base_damping_ratio": 1.0, "ee_damping_ratio": 1.0}


def action_names(cfg: EnvConfig) -> tuple[str, ...]:
    """The action entries of an env config, in order (the gait's two only in trot)."""
    return ACTION_NAMES if cfg.mode == "trot" else ACTION_NAMES[:6]


def action_ranges(cfg: EnvConfig) -> dict[str, list[float]]:
    """The physical range of each action entry of an env config, as checkpoints record it."""
    return {name: [float(x) for x in getattr(cfg.actions, name)] for name in action_names(cfg)}


def to_physical(ranges, name: str, value: float) -> float:
    """An action value in [-1, 1] -> its physical value."""
    low, high = getattr(ranges, name)
    u = 0.5 * (value + 1.0)
    if name in LOG_SCALED:
        return float(low * (high / low) ** u)
    return float(low + (high - low) * u)


def to_action(ranges, name: str, physical: float) -> float:
    """A physical value -> its action value (clipped to [-1, 1])."""
    low, high = getattr(ranges, name)
    if name in LOG_SCALED:
        u = math.log(physical / low) / math.log(high / low) if high > low else 0.5
    else:
        u = (physical - low) / (high - low) if high > low else 0.5
    return float(np.clip(2.0 * u - 1.0, -1.0, 1.0))


class QuadManipEnv(gym.Env):
    """HyQ + Gen3 under the whole-body impedance controller; the agent chooses gains (and gait).

    Args:
        env_id: which section of `configs/envs.yaml` to use.
        render_mode: None, "rgb_array" (headless, EGL) or "human" (MuJoCo's viewer; needs a display).
        rerun: None, "spawn", "connect" / "connect:URL", or "save:PATH.rrd": stream to Rerun.
        config: an EnvConfig, or None for the shipped one; keyword `overrides` replace its keys.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 30}

    def __init__(self, env_id: str = "QuadManip-Stance-v0", render_mode: str | None = None, rerun: str | None = None,
                 config: EnvConfig | None = None, robot_config: str = "robot", controller_config: str = "controller",
                 **overrides):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"{env_id}: render_mode {render_mode!r} is not one of None, 'rgb_array', 'human'")
        self.env_id = env_id
        self.cfg = config if config is not None else load_env_config(env_id, **overrides)
        if config is not None and overrides:
            raise ConfigError(f"{env_id}: pass either config or keyword overrides, not both")
        self.render_mode = render_mode
        self.trot = self.cfg.mode == "trot"
        robot = build_robot(load_robot_config(robot_config))
        self.params = load(ControllerParams, controller_config)
        self.dt = self.params.control_period
        self._names = action_names(self.cfg)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(len(self._names),), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(OBS_SIZE,), dtype=np.float32)
        gait = GaitParams(duty_factor=PAPER_GAITS["gp2"][0], step_frequency=PAPER_GAITS["gp2"][1])
        self._reset_state()
        self.loop = ClosedLoop(robot, self.params, self._gains_from(self._nominal_action(4.0, 500.0)),
                               settle=self.cfg.settle, gait=gait if self.trot else None, warmup=self.cfg.trot_warmup)
        self._renderer = None
        self._viewer = None
        self._logger = None
        if rerun:
            from quadmanip_gym.rerun_log import RerunLogger

            self._logger = RerunLogger(robot, rerun, app_id=env_id)
        self._action = np.zeros(len(self._names))
        self._reset_state()

    # ----- mapping between actions and physical parameters -----

    def physical(self, action: np.ndarray) -> dict[str, float]:
        """Physical parameters of an action (already in [-1, 1]); EE mass and stiffness are the spec's times a ratio."""
        out = {}
        spec = dict(zip(("ee_mass", "ee_stiffness"), self.spec_gains))
        for name, a in zip(self._names, action):
            value = to_physical(self.cfg.actions, name, float(a))
            if name in SPEC_RELATIVE:
                out[name] = value
                name, value = SPEC_RELATIVE[name], spec[SPEC_RELATIVE[name]] * value
            out[name] = value
        return out

    def action_for(self, values: dict[str, float]) -> np.ndarray:
        """The action that asks for these physical parameters (EE mass and stiffness absolute, this episode's spec)."""
        spec = dict(zip(("ee_mass", "ee_stiffness"), self.spec_gains))
        physical = {n: values[SPEC_RELATIVE[n]] / spec[SPEC_RELATIVE[n]] if n in SPEC_RELATIVE else values[n]
                    for n in self._names}
        return np.array([to_action(self.cfg.actions, n, physical[n]) for n in self._names], dtype=np.float32)

    def _nominal_action(self, ee_mass: float, ee_stiffness: float, gp: str = "gp2") -> np.ndarray:
        df, fs = PAPER_GAITS[gp]
        values = dict(NOMINAL, ee_mass=ee_mass, ee_stiffness=ee_stiffness, duty_factor=df, step_frequency=fs)
        return self.action_for(values)

    def _gains_from(self, action: np.ndarray) -> ImpedanceParams:
        v = self.physical(action)
        return ImpedanceParams(
            base_mass=v["base_mass"], base_stiffness=v["base_stiffness"],
            base_damping=2 * v["base_damping_ratio"] * math.sqrt(v["base_mass"] * v["base_stiffness"]),
            ee_mass=v["ee_mass"], ee_stiffness=v["ee_stiffness"],
            ee_damping=2 * v["ee_damping_ratio"] * math.sqrt(v["ee_mass"] * v["ee_stiffness"]),
        )

    # ----- Gymnasium API -----

    def _reset_state(self):
        self.spec_gains = (4.0, 500.0)
        self.command = np.zeros(2)
        self.force_profile = StepForce(magnitude=0.0)
        self._force_stats = np.zeros(6)
        self._errors = np.zeros(2)
        self._last_record = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng, cfg = self.np_random, self.cfg
        self._reset_state()
        self.spec_gains = (self._log_uniform(rng, cfg.spec.ee_mass), self._log_uniform(rng, cfg.spec.ee_stiffness))
        self.force_profile = self._sample_force(rng)
        if self.trot:
            self.command = np.array([rng.uniform(*cfg.command_speed), rng.uniform(*cfg.command_lateral)])
            self.loop.set_command(self.command)
        self._action = self._nominal_action(*self.spec_gains)
        self.loop.set_impedance(self._gains_from(self._action))
        if self.trot:
            df, fs = PAPER_GAITS["gp2"]
            self.loop.gait_params = GaitParams(duty_factor=df, step_frequency=fs)
        self.loop.reset()
        noise = cfg.initial_velocity_noise
        if noise > 0:
            self.loop.sim.kick(rng.uniform(-noise, noise, self.loop.sim.model.nv))
        self._steps = 0
        if self._logger is not None:
            self._logger.new_episode()
        return self._observation(), {"spec": {"ee_mass": self.spec_gains[0], "ee_stiffness": self.spec_gains[1]},
                                     "force_profile": self.force_profile.model_dump(),
                                     "command_velocity": self.command.tolist()}

    def step(self, action):
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != self.action_space.shape:
            raise ValueError(f"{self.env_id}: action has shape {a.shape}, expected {self.action_space.shape}")
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"{self.env_id}: action entry {i} ({self._names[i]}) is {a[i]}; actions must be finite, "
                             f"in [-1, 1]")
        clipped = np.clip(a, -1.0, 1.0)
        was_clipped = bool(np.any(clipped != a))
        self._action = clipped
        self.loop.set_impedance(self._gains_from(clipped))
        values = self.physical(clipped)
        if self.trot:
            gait = GaitParams(duty_factor=values["duty_factor"], step_frequency=values["step_frequency"])
            self.loop.gait.set_params(gait, self.loop.time)
            duration = 1.0 / gait.step_frequency
        else:
            duration = self.cfg.segment_duration
        ticks = max(1, round(duration / self.dt))
        events = self.loop.events
        held_before, failures_before, saturated_before = events.held_torques, events.qp_failures, events.torque_limit_hits
        speed_hits_before, energy_before = events.velocity_limit_hits, events.energy
        position_before = self.loop.sim.base_position()
        # Per tick only a row copy; the segment's statistics are computed once, below.
        rows = np.empty((ticks, 15))  # base, base_ref, ee, ee_ref, measured force
        reason, n = "", 0
        try:
            for n in range(1, ticks + 1):
                rec = self.loop.tick(self.force_profile.force(self.loop.time))
                rows[n - 1] = np.concatenate((rec.base, rec.base_ref, rec.ee, rec.ee_ref, rec.ee_force))
                self._last_record = rec
                if self._logger is not None:
                    self._logger.log_tick(self.loop, rec)
                if self.loop.events.fell:
                    reason = f"fall: {self.loop.events.fall_reason}"
                    break
        except SimulationDiverged as err:
            reason = f"simulator divergence: {err}"
        held = events.held_torques - held_before
        if not reason and held > self.cfg.max_failures_per_segment:
            reason = f"repeated QP failure: {held} ticks held the previous torques in one segment"
        rows = rows[:n]
        forces = rows[:, 12:15]
        self._force_stats = np.r_[forces.mean(axis=0), forces.std(axis=0)] if n else np.zeros(6)
        base_sq = float(np.sum((rows[:, 0:3] - rows[:, 3:6]) ** 2))
        ee_sq = float(np.sum((rows[:, 6:9] - rows[:, 9:12]) ** 2))
        self._errors = 1e3 * np.sqrt(np.array([base_sq, ee_sq]) / max(n, 1))  # [mm]
        w = self.cfg.reward
        spec_dev = 0.5 * (abs(math.log(values["ee_mass"] / self.spec_gains[0]))
                          + abs(math.log(values["ee_stiffness"] / self.spec_gains[1])))
        qp_failures = events.qp_failures - failures_before
        saturation = (events.torque_limit_hits - saturated_before) / max(n, 1)
        seconds = n * self.dt  # rates x duration: an episode's reward does not depend on how many steps it took
        travel = float(np.linalg.norm((self.loop.sim.base_position() - position_before)[:2]))
        energy = metrics.energy_figures(events.energy - energy_before, seconds,
                                        self.loop.controller.weight, travel)
        terms = {
            "base_error": -w.base * float(self._errors[0]) * seconds,
            "ee_error": -w.ee * float(self._errors[1]) * seconds,
            "spec_deviation": -w.spec * spec_dev * seconds,
            "fall": -w.fall * float(events.fell and reason.startswith("fall")),
            "qp_failures": -w.qp_failure * qp_failures,
            "saturation": -w.saturation * saturation,
            "energy": -w.energy * energy["energy_J"],
        }
        if reason.startswith("simulator"):
            terms["fall"] = -w.fall  # a diverged simulation is as bad as a fall
        reward = float(sum(terms.values()))
        terminated = bool(reason)
        truncated = (not terminated) and self.loop.time >= self.cfg.episode_duration - 1e-9
        self._steps += 1
        info = {
            "reward_terms": terms,
            "base_error_mm": float(self._errors[0]),
            "ee_error_mm": float(self._errors[1]),
            "spec_deviation": spec_dev,
            "parameters": values,
            "action_clipped": was_clipped,
            "qp_failures": qp_failures,
            "torque_saturation": saturation,
            "velocity_limit_hits": events.velocity_limit_hits - speed_hits_before,
            "energy_J": energy["energy_J"],
            "mechanical_power_W": energy["mean_power_W"],
            "cost_of_transport": energy["cost_of_transport"],
            "fell": events.fell,
            "termination_reason": reason,
            "simulated_time": self.loop.time,
            "segment_seconds": n * self.dt,
        }
        if self.render_mode == "human":
            self.render()
        return self._observation(), reward, terminated, truncated, info

    def _observation(self) -> np.ndarray:
        obs = np.zeros(OBS_SIZE)
        obs[0:2] = np.log10(self.spec_gains)
        obs[2:8] = self._force_stats / 50.0
        rec = self._last_record
        dyn, ref = self.loop.controller.dyn, self.loop.controller.reference
        if ref is not None:
            base_vel = self.loop.sim.data.qvel[:3]
            obs[8:11] = 10.0 * (self.loop.sim.base_position() - ref.base_pos)
            obs[11:14] = base_vel
            obs[14:17] = 10.0 * (rec.ee if rec is not None else np.zeros(3))
            obs[17:20] = dyn.ee_jac @ self.loop.sim.pinocchio_state()[1]
        if self.trot and self.loop.gait is not None:
            phase = self.loop.gait.phase(self.loop.time)[0]
            obs[20:22] = (math.sin(2 * math.pi * phase), math.cos(2 * math.pi * phase))
        obs[22:26] = np.asarray(self.loop.stance, dtype=float)
        obs[26:28] = self._errors / 10.0
        obs[28 : 28 + len(self._action)] = self._action
        obs[36:38] = self.command
        return obs.astype(np.float32)

    def set_rng(self, generator: np.random.Generator) -> None:
        """Continue from a saved random stream (resuming training)."""
        self._np_random = generator

    # ----- sampling -----

    @staticmethod
    def _log_uniform(rng, pair) -> float:
        low, high = pair
        return float(math.exp(rng.uniform(math.log(low), math.log(high))))

    def _sample_force(self, rng):
        f = self.cfg.force
        kind = f.kinds[int(rng.integers(len(f.kinds)))]
        magnitude = float(rng.uniform(*f.magnitude))
        onset = float(rng.uniform(*f.onset))
        if f.directions == "x":
            direction = (float(rng.choice([-1.0, 1.0])), 0.0, 0.0)
        else:
            d = rng.normal(size=3)
            if f.directions == "xy":
                d[2] = 0.0
            direction = tuple(float(x) for x in d / np.linalg.norm(d))
        if kind == "step":
            return StepForce(magnitude=magnitude, direction=direction, onset=onset)
        if kind == "impulse":
            return ImpulseForce(magnitude=magnitude, direction=direction, onset=onset,
                                duration=float(rng.uniform(*f.impulse_duration)))
        if kind == "ramp":
            return RampForce(magnitude=magnitude, direction=direction, onset=onset, rise=float(rng.uniform(*f.ramp_rise)))
        axis = "xyz"[int(np.argmax(np.abs(direction)))]
        return ChirpForce(amplitude=magnitude, axis=axis, f0=0.0, f1=float(rng.uniform(*f.chirp_frequency)),
                          duration=max(self.cfg.episode_duration - onset, 0.1), onset=onset)

    # ----- rendering -----

    def render(self):
        if self.render_mode == "rgb_array":
            import mujoco

            if self._renderer is None:
                _load_triton_before_egl()
                self._renderer = mujoco.Renderer(self.loop.sim.model, height=480, width=640)
                self._camera = mujoco.MjvCamera()
                self._camera.distance, self._camera.azimuth, self._camera.elevation = 3.0, 135.0, -20.0
            self._camera.lookat[:] = self.loop.sim.base_position()
            self._renderer.update_scene(self.loop.sim.data, self._camera)
            return self._renderer.render()
        if self.render_mode == "human":
            import mujoco.viewer

            if self._viewer is None:
                self._viewer = mujoco.viewer.launch_passive(self.loop.sim.model, self.loop.sim.data)
            self._viewer.sync()
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        if self._logger is not None:
            self._logger.close()
            self._logger = None


def _load_triton_before_egl() -> None:
    """Import triton (if installed) before the first EGL context.

    Mesa's EGL (llvmpipe) and triton, which torch's optimisers import, each carry an LLVM;
    importing triton after an EGL context exists segfaults the process (measured here:
    render, then create an SB3 model). In the other order both work.
    """
    import importlib.util

    if importlib.util.find_spec("triton") is not None:
        import triton  # noqa: F401


class FixedGainPolicy:
    """A fixed-parameter baseline: the spec's EE gains, nominal base gains (92 kg, 1000 N/m, critically
    damped) and one of the paper's gaits (GP1-GP4), whatever the observation says otherwise.

    Call it like an SB3 model's `predict` (returns (action, None)) or as a function of the observation.
    """

    def __init__(self, env: QuadManipEnv, gait: str = "gp2"):
        if gait not in PAPER_GAITS:
            raise ValueError(f"gait {gait!r} is not one of {sorted(PAPER_GAITS)}")
        self.env, self.gait = env, gait

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        ee_mass, ee_stiffness = (10.0 ** np.asarray(observation, dtype=float)[..., 0:2]).tolist()
        return self.env._nominal_action(ee_mass, ee_stiffness, self.gait)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self(observation), None
