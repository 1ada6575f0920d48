# Stable-Baselines3 hyperparameters per env id (agents.train). Keys under ppo/sac go to the SB3 constructor.
common:
  n_envs: 2                  # SubprocVecEnv workers (this machine has 2 cores)
  normalize_observations: true
  normalize_rewards: true
  checkpoint_every: 2048     # env steps between checkpoints
  # Pair each training episode with the baseline's (the residual's origin) on the same seed and learn from the
  # reward difference (agents.paired): ~11x less variance in Trot, twice the simulation. Off until a paired sweep
  # ships (NOTES.md, session 28: 50 % of the oracle's headroom at 12288 steps against 32 % unpaired).
  paired_baseline: false
  ppo:
    n_steps: 128             # per env: one update per 256 env steps with 2 envs
    batch_size: 64
    n_epochs: 10
    learning_rate: 3.0e-4
    gamma: 0.95              # episodes are 7-10 steps: a short horizon
    gae_lambda: 0.9
    ent_coef: 0.0
    clip_range: 0.2
    # The zero action is the paper's choice (spec gains, GP2): explore close to it (std 0.2 of the range).
    policy_kwargs: {net_arch: [64, 64], log_std_init: -1.6}
  sac:
    buffer_size: 50000
    learning_starts: 256
    batch_size: 128
    learning_rate: 3.0e-4
    gamma: 0.95
    train_freq: 1
    gradient_steps: 1
    policy_kwargs: {net_arch: [64, 64]}
  # `quadmanip sweep` (agents.sweep, Ray Tune with Optuna's sampler and ASHA): the search space per
  # algorithm, {name: {loguniform | uniform | randint: [low, high]} or {choice: [values]}}; names are SB3
  # constructor arguments of the algorithm, and "seed" the training seed. Unnamed ones keep the config's.
  sweep:
    sac:
      learning_rate: {loguniform: [1.0e-4, 3.0e-3]}
      gamma: {uniform: [0.3, 0.95]}
      ent_coef: {loguniform: [1.0e-3, 5.0e-2]}
      seed: {randint: [0, 1000]}
    ppo:
      learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
      gamma: {uniform: [0.3, 0.95]}
      seed: {randint: [0, 1000]}
QuadManip-Stance-v0: {}
QuadManip-Trot-v0:
  ppo:
    # The reward is in the base gains and a larger duty factor, at the edge of the action box
    # (NOTES.md, session 2): explore wider (std 0.37) and step faster so the mean can get there.
    # A segment's reward depends mostly on that segment's gains: a short horizon (gamma 0.5)
    # assigns credit to the action that earned it instead of summing the next steps' noise.
    learning_rate: 5.0e-4
    gamma: 0.5
    n_steps: 512
    batch_size: 128
    policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
  sac: &tuner_sac
    # Near a bandit (gamma 0.5) with costly steps (~0.5-0.9 s of wall each here): squeeze each sample
    # with many gradient steps (8 per transition with 2 envs), and a fixed small entropy weight (in
    # units of the normalised reward) instead of auto-tuning, whose target (-8 nats) kept the policy
    # wide (NOTES.md, session 3).
    gamma: 0.5
    ent_coef: 0.005
    gradient_steps: 16
    batch_size: 256
    learning_rate: 1.0e-3
    policy_kwargs: {net_arch: [128, 128]}
  # A residual's signal is small against the episode-to-episode noise (one episode's cost std is ~30 % of its mean):
  # 512 steps (51 episodes) an update and a smaller learning rate, so that PPO's mean moves where the reward says
  # rather than with one update's noise (the shipped tuner's sweep, session 24; 128 steps an update was not
  # retried after that session's episode-length fix, so what it costs is unmeasured).
  sweep:
    ppo:
      learning_rate: {loguniform: [3.0e-5, 3.0e-4]}
  # The shipped tuner is a residual about a tuned baseline (Optuna's one vector, session 24): it explores close to
  # it, every entry at 0.1 (this replaces the wide start above, std 0.37, which was for a tuner from the paper's choice).
  initial_action_std: {base_mass_scale: 0.1, base_stiffness_scale: 0.1, base_damping_ratio_scale: 0.1,
                       ee_mass_scale: 0.1, ee_stiffness_scale: 0.1, ee_damping_ratio_scale: 0.1,
                       duty_factor: 0.1, step_frequency: 0.1}
QuadManip-ForceDisturbance-v0:
  sac: *tuner_sac   # the Trot tuner's settings
  # A residual about a tuned table (the tuner this env ships): explore close to it. SAC with its own start (mean
  # action 0.08 from the origin, std ~1) explored the whole box, its actor followed a Q fitted there, and it probed
  # 0.084-0.098 at 1024-2048 steps where its origin probes 0.069 (NOTES.md, session 21).
  initial_action_std: {base_mass_scale: 0.1, base_stiffness_scale: 0.1, base_damping_ratio_scale: 0.1,
                       ee_mass_scale: 0.1, ee_stiffness_scale: 0.1, ee_damping_ratio_scale: 0.1}
