# The plant between the controller and MuJoCo (quadmanip_gym.sim.plant.PlantParams): sensors, actuators, estimator
# and model mismatch. `ideal` is the simulator itself (the paper's figures); `realistic` is one HyQ + Gen3 as
# documented below; the envs draw a plant per episode from `ranges` (each leaf [low, high], uniform; a value
# not in `ranges` is the realistic one). Sources: [S] a datasheet or paper gives the figure; [E] an estimate,
# with the reasoning; no HyQ- or Gen3-specific identification was found for the [E] ones.
profiles:
  ideal: {}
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
