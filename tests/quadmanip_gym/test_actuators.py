"""Honest actuators: speed limits carried by the model and kept in closed loop, a held wrist, energy."""

import gymnasium as gym
import numpy as np
import pytest

from controllers.state import JOINTS_V
from quadmanip_gym import metrics
from quadmanip_gym.experiments.runs import run_metrics, simulate
from quadmanip_gym.robots import arm_table
from quadmanip_gym.sim.events import Events
from quadmanip_gym.sim.urdf import urdf_model


def test_the_model_carries_the_speed_limits_and_the_urdf_damping(robot):
    urdf = urdf_model(robot.config.urdf)
    legs = urdf.velocityLimit[6:]
    arm = [link["joint"]["velocity"] for link in arm_table("kinova_gen3")["links"] if link["joint"] is not None]
    np.testing.assert_allclose(robot.velocity_limits, np.r_[legs, arm])
    assert "joint_velocity_limits" in robot.xml  # in the MJCF itself, not only in Python
    np.testing.assert_allclose(robot.pin_model.velocityLimit[JOINTS_V], robot.velocity_limits)
    np.testing.assert_allclose(robot.mj_model.dof_damping[robot.index.legs_v], urdf.damping[6:])  # 0.1 N m s/rad
    np.testing.assert_allclose(robot.pin_model.damping, robot.mj_model.dof_damping)  # both engines agree
    assert np.all(robot.mj_model.dof_damping[robot.index.arm_v] == 0)  # no data for the Gen3


def test_energy_and_speed_hits_on_a_hand_made_case():
    events = Events(12, 19, 0.3)
    limits = np.r_[np.full(12, 12.0), np.full(7, 1.25)]
    torques = np.r_[np.full(12, 10.0), np.full(7, -2.0)]  # [N m]
    speeds = np.r_[np.full(12, -3.0), np.full(7, 1.0)]  # [rad/s]: every leg joint works against its motion
    for _ in range(4):
        events.record_actuators(torques, speeds, 1.0 / limits, 0.5)
    assert events.energy_legs == pytest.approx(4 * 0.5 * 12 * 30.0)  # |tau qd| counts negative work too
    assert events.energy_arm == pytest.approx(4 * 0.5 * 7 * 2.0)
    assert events.velocity_limit_hits == 0
    np.testing.assert_allclose(events.peak_speed_ratio, np.r_[np.full(12, 0.25), np.full(7, 0.8)])
    speeds[13] = -1.3  # one arm joint over its 1.25 rad/s
    events.record_actuators(torques, speeds, 1.0 / limits, 0.5)
    assert events.velocity_limit_hits == 1 and events.peak_speed_ratio[13] == pytest.approx(1.3 / 1.25)
    figures = metrics.energy_figures(900.0, 10.0, 1000.0, 3.0)
    assert figures == {"energy_J": 900.0, "mean_power_W": 90.0, "cost_of_transport": 0.3}
    assert metrics.energy_figures(900.0, 10.0, 1000.0, 0.01)["cost_of_transport"] is None  # in place


@pytest.fixture(scope="module")
def fig5_low(paper_config):
    run = paper_config.runs["fig5-low"]
    return run.model_copy(update={"duration": 1.5})


@pytest.mark.parametrize("limits", [True, False])
def test_the_qp_keeps_a_soft_ee_within_the_gen3_speed_limits(robot, controller_params, fig5_low, limits):
    """fig5-low (0.4 kg EE, 50 N step) asks the wrist for several times its speed; with the bounds the
    simulated joints never exceed a limit, without them they do (so the check can fail)."""
    params = controller_params.model_copy(update={"joint_speed_limits": limits})
    table, loop, timings = simulate(robot, params, fig5_low, settle=0.5)
    result = run_metrics("fig5-low", fig5_low, table, loop, timings)
    e = result.events
    assert not e["fell"] and e["qp_failures"] == 0
    if limits:
        assert e["velocity_limit_hits"] == 0 and max(e["peak_speed_ratio"]["arm"]) <= 1.0
        # The Gen3 still renders it, a little late: over this 1.5 s cut the lag right after the step weighs more
        # than over the paper's run (1.49 % there, target 3 %); 3.06 % here with the drives' rotor inertia.
        assert result.metrics["ee"]["x"]["nrmse"] <= 0.035
    else:
        assert e["velocity_limit_hits"] > 10 and max(e["peak_speed_ratio"]["arm"]) > 1.1
    assert result.metrics["energy"]["energy_J"] == pytest.approx(e["energy_J"]["total"])


def arm_drift(env, seed: int, hold: float = 2.0) -> tuple[float, float, bool]:
    """Run an episode at the zero action, then hold the push at its last value for `hold` seconds so the
    template comes to rest. Returns the largest arm joint motion over the last second [rad], the largest
    posture error left to the posture task at the end, |N (q^d - q)| [rad], and whether an arm joint rests
    at a position limit (then the posture task's equilibrium lies beyond it and N (q^d - q) stays)."""
    env.reset(seed=seed)
    done = False
    while not done:
        *_, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        done = terminated or truncated
    assert not info["termination_reason"], info["termination_reason"]
    loop = env.loop
    arm_q = loop.sim.robot.index.arm_q
    force = env.force_profile.force(loop.time)
    last_second = []
    for k in range(round(hold / env.dt)):
        loop.tick(force)
        if k >= round((hold - 1.0) / env.dt):
            last_second.append(loop.sim.data.qpos[arm_q].copy())
    motion = np.ptp(np.array(last_second), axis=0).max()
    q, v = loop.sim.pinocchio_state()
    loop.controller.refresh(q, v)
    model = loop.controller.dyn.model
    arm = q[arm_q]
    at_limit = bool(np.any(np.minimum(arm - model.lowerPositionLimit[arm_q],
                                      model.upperPositionLimit[arm_q] - arm) < 0.01))
    return float(motion), float(np.abs(loop.controller.posture_error(q)).max()), at_limit


def test_the_wrist_that_drifted_is_held():
    """Seed 901 of the Stance env (a 54 N step against a 4.5 kg / 927 N/m spec) let joint 7 drift by 3 rad."""
    env = gym.make("QuadManip-Stance-v0").unwrapped
    motion, posture, at_limit = arm_drift(env, 901)
    env.close()
    assert motion <= 0.05 and posture <= 0.05 and not at_limit


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["QuadManip-Stance-v0", "QuadManip-ForceDisturbance-v0"])
def test_arm_joints_are_held_in_twenty_episodes(env_id):
    """No arm joint moves once the template is at rest, and each is where the posture task puts it, unless a
    joint rests at its position limit (a push towards the robot folds the elbow, joint 4, onto its limit)."""
    env = gym.make(env_id).unwrapped
    checks = [arm_drift(env, 900 + i) for i in range(20)]
    env.close()
    assert max(motion for motion, _, _ in checks) <= 0.05
    assert max(posture for _, posture, at_limit in checks if not at_limit) <= 0.05
