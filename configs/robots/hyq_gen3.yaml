# HyQ + Kinova Gen3: the simulated robot (quadmanip_gym.config.RobotConfig).
name: hyq_gen3
urdf: hyq_description/robots/hyq_no_sensors.urdf  # example-robot-data's HyQ: kinematics, inertias, limits, damping
legs:                    # in the gait's order: left front, left hind, right front, right hind
  - {joints: [lf_haa_joint, lf_hfe_joint, lf_kfe_joint], foot: lf_foot}
  - {joints: [lh_haa_joint, lh_hfe_joint, lh_kfe_joint], foot: lh_foot}
  - {joints: [rf_haa_joint, rf_hfe_joint, rf_kfe_joint], foot: rf_foot}
  - {joints: [rh_haa_joint, rh_hfe_joint, rh_kfe_joint], foot: rh_foot}
foot_radius: 0.02175     # [m] the URDF's foot collision sphere
fall_height: 0.30        # [m] a base below this has fallen: half the standing height (0.60 m)
trunk_half_size: [0.42, 0.16, 0.08]  # [m] box around the HyQ trunk
leg_radius: 0.02         # [m] capsules of the leg links (the URDF's cylinders)
arm_radius: 0.035        # [m] capsules of the Gen3 links
arm:
  table: kinova_gen3     # quadmanip_gym/sim/assets/kinova_gen3.yaml (no meshes: primitives)
  prefix: gen3_          # bodies gen3_<link>, joints gen3_joint_<k>
  mount:                 # Gen3 base_link in the trunk frame: on top, forward of the centre
    pos: [0.30, 0.0, 0.08] # [m]
    rpy: [0.0, 0.0, 0.0]   # [rad]
  # The drives' rotor inertia at each joint [kg m^2]. Kinova publishes none (nor does Menagerie's gen3.xml); 0.1 is
  # MuJoCo Lab's (mjlab) for the Gen3 under torque control, and what a 100:1-class strain-wave drive reflects
  # (N^2 J_rotor: 100^2 x 1e-5 kg m^2) [E]. Without it the wrist's link inertia (~0.002 kg m^2) let an unsensed
  # 50 N step spin it to 1.7x its speed limit in the sensor's 4 ms (NOTES.md, sessions 16 and 20).
  armature: 0.1
template:
  base_mass_scale: 1.0   # the paper's robot: its templates as published
timestep: 0.001          # [s] MuJoCo step; the controller runs once per step (1 kHz)
friction: 0.8            # foot-floor Coulomb coefficient
# Standing posture [rad], legs lf, lh, rf, rh x (haa, hfe, kfe): HyQ's nominal stance.
leg_posture: [-0.2, 0.75, -1.5,  -0.2, -0.75, 1.5,  -0.2, 0.75, -1.5,  -0.2, -0.75, 1.5]
# Gen3 working posture [rad], joints 1-7: EE 0.35 m ahead of the mount, found by minimising
# the static torque needed for a 50 N push: along x, y, z it takes at most 55 %, 45 %, 79 % of a limit.
arm_posture: [0.0063, 0.0181, 3.1948, -2.4102, 0.4576, 0.2642, 1.5383]
contact:
  cone: elliptic         # elliptic friction cone ...
  impratio: 10.0         # ... with a stiff tangential response
  noslip_iterations: 10  # post-solve no-slip pass: stance feet creep < 1 mm/s
# Looks only: HyQ drawn with its own meshes (example-robot-data's .dae, converted to .stl once by trimesh and
# cached under ~/.cache/quadmanip_gym). Collision and inertia stay on the primitives; a test holds the
# trajectory equal with and without. false: capsules and a box (also what Rerun shows).
visual_meshes: true
# The plant between the controller and MuJoCo on this robot (quadmanip_gym.sim.plant_params.PlantParams): the
# `realistic` profile (`--plant realistic`) and the ranges the envs draw per episode (each leaf [low, high],
# uniform; a value not in `ranges` is the realistic one); the `ideal` plant is the simulator itself. Sources: [S] a
# datasheet or paper gives the figure; [E] an estimate, with the reasoning; no HyQ- or Gen3-specific
# identification was found for the [E] ones.
plant:
  realistic:
    sensor:                   # a wrist F/T sensor of the ATI Axia80 class on the Gen3's flange
      delay_ms: 2.0           # [E] EtherCAT/UDP transport + processing at 1 kHz: 1-2 ticks
      cutoff_hz: 100.0        # [E] the sensor's selectable digital low-pass; 100 Hz keeps the noise below 0.1 N
      filter_order: 2
      noise_n: 0.1            # [S] Axia80 manual: unloaded jumps above 0.05 % of full scale (0.25 N) are abnormal
      bias_walk_n: 0.02       # [E] thermal drift of ~0.5 N in 10 min (sqrt(600 s) x 0.02); tared at t = 0
      range_n: 500.0          # [S] Axia80 SI-500-20: Fx, Fy +-500 N
    legs:                     # HyQ's hydraulic joints (Moog E024 valves under a torque loop)
      bandwidth_hz: 40.0      # [E] closed torque loop; the valves alone are ~250 Hz [S] (Moog E024, Semini 2010);
                              # Boaventura et al. (ICRA 2012, T-RO 2015) raise the loop to tens of Hz with load-motion compensation
      delay_ms: 2.0           # [E] one control tick + valve and pressure-sensor lag
      # Friction is what the torque loop leaves: it closes on the cylinders' load cells, after the seals, so
      # what remains is joint-bearing friction beyond them. [E] ~0.2 % of the 150 N m limit. Unmodelled
      # Coulomb friction is the plant effect the rendering feels most (NOTES.md, session 13): 2 N m (the seals'
      # own, ~1 %, with no torque loop) gave the base 25 % NRMSE in fig5-nominal.
      coulomb_nm: 0.2
      viscous_nms: 0.1        # [E] beyond the URDF's 0.1 N m s/rad that the controller models
      torque_sensor_noise_nm: 0.0
    arm:                      # the Gen3's harmonic-drive joints under their 1 kHz low-level torque loop
      bandwidth_hz: 60.0      # [E] torque loops of harmonic-drive cobots (LWR, Panda class): 50-100 Hz
      delay_ms: 1.0           # [S] Gen3 low-level servoing runs at 1 kHz (Kinova Gen3 user guide); one tick of transport
      coulomb_nm: 0.1         # [E] the harmonic drives' friction (~0.5-1 N m) less what the torque loop on the
                              # joint torque sensors removes; 0.5 N m gave 2.1 % EE NRMSE in fig5-nominal
      viscous_nms: 0.05       # [E]
      torque_sensor_noise_nm: 0.05  # [E] the Gen3's joint torque sensors (read by the force observer)
    estimator:                # IMU + leg-kinematics EKF (Bloesch et al. RSS 2012; Camurri et al. 2020 on HyQ)
      delay_ms: 2.0           # [E] the EKF's latency at 1 kHz
      base_position_walk_m: 0.0005   # [E] leg odometry drifts (position is unobservable): 1 mm in 4 s
      base_position_noise_m: 0.0002  # [E]
      base_tilt_bias_rad: 0.002      # [E] roll and pitch are observable: a residual bias of ~0.1 deg (it tilts
                                     # the controller's gravity: m g 0.002 = 1.8 N on the base)
      base_orientation_noise_rad: 0.0005  # [E]
      base_velocity_noise_mps: 0.005      # [E] white part; the EKF's error is mostly slow (the bias)
      base_velocity_bias_mps: 0.002       # [E] observable in stance through the legs; D_b x bias is a force
                                          # (610 N s/m x 2 mm/s = 1.2 N on the paper's base)
      gyro_noise_radps: 0.01  # [S] 3DM-GX3 class gyro, 0.03 deg/s/sqrt(Hz) sampled at 1 kHz
      leg_encoder_counts: 80000      # [S] HyQ: Avago AEDA-3300, 80 000 counts/rev (Semini et al. 2011)
      arm_encoder_counts: 262144     # [E] 18-bit output-side absolute encoders
      joint_velocity_cutoff_hz: 100.0  # [E] backward difference then a first-order low-pass
    mismatch:
      # Zero in the profile: the controller has no integral action, so a model error becomes a steady
      # offset (each kg at the EE sags it by ~g / K_e, 20 mm at 500 N/m); the envs draw small ones below.
      payload_kg: 0.0
      trunk_mass_scale: 1.0
      trunk_com_offset_m: [0.0, 0.0, 0.0]
      arm_link_mass_scale: 1.0
  ranges:                       # what the envs draw per episode (domain randomisation)
    sensor:
      delay_ms: [0.0, 6.0]
      cutoff_hz: [50.0, 300.0]
      noise_n: [0.05, 0.5]
      bias_walk_n: [0.0, 0.05]
    legs:
      bandwidth_hz: [20.0, 80.0]
      delay_ms: [1.0, 4.0]
      coulomb_nm: [0.0, 0.4]
      viscous_nms: [0.0, 0.2]
    arm:
      bandwidth_hz: [30.0, 150.0]
      delay_ms: [0.0, 3.0]
      coulomb_nm: [0.0, 0.3]
      viscous_nms: [0.0, 0.2]
    estimator:
      delay_ms: [1.0, 5.0]
      base_velocity_bias_mps: [0.0, 0.005]
    mismatch:
      payload_kg: [0.0, 0.5]
      trunk_mass_scale: [0.99, 1.01]
      arm_link_mass_scale: [0.95, 1.05]
# What the envs (configs/envs.yaml) take from this robot, measured on it: the gait box where it trots within its
# limits and the push caps of what its arm renders (between envs.yaml's `common` and each env's section).
env:
  actions:
    # The gait box is the region where HyQ + Gen3 trots within its joint speed limits, measured by
    # `quadmanip gaits` (NOTES.md, "Gait feasibility"): in place and at 0.3 m/s, with and without a
    # 50 N push, every gait of df 0.5-0.7 x fs 1.4-2.6 Hz kept the legs' demand within 12 rad/s and
    # ran with no fall, no failed QP and no tick over a limit. Outside it: df <= 0.6 at 1 Hz falls
    # (long two-foot phases), df 0.8 above 1.4 Hz asks a leg joint for more than 12 rad/s. All four
    # paper gaits (df 0.55-0.65, fs 1.4-1.8) lie inside.
    duty_factor: [0.55, 0.7]         # trot only (centre 0.625)
    step_frequency: [1.4, 2.6]       # trot only [Hz] (centre 2.0)
    # ... but under pushes, not all of it is safe: under the suite's chirps (walking, spec gains, 12 held-out
    # seeds) fs 1.4 Hz failed QPs at every duty factor tried (df 0.55, 0.6 with a fall, 0.625, 0.65 = GP2,
    # 0.69), and swings, (1 - df) / fs, of 0.25 s and longer failed at other frequencies; fs >= 1.6 Hz with
    # swings <= 0.22 s did not (NOTES.md, session 8). So the mapping raises the step frequency to at least
    # min_step_frequency, then the duty factor until a swing lasts at most max_swing_duration (info["clamped"]
    # names what it raised): at 1.6 Hz df >= 0.65, at 1.8 Hz >= 0.60, above 2.05 Hz no clamp. GP4 (0.65,
    # 1.8 Hz) is not clamped; GP1 and GP2 (1.4 Hz) become (0.65, 1.6 Hz), GP3 (0.55, 1.8 Hz) becomes 0.60.
    # The box's ranges stay the actuators' feasible region (checkpoints record them).
    min_step_frequency: 1.6          # [Hz]
    max_swing_duration: 0.22         # [s]
  force:
    # A push is capped at what the spec's template can ask of the Gen3 (NOTES.md, session 6): the
    # template's peak EE speed relative to the base under a step F, F / (e sqrt(K_e M_e)) (critically
    # damped), at most max_template_speed (the Gen3 reaches 0.72 m/s along x at the working posture
    # with every joint at its speed limit), and its spring deflection F / K_e at most max_ee_deflection
    # (pushed towards the robot by 97 mm, the elbow rests on its position limit and every primary QP
    # fails; 80 and 90 mm do not: NOTES.md, session 6). Both depend on the spec only, never on an
    # action; the same caps bound the commanded EE gains (sampling.clamp_to_renderable).
    max_template_speed: 0.5          # [m/s]
    max_ee_deflection: 0.08          # [m]
