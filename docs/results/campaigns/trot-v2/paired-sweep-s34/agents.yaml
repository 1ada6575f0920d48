# The paired residual's recipe (../paired-ppo-s28/agents.yaml) for `quadmanip sweep` (session 34): a trial has one
# env, so 512 steps an update (the paired run's 2 envs x 256); the space: the learning rate and the seed.
QuadManip-ForceDisturbance-v0:
  initial_action_std:
    base_damping_ratio_scale: 0.1
    base_mass_scale: 0.1
    base_stiffness_scale: 0.1
    ee_damping_ratio_scale: 0.1
    ee_mass_scale: 0.1
    ee_stiffness_scale: 0.1
  sac: &id001
    batch_size: 256
    ent_coef: 0.005
    gamma: 0.5
    gradient_steps: 16
    learning_rate: 0.001
    policy_kwargs:
      net_arch:
      - 128
      - 128
QuadManip-Stance-v0: {}
QuadManip-Trot-v0:
  initial_action_std:
    base_damping_ratio_scale: 0.1
    base_mass_scale: 0.1
    base_stiffness_scale: 0.1
    duty_factor: 0.1
    ee_damping_ratio_scale: 0.1
    ee_mass_scale: 0.1
    ee_stiffness_scale: 0.1
    step_frequency: 0.1
  ppo:
    batch_size: 128
    gamma: 0.9016378148902295
    learning_rate: 0.00011095983846308631
    n_steps: 512
    policy_kwargs:
      log_std_init: -1.0
      net_arch:
      - 64
      - 64
  sac: *id001
  sweep:
    ppo:
      learning_rate:
        loguniform:
        - 5.0e-05
        - 0.0003
      seed:
        randint:
        - 0
        - 1000
common:
  checkpoint_every: 2048
  n_envs: 2
  normalize_observations: true
  normalize_rewards: true
  paired_baseline: true
  ppo:
    batch_size: 64
    clip_range: 0.2
    ent_coef: 0.0
    gae_lambda: 0.9
    gamma: 0.95
    learning_rate: 0.0003
    n_epochs: 10
    n_steps: 128
    policy_kwargs:
      log_std_init: -1.6
      net_arch:
      - 64
      - 64
  sac:
    batch_size: 128
    buffer_size: 50000
    gamma: 0.95
    gradient_steps: 1
    learning_rate: 0.0003
    learning_starts: 256
    policy_kwargs:
      net_arch:
      - 64
      - 64
    train_freq: 1
  sweep:
    ppo:
      learning_rate:
        loguniform:
        - 5.0e-05
        - 0.0003
      seed:
        randint:
        - 0
        - 1000
    sac:
      ent_coef:
        loguniform:
        - 0.001
        - 0.05
      gamma:
        uniform:
        - 0.3
        - 0.95
      learning_rate:
        loguniform:
        - 0.0001
        - 0.003
      seed:
        randint:
        - 0
        - 1000
