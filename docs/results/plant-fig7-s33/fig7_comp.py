"""Issue 28: fig7-gp1 (and fig6/fig7, all GPs) under the realistic plant, with the controller compensating the
profile's nominal joint friction (compensate_friction, as B1 + Z1 do) against without."""
import sys
from controllers.params import ControllerParams
from quadmanip_gym.config import load
from quadmanip_gym.experiments.paper import PaperConfig
from quadmanip_gym.experiments.runs import run_experiments
from quadmanip_gym.robots import load_robot_config
from quadmanip_gym.sim.plant_params import load_plant
from quadmanip_gym.sim.robot import build_robot

robot = build_robot(load_robot_config())
base = load(ControllerParams, "controller", **load_robot_config().controller)
config = load(PaperConfig, "paper")
real = load_plant("realistic")
runs = sys.argv[1].split(",")
for comp in (False, True):
    params = base.model_copy(update={"compensate_friction": comp})
    for rid in runs:
        m = run_experiments(robot, params, config, [rid], plant=real)[0].metrics
        r = m["rendering"]
        print(f"compensate {comp!s:5s} {rid:14s} EE 3D NRMSE {100 * r['ee']['3d']['nrmse']:.2f} %  base 3D "
              f"{100 * r['base']['3d']['nrmse']:.2f} %  EE x/y/z RMSE [mm] "
              + " / ".join("%.1f" % (1e3 * r["ee"][a]["rmse"]) for a in "xyz"), flush=True)
