"""Issue 28: fig7-gp1 under the realistic plant with the arm's and legs' drive loops faster (bandwidth) or undelayed."""
import sys
from controllers.params import ControllerParams
from quadmanip_gym.config import load
from quadmanip_gym.experiments.paper import PaperConfig
from quadmanip_gym.experiments.runs import run_experiments
from quadmanip_gym.robots import load_robot_config
from quadmanip_gym.sim.plant_params import load_plant
from quadmanip_gym.sim.robot import build_robot

robot = build_robot(load_robot_config())
params = load(ControllerParams, "controller", **load_robot_config().controller)
config = load(PaperConfig, "paper")
real = load_plant("realistic")
cases = [("arm 120 Hz", {"arm": {"bandwidth_hz": 120.0}}), ("arm 250 Hz", {"arm": {"bandwidth_hz": 250.0}}),
         ("arm delay 0", {"arm": {"delay_ms": 0.0}}), ("arm friction 0", {"arm": {"coulomb_nm": 0.0, "viscous_nms": 0.0}}),
         ("legs 80 Hz", {"legs": {"bandwidth_hz": 80.0}}), ("legs delay 1 ms", {"legs": {"delay_ms": 1.0}}),
         ("arm 250 Hz, legs 80 Hz", {"arm": {"bandwidth_hz": 250.0}, "legs": {"bandwidth_hz": 80.0}})]
for name, change in cases:
    plant = real.model_copy(update={k: getattr(real, k).model_copy(update=v) for k, v in change.items()})
    m = run_experiments(robot, params, config, ["fig7-gp1"], plant=plant)[0].metrics
    r = m["rendering"]
    print(f"{name:26s} EE 3D NRMSE {100 * r['ee']['3d']['nrmse']:.2f} %  EE x/y/z RMSE [mm] "
          + " / ".join("%.1f" % (1e3 * r["ee"][a]["rmse"]) for a in "xyz")
          + f"  base 3D {100 * r['base']['3d']['nrmse']:.2f} %", flush=True)
