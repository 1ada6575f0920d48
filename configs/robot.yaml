# HyQ + Kinova Gen3: the simulated robot (quadmanip_gym.config.RobotConfig).
timestep: 0.001          # [s] MuJoCo step; the controller runs once per step (1 kHz)
friction: 0.8            # foot-floor Coulomb coefficient
mount:                   # Gen3 base_link in the trunk frame: on top, forward of the centre
  pos: [0.30, 0.0, 0.08] # [m]
  rpy: [0.0, 0.0, 0.0]   # [rad]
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
