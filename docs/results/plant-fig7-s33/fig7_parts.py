"""Issue 28: which part of the realistic plant makes fig7-gp1's EE 3D NRMSE 3.7 % (ideal 0.5 %): each section of the
realistic profile alone, and the profile with each section back at ideal."""
import sys
import numpy as np
from controllers.params import ControllerParams
from quadmanip_gym.config import load
from quadmanip_gym.experiments.paper import PaperConfig
from quadmanip_gym.experiments.runs import run_experiments
from quadmanip_gym.robots import load_robot_config
from quadmanip_gym.sim.plant_params import PlantParams, load_plant
from quadmanip_gym.sim.robot import build_robot

rid = sys.argv[1] if len(sys.argv) > 1 else "fig7-gp1"
robot = build_robot(load_robot_config())
params = load(ControllerParams, "controller", **load_robot_config().controller)
config = load(PaperConfig, "paper")
real, ideal = load_plant("realistic"), PlantParams()
SECTIONS = ("sensor", "legs", "arm", "estimator", "mismatch")
cases = [("ideal", ideal), ("realistic", real)]
cases += [(f"only {s}", ideal.model_copy(update={s: getattr(real, s)})) for s in SECTIONS]
cases += [(f"realistic but {s} ideal", real.model_copy(update={s: getattr(ideal, s)})) for s in SECTIONS]
for name, plant in cases:
    m = run_experiments(robot, params, config, [rid], plant=plant)[0].metrics
    r = m["rendering"]
    print(f"{name:32s} EE 3D NRMSE {100 * r['ee']['3d']['nrmse']:.2f} %  EE x/y/z RMSE [mm] "
          f"{' / '.join('%.1f' % (1e3 * r['ee'][a]['rmse']) for a in 'xyz')}  base 3D {100 * r['base']['3d']['nrmse']:.2f} %"
          f"  base y {1e3 * r['base']['y']['rmse']:.1f} mm  energy {m['energy'] if not isinstance(m['energy'], dict) else m['energy']}", flush=True)
