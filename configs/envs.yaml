# The Gymnasium environments (quadmanip_gym.config.EnvConfig), one section per id.
# Shared defaults live under `common`; each id's section overrides them key by key.
common:
  episode_duration: 4.0      # [s] simulated per episode (truncation)
  segment_duration: 0.5      # [s] one env step in stance; in trot one step is one gait cycle (1 / fs)
  settle: 0.5                # [s] the controller holds the stance before each episode
  trot_warmup: 1.0           # [s] trot envs: trot (no push) after the settle; the episode starts mid-trot
  initial_velocity_noise: 0.02   # [m/s, rad/s] uniform velocity kick at reset (from the env's RNG)
  mode: stance               # stance | trot
  command_speed: [0.0, 0.0]  # [m/s] forward speed command sampled uniformly in this range (trot)
  command_lateral: [0.0, 0.0]  # [m/s] lateral command range (trot)
  # Each action entry in [-1, 1] maps onto its range (log-uniform for masses, stiffnesses, ratios).
  # Centred so that the zero action is the spec's EE gains, the nominal 92 kg / 1000 N/m base,
  # critical damping and, in trot, the centre of the gait box (df 0.6, fs 2.0 Hz).
  actions:
    base_mass: [46.0, 184.0]         # M_b [kg] (geometric centre 92)
    base_stiffness: [500.0, 2000.0]  # K_b [N/m] (centre 1000)
    base_damping_ratio: [0.5, 1.5]   # D_b = 2 zeta sqrt(M_b K_b)
    ee_mass_ratio: [0.5, 2.0]        # M_e / M_e^spec (centre 1)
    ee_stiffness_ratio: [0.5, 2.0]   # K_e / K_e^spec (centre 1)
    ee_damping_ratio: [0.5, 1.5]     # D_e = 2 zeta sqrt(M_e K_e)
    # The gait box is the region where HyQ + Gen3 trots within its joint speed limits, measured by
    # `quadmanip gaits` (NOTES.md, "Gait feasibility"): in place and at 0.3 m/s, with and without a
    # 50 N push, every gait of df 0.5-0.7 x fs 1.4-2.6 Hz kept the legs' demand within 12 rad/s and
    # ran with no fall, no failed QP and no tick over a limit. Outside it: df <= 0.6 at 1 Hz falls
    # (long two-foot phases), df 0.8 above 1.4 Hz asks a leg joint for more than 12 rad/s. All four
    # paper gaits (df 0.55-0.65, fs 1.4-1.8) lie inside.
    duty_factor: [0.5, 0.7]          # trot only (centre 0.6)
    step_frequency: [1.4, 2.6]       # trot only [Hz] (centre 2.0)
  spec:                      # the EE impedance the user asks for, sampled per episode (log-uniform)
    ee_mass: [1.0, 8.0]              # [kg]
    ee_stiffness: [300.0, 1000.0]    # [N/m]
  force:
    kinds: [step, chirp]
    magnitude: [20.0, 60.0]          # [N], uniform
    directions: x                    # x | xy | xyz: random sign along x, a random horizontal or any direction
    onset: [0.2, 1.0]                # [s] after the episode start
    chirp_frequency: [0.5, 3.0]      # [Hz] f1 of a chirp from 0 Hz over the rest of the episode
    impulse_duration: [0.05, 0.3]    # [s]
    ramp_rise: [0.3, 1.5]            # [s]
  reward:
    base: 1.0                # per mm of base rendering error (RMSE over the segment) per second
    ee: 2.0                  # per mm of EE rendering error per second
    spec: 40.0               # per unit of log-distance of the chosen EE gains from the spec per second
    fall: 100.0              # once, when the robot falls
    qp_failure: 1.0          # per tick whose primary QP solve failed
    saturation: 5.0          # per fraction of the segment's ticks with a torque at its limit
    # Per joule of the actuators' mechanical work, sum |tau qd| dt. At 0.05 a watt of mean power costs
    # as much as 0.05 mm of base error: measured over the gait box (NOTES.md, "Energy in the reward"),
    # the best gait trotting in place without a push is then df 0.5 / fs 2.2 Hz at 44 W instead of
    # the slow, long-stance df 0.8 / fs 1.4 Hz at 64 W, and with a 50 N push df 0.7 / fs 1.8 Hz
    # (73 W) instead of the box's fastest corner (0.7 / 2.6 Hz, 168 W).
    energy: 0.05
  max_failures_per_segment: 50   # more held-torque ticks than this in a segment ends the episode
QuadManip-Stance-v0:
  mode: stance
QuadManip-Trot-v0:
  mode: trot
  episode_duration: 5.0
  force:
    kinds: [step]
    magnitude: [30.0, 50.0]          # the paper's 50 N at most: 60 N against a soft EE drives the arm to its limits
    directions: x
    onset: [0.5, 1.5]
    chirp_frequency: [0.5, 3.0]
    impulse_duration: [0.05, 0.3]
    ramp_rise: [0.3, 1.5]
QuadManip-ForceDisturbance-v0:
  mode: stance
  episode_duration: 5.0
  force:
    kinds: [step, impulse, ramp, chirp]
    magnitude: [10.0, 60.0]
    directions: xyz
    onset: [0.2, 2.0]
    chirp_frequency: [0.5, 3.0]
    impulse_duration: [0.05, 0.3]
    ramp_rise: [0.3, 1.5]
