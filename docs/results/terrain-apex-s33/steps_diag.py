"""Where the 8 cm steps' failed QPs and speed ticks come from: one robustness walk, logged at each event."""
import sys
import numpy as np
from controllers.gait import PAPER_GAITS, GaitParams
from controllers.params import ControllerParams, ImpedanceParams
from quadmanip_gym.config import load
from quadmanip_gym.robots import load_robot_config
from quadmanip_gym.sim.closed_loop import ClosedLoop
from quadmanip_gym.sim.robot import build_robot
from quadmanip_gym.terrain import parse_terrain

cfg, gp, seed = sys.argv[1], sys.argv[2], int(sys.argv[3])
robot = build_robot(load_robot_config())
params = load(ControllerParams, cfg, **load_robot_config().controller)
df, fs = PAPER_GAITS[gp]
loop = ClosedLoop(robot, params, ImpedanceParams.paper_nominal(robot.config.template), settle=0.5,
                  gait=GaitParams(duty_factor=df, step_frequency=fs), terrain=parse_terrain("steps"))
loop.set_command((0.3, 0.0)); loop.set_plant(None, seed); loop.reset()
rng = np.random.default_rng(seed)
loop.sim.kick(rng.uniform(-0.1, 0.1, robot.mj_model.nv))
ev = loop.events
last = {"qp": 0, "hits": 0}
names = [f"{l}{j}" for l in ("lf", "lh", "rf", "rh") for j in ("haa", "hfe", "kfe")]
def on_tick(k, rec):
    ratio = np.abs(loop.sim.joint_velocity) * loop._inverse_speed_limits
    if ev.qp_failures > last["qp"] or ev.velocity_limit_hits > last["hits"]:
        kind = "QP " + str(rec.control.fallback) + " " + str(rec.control.solve.status) if ev.qp_failures > last["qp"] else "speed"
        worst = int(np.argmax(ratio[:12]))
        print(f"t {loop.time:6.3f} {kind:40s} stance {''.join('S' if s else '-' for s in loop.stance)} touch "
              f"{''.join('T' if s else '-' for s in loop._touching)} worst leg joint {names[worst]} {ratio[worst]:.2f}"
              f" arm max {ratio[12:].max():.2f} x {loop.sim.base_position()[0]:.2f} apex {loop.gait.apex:.3f}")
        last["qp"], last["hits"] = ev.qp_failures, ev.velocity_limit_hits
loop.run(int(60 / params.control_period), on_tick=on_tick)
print(ev.as_dict()["fell"], ev.as_dict()["fall_reason"], ev.qp_failures, ev.velocity_limit_hits, ev.failure_reasons)
