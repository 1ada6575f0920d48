# The whole-body impedance controller (controllers.params.ControllerParams).
control_period: 0.001        # [s] one QP per MuJoCo step (1 kHz)
weights:                     # diagonals of Q_b, Q_a, Q_r in eq. 4, scaled to their units
  base_linear: 1.0           # on M_b xdd_b - F_b^d [N]
  base_angular: 1.0          # on I_b wdot_b - T_b^d [N m]
  arm: 10.0                  # on qdd_a - qdd_a^d [rad/s^2], at the template EE mass arm_reference_mass
  arm_reference_mass: 0.4    # [kg]
  arm_mass_exponent: 0.715   # Q_a = arm (M_e / 0.4 kg)^0.715: 10 at 0.4 kg, 52 at 4 kg, 100 at 10 kg (NOTES session 9)
  acceleration: 1.0e-6       # regularisation of u_dot
  force: 1.0e-4             # on ground forces [1/N^2], towards the weight share (so it cannot bias the base)
  swing_slack: 1.0e+3        # swing-task slacks [m/s^2]
orientation_stiffness: 700.0   # K_r [N m/rad]
orientation_damping: 100.0     # D_r [N m s/rad]
posture_stiffness: 100.0       # K_p of the arm null-space posture [1/s^2]
posture_damping: 20.0          # D_p [1/s]
friction_coefficient: 0.7      # mu of the pyramids: a margin below the floor's 0.8
min_normal_force: 5.0          # f_min [N]
max_normal_force: 1500.0       # f_max [N]
ee_spring_anchor: template      # template (the template's base state, integrated from the measured force) | base (the paper's: the actual base)
arm_pseudo_inverse: kinematic  # kinematic | dynamically_consistent (the paper's; drives the light wrist too fast)
pinv_damping: 0.05             # largest damping of the arm pseudo-inverse
manipulability_threshold: 0.02 # below it the damping ramps up
joint_limit_horizon: 0.1       # [s] eq. 21 bounds only where a limit is this close (position_braking 0 only)
# Position bounds that brake viably (controllers.joint_limits): each joint may move only as fast as it can still stop
# before its limit at this share of the deceleration its torque limit gives its own inertia; it may rest on a limit,
# and is never asked for a harder braking. 0: eq. 21's stop within one tick, which failed QPs whenever the Gen3's
# elbow rested on its limit under a push (1872 failed ticks in 28 of 690 ForceDisturbance episodes of the headroom's
# local moves; none with 0.5, and the paper's figures bit for bit the same: NOTES.md, session 18).
position_braking: 0.5
joint_speed_limits: true       # keep every joint within its hardware speed limit (the model's, from the URDF or arm table)
speed_limit_margin: 0.95       # the QP aims at this fraction of each limit (what its model does not predict)
speed_limit_horizon: null      # [s] the speed bound holds |qd + T qdd| <= limit; null: one control period (ideal drives)
swing_stiffness: 400.0         # Cartesian PD of the swing task [1/s^2]
swing_damping: 40.0            # [1/s]
solver: daqp                   # daqp | piqp | any qpsolvers name
fallback_solver: piqp
fallback_regularization: 1.0e-6
force_source: sensor           # sensor (wrist F/T, guarded) | observer (arm momentum observer, joint torques)
observer_gain: 150.0           # [1/s] the observer's bandwidth K (its estimate lags by ~1/K)
hot_path: numba                # numba (compiled kernels, controllers/kernels/) | numpy (their NumPy twins, what numba is tested equal to)
ground_model: auto             # auto (flat on the flat floor, feet elsewhere) | flat | feet (controllers.ground)
ground_smoothing: 0.3          # [s] the anchor's height and tilt, and the pyramids, follow the feet's plane this slowly
foot_placement:                # trot (controllers.gait)
  swing_height: 0.08           # [m] apex above lift-off
  raibert_gain: 0.1            # [s] foothold correction k (v - v_cmd)
  retarget_swing: true         # swing feet follow the push's lean as it changes, not its value at lift-off
  touchdown_speed: 0.3         # [m/s] late touch-down: keep descending at this speed ...
  max_touchdown_delay: 0.1     # [s] ... for at most this long, then count the foot as standing
terrain_foot_placement:        # the trot where the controller reads the ground from its feet (ground_model feet; auto off the flat floor)
  swing_height: 0.08           # [m] apex on even ground (the flat trot's) ...
  swing_height_gain: 2.0       # ... + 2 x the RMS height of the feet's last touch-downs about their plane (8 cm steps: ~1.6 cm)
  swing_height_max: 0.11       # [m] ... at most (fixed 0.14 until session 32, 0.11 in 32: NOTES, session 33)
  swing_lift: 0.15             # the foot rises in the first 15 % of the swing before it moves, comes down in the last (0.25: slips on mu 0.3 at GP4)
  raibert_gain: 0.1
  retarget_swing: true
  touchdown_speed: 1.0         # [m/s] a late foot reaches a step down quickly (at 0.3 m/s, 5 cm took the trunk 0.17 s to tip over)
  max_touchdown_delay: 0.15    # [s] 15 cm below the foothold: a step down of 8 cm and more
  contact_decides: true        # a late foot holds the schedule; a stance foot that slid off an edge touches down again
