# Held-out evaluation contexts (`quadmanip evaluate --suite`): per env id, named overrides of that env's
# config (configs/envs.yaml; nested keys merge key by key). Episodes use seeds that training and
# Optuna never use (agents.common.EVAL_SEED_BASE + i). `train_like` is the training distribution
# itself and is what `evaluate` runs without --suite.
QuadManip-Trot-v0:
  train_like: {}
  lateral_push: {force: {kinds: [step], directions: y}}
  vertical_push: {force: {kinds: [step], directions: z}}
  diagonal_push: {force: {kinds: [step], directions: diagonal}}
  walking_push: {command_speed: [0.3, 0.3], command_lateral: [0.0, 0.0], force: {kinds: [step], directions: x}}
  ramps_impulses: {force: {kinds: [ramp, impulse]}}
  chirp: {force: {kinds: [chirp]}}
  heavy_stiff: {spec: {base_mass: [120.0, 184.0], base_stiffness: [1400.0, 2000.0], ee_mass: [6.0, 10.0], ee_stiffness: [700.0, 1000.0]}}
  light_soft: {spec: {base_mass: [46.0, 70.0], base_stiffness: [500.0, 700.0], ee_mass: [0.4, 1.0], ee_stiffness: [300.0, 450.0]}}
  strongest_push: {force: {kinds: [step], magnitude: [60.0, 60.0]}}
  # Off the flat floor (quadmanip_gym.terrain), one context per kind, each where the paper's gaits hold (NOTES.md,
  # session 19: 8 cm steps are not walked yet).
  slope: {terrain: {kind: slope, angle_deg: 10.0}}
  steps: {terrain: {kind: steps, height_m: 0.02}}
  rough: {terrain: {kind: rough, amplitude_m: 0.02}}
  slippery: {terrain: {kind: slippery}}
QuadManip-ForceDisturbance-v0:
  train_like: {}
  lateral_push: {force: {kinds: [step], directions: y}}
  vertical_push: {force: {kinds: [step], directions: z}}
  diagonal_push: {force: {kinds: [step], directions: diagonal}}
  ramps_impulses: {force: {kinds: [ramp, impulse]}}
  chirp: {force: {kinds: [chirp]}}
  heavy_stiff: {spec: {base_mass: [120.0, 184.0], base_stiffness: [1400.0, 2000.0], ee_mass: [6.0, 10.0], ee_stiffness: [700.0, 1000.0]}}
  light_soft: {spec: {base_mass: [46.0, 70.0], base_stiffness: [500.0, 700.0], ee_mass: [0.4, 1.0], ee_stiffness: [300.0, 450.0]}}
  strongest_push: {force: {kinds: [step], magnitude: [60.0, 60.0]}}
  light_ee: {spec: {ee_mass: [0.4, 1.5]}, force: {kinds: [step, ramp]}}
  # The same without the shield (sampling.clamp_to_renderable): what it costs where it binds.
  light_ee_unshielded: {spec: {ee_mass: [0.4, 1.5]}, force: {kinds: [step, ramp]}, shield: false}
  train_like_unshielded: {shield: false}
QuadManip-Stance-v0:
  train_like: {}
  lateral_push: {force: {kinds: [step], directions: y}}
  vertical_push: {force: {kinds: [step], directions: z}}
