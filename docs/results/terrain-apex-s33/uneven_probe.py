"""What GroundEstimate.unevenness reads at each lift-off, walking 20 s at 0.3 m/s, GP4, per terrain kind."""
import sys
import numpy as np
from controllers.gait import GaitParams, TrotGait
from controllers.params import ImpedanceParams
from controllers.params import ControllerParams
from quadmanip_gym.config import load
from quadmanip_gym.robots import load_robot_config
from quadmanip_gym.sim.robot import build_robot
from quadmanip_gym.sim.closed_loop import ClosedLoop
from quadmanip_gym.terrain import parse_terrain as terrain_from_spec

LOG = []
_orig = TrotGait._lift_off
def _lift_off(self, leg, t, *a):
    _orig(self, leg, t, *a)
    if self.ground is not None:
        LOG.append((t, self.ground.unevenness, self.apex))
TrotGait._lift_off = _lift_off

robot = build_robot(load_robot_config())
params = load(ControllerParams, "controller", **load_robot_config().controller)
if len(sys.argv) > 2:
    fp = params.terrain_foot_placement.model_copy(update={"swing_height": float(sys.argv[2]), "swing_height_gain": float(sys.argv[3]), "swing_height_max": float(sys.argv[4])})
    params = params.model_copy(update={"terrain_foot_placement": fp})
for spec in [{"kind": "flat"}, {"kind": "slope", "angle_deg": 15.0}, {"kind": "steps", "height_m": 0.02},
             {"kind": "steps", "height_m": 0.08}, {"kind": "rough", "amplitude_m": 0.02},
             {"kind": "rough", "amplitude_m": 0.04}, {"kind": "slippery"}]:
    LOG.clear()
    loop = ClosedLoop(robot, params, ImpedanceParams.paper_nominal(robot.config.template), settle=0.5,
                      gait=GaitParams(duty_factor=0.65, step_frequency=1.8), terrain=terrain_from_spec(spec))
    loop.set_command((0.3, 0.0)); loop.reset(); loop.run(int(float(sys.argv[1]) / params.control_period))
    u = np.array([x[1] for x in LOG]) * 100
    ap = np.array([x[2] for x in LOG]) * 100
    q = lambda a: "-" if len(a) == 0 else f"{np.percentile(a, 10):.2f}/{np.median(a):.2f}/{np.percentile(a, 90):.2f}/{a.max():.2f}"
    first = next((x[0] for x in LOG if x[1] > 0.005), None)
    print(spec, "lift-offs", len(u), "uneven cm p10/med/p90/max", q(u), "apex", q(ap), "first >0.5cm at t", first,
          "fell", loop.events.as_dict()["fell"], flush=True)
