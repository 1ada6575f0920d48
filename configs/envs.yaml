# The Gymnasium environments (quadmanip_gym.config.EnvConfig), one section per id.
# Shared defaults live under `common`; each id's section overrides them key by key. What depends on the robot (the
# gait box where it trots within its limits, the push caps of what its arm renders) is the robot's: `env:` in
# configs/robots/<name>.yaml, between `common` and the id's section.
common:
  episode_duration: 4.0      # [s] simulated per episode (truncation)
  segment_duration: 0.5      # [s] one env step in stance; in trot one step is one gait cycle (1 / fs), the last cut at episode_duration
  settle: 0.5                # [s] the controller holds the stance before each episode
  trot_warmup: 1.0           # [s] trot envs: trot (no push) after the settle; the episode starts mid-trot
  initial_velocity_noise: 0.02   # [m/s, rad/s] uniform velocity kick at reset (from the env's RNG)
  mode: stance               # stance | trot
  command_speed: [0.0, 0.0]  # [m/s] forward speed command sampled uniformly in this range (trot)
  command_lateral: [0.0, 0.0]  # [m/s] lateral command range (trot)
  # Each action entry in [-1, 1] maps onto its range. The six gains are commanded as scales of the
  # episode's spec (commanded = scale x spec; scale = high^a for a >= 0, low^-a below, so the zero
  # action is the spec itself), the gait as duty factor and step frequency (linear; the zero action
  # is the gait box's centre). Every point of the box is safe (`quadmanip safety`, NOTES.md session 6):
  # scales of 0.5 and 2 and a duty factor of 0.5 were not (falls and failed QPs at the box's corners).
  actions:
    base_mass_scale: [0.667, 1.5]
    base_stiffness_scale: [0.667, 1.5]
    base_damping_ratio_scale: [0.667, 1.5]   # zeta, D = 2 zeta sqrt(M K)
    ee_mass_scale: [0.667, 1.5]
    ee_stiffness_scale: [0.667, 1.5]
    ee_damping_ratio_scale: [0.667, 1.5]
  # The template the user asks for (the spec), sampled per episode: masses and stiffnesses
  # log-uniformly, damping ratios uniformly. It includes the paper's values (base 92 kg, 1000 N/m,
  # critically damped; EE 0.4 / 4 / 10 kg, 500 N/m, critically damped). A spec can be pinned with
  # reset(options={"spec": {...}}) within these ranges.
  spec:
    base_mass: [46.0, 184.0]         # [kg]
    base_stiffness: [500.0, 2000.0]  # [N/m]
    base_damping_ratio: [0.7, 1.4]
    ee_mass: [0.4, 10.0]             # [kg]
    ee_stiffness: [300.0, 1000.0]    # [N/m]
    ee_damping_ratio: [0.7, 1.4]
  force:
    kinds: [step, chirp]
    magnitude: [20.0, 60.0]          # [N], uniform, then capped for the spec (the robot's caps)
    directions: x                    # x | y | z (random sign) | xy (any horizontal) | diagonal (+-x +-y) | xyz (any)
    onset: [0.2, 1.0]                # [s] after the episode start
    chirp_frequency: [0.5, 3.0]      # [Hz] f1 of a chirp from 0 Hz over the rest of the episode
    impulse_duration: [0.05, 0.3]    # [s]
    ramp_rise: [0.3, 1.5]            # [s]
  # reward = -(render_base e_b + render_ee e_e) T - energy E - fall - qp_failures n - saturation s
  #          - speed_limit h,
  # where e_b, e_e are the segment's RMS 3D distance between robot and the *spec's* template (driven by
  # the measured force), each divided by the spec's static displacement under the push's magnitude
  # (at least scale_floor), T the segment's seconds, E its mechanical work [J], n its failed QP solves,
  # s the fraction of its ticks with a torque at its limit and h its ticks with a joint over its speed
  # limit in the simulator. Term names = weight names (info).
  reward:
    render_base: 20.0
    render_ee: 40.0
    energy: 0.05             # per J (NOTES.md, "Energy in the reward")
    fall: 100.0
    qp_failures: 1.0
    saturation: 5.0
    speed_limit: 0.0         # per tick; 0 keeps the suites' costs as cached (a tuner may train with it)
    scale_floor: 0.02        # [m]
  max_failures_per_segment: 50   # more held-torque ticks than this in a segment ends the episode
  # The plant between controller and simulator, per episode (the robot's, configs/robots/<name>.yaml: plant): ideal | realistic | random
  # (domain randomisation: the realistic profile with each ranged value drawn; info["plant"] reports it).
  plant: ideal
QuadManip-Stance-v0:
  mode: stance
QuadManip-Trot-v0:
  # The tuner's training distribution: pushes from any direction, every kind, while trotting in place
  # or walking, over the whole spec ranges, on a plant drawn per episode.
  mode: trot
  plant: random
  # The drawn drives lag (the robot's plant ranges): the QP's speed bound looks 5 ms ahead, or its speed rows turn
  # infeasible at a push (NOTES.md, session 13: 590 failed QPs in one ForceDisturbance episode at one tick).
  controller: {speed_limit_horizon: 0.005}
  # Energy is the secondary term: ~13 % of GP4's episode cost at the spec's gains over this distribution
  # (8 episodes, seeds 4e6 + i: 5.5 of 42.5 at 0.01 / J; at 0.05 it was 43 %: NOTES.md, session 13).
  reward: {energy: 0.01}
  episode_duration: 5.0
  command_speed: [0.0, 0.3]
  command_lateral: [-0.1, 0.1]
  force:
    kinds: [step, impulse, ramp, chirp]
    magnitude: [10.0, 60.0]
    directions: xyz
    onset: [0.5, 2.5]
QuadManip-ForceDisturbance-v0:
  mode: stance
  plant: random
  controller: {speed_limit_horizon: 0.005}  # as Trot's
  # ~11 % of the spec's episode cost over this distribution (8 episodes: 3.3 of 29.8 at 0.2 / J; stance spends
  # 17 J an episode, trot 550; at 0.05 it was 3 %: NOTES.md, session 13).
  reward: {energy: 0.2}
  episode_duration: 5.0
  force:
    kinds: [step, impulse, ramp, chirp]
    magnitude: [10.0, 60.0]
    directions: xyz
    onset: [0.2, 2.5]
