"""A short closed-loop trot in MuJoCo (CI-sized): no fall, a feasible QP every tick, the push rendered."""

import numpy as np

from controllers.gait import GaitParams
from quadmanip_gym.closed_loop import ClosedLoop
from quadmanip_gym.scenarios import StepForce


def test_short_trot_with_a_push(robot, controller_params, nominal_impedance):
    gait = GaitParams(duty_factor=0.65, step_frequency=1.4)
    loop = ClosedLoop(robot, controller_params, nominal_impedance, gait=gait)
    loop.reset()
    push = StepForce(magnitude=50.0, onset=0.5)
    patterns, records = set(), []
    for _ in range(round(3.0 / controller_params.control_period)):  # about four gait cycles
        records.append(loop.tick(push.force(loop.time)))
        patterns.add(loop.stance)
    assert not loop.events.fell
    assert loop.events.qp_failures == 0
    # It really trotted: both diagonal pairs swung, and four-stance windows occurred.
    assert {(True, False, False, True), (False, True, True, False), (True,) * 4} <= patterns
    ee, ee_ref = np.array([r.ee[0] for r in records]), np.array([r.ee_ref[0] for r in records])
    nrmse = np.sqrt(np.mean((ee - ee_ref) ** 2)) / np.abs(ee_ref).max()
    assert nrmse < 0.15  # the trot bound for the EE (measured ~3 % here)


def test_walks_at_the_commanded_velocity(robot, controller_params, nominal_impedance):
    loop = ClosedLoop(robot, controller_params, nominal_impedance,
                      gait=GaitParams(duty_factor=0.65, step_frequency=1.4), command_velocity=(0.3, 0.0))
    loop.reset()
    start = loop.sim.base_position()
    for _ in range(round(3.0 / controller_params.control_period)):
        rec = loop.tick(np.zeros(3))
    assert not loop.events.fell and loop.events.qp_failures == 0
    travelled = loop.sim.base_position()[0] - start[0]
    assert abs(travelled - 0.3 * loop.time) < 0.05  # keeps up with its moving template anchor
    assert np.linalg.norm(rec.base[:2]) < 0.05
