"""The compiled hot path gives the reference (NumPy) path's torques on states recorded in closed loop."""

import copy

import numpy as np
import pytest

from controllers.gait import PAPER_GAITS, GaitParams
from quadmanip_gym.sim.closed_loop import ClosedLoop
from quadmanip_gym.sim.pushes import StepForce


def record_states(robot, params, impedance, gait, ticks: int, every: int) -> list[dict]:
    """The controller's inputs (and its anchor) at every `every`-th tick of a closed-loop run with a 50 N push."""
    loop = ClosedLoop(robot, params, impedance, gait=gait)
    loop.reset()
    push = StepForce(magnitude=50.0, direction=(0.6, 0.8, 0.0), onset=0.1)
    recorded, compute, calls = [], loop.controller.compute, [0]

    def recording(q, v, ee_force, stance=(True,) * 4, swing_acc_des=None, refresh=True):
        calls[0] += 1
        if calls[0] % every == 0:
            recorded.append(dict(q=q.copy(), v=v.copy(), ee_force=np.array(ee_force), stance=tuple(stance),
                                 swing=None if swing_acc_des is None else np.array(swing_acc_des),
                                 anchor=loop.controller.anchor,
                                 template=loop.controller.template.state.copy()))
        return compute(q, v, ee_force, stance, swing_acc_des, refresh)

    loop.controller.compute = recording
    for _ in range(ticks * every):
        loop.tick(push.force(loop.time))
    assert not loop.events.fell
    return recorded


@pytest.mark.parametrize("gait, anchor", [(None, "base"), ("gp2", "base"), ("gp2", "template")])
def test_compiled_and_reference_torques_agree_on_recorded_states(robot, controller_params, nominal_impedance,
                                                                 make_controller, gait, anchor):
    gait = None if gait is None else GaitParams(duty_factor=PAPER_GAITS[gait][0], step_frequency=PAPER_GAITS[gait][1])
    controller_params = controller_params.model_copy(update={"ee_spring_anchor": anchor})
    states = record_states(robot, controller_params, nominal_impedance, gait, ticks=60, every=10)
    controllers = [make_controller(hot_path=path, ee_spring_anchor=anchor) for path in ("numpy", "numba")]
    for ctrl in controllers:
        ctrl.reset(states[0]["q"], states[0]["v"])
    patterns = set()
    for state in states:
        outputs = []
        for ctrl in controllers:
            ctrl.set_anchor(state["anchor"])
            ctrl.template.reset(state["template"])
            outputs.append(ctrl.compute(state["q"], state["v"], state["ee_force"], state["stance"], state["swing"]))
        reference, compiled = outputs
        assert reference.solve.ok and compiled.solve.ok and reference.fallback == compiled.fallback == ""
        # To 1e-10 of the largest value: the QP's Hessian has a condition number near 1e10 (the 1e-6
        # regularisation of u_dot under base rows of 1e4), so one last-bit difference in H, which the two paths'
        # summation orders leave, moves the optimum by ~1e-9 N m (measured: at most 2.2e-9 N m on 140 N m).
        for name in ("torques", "ground_forces", "base_force_applied"):
            expected = getattr(reference, name)
            np.testing.assert_allclose(getattr(compiled, name), expected, rtol=0, atol=1e-10 * np.abs(expected).max(),
                                       err_msg=name)
        np.testing.assert_allclose(compiled.base_force_desired, reference.base_force_desired, rtol=1e-12, atol=1e-12)
        assert compiled.torque_saturated == reference.torque_saturated
        patterns.add(state["stance"])
    if gait is not None:
        assert len(patterns) >= 2  # both diagonal pairs (and full stance) were among the states


def test_compiled_gait_gives_the_reference_gaits_stance_and_swing_accelerations(robot, controller_params,
                                                                                 nominal_impedance):
    """A reference-path twin of the loop's (compiled) gait, fed the same inputs every tick of a walk with a push,
    decides the same stance and swing accelerations."""
    loop = ClosedLoop(robot, controller_params, nominal_impedance,
                      gait=GaitParams(duty_factor=PAPER_GAITS["gp3"][0], step_frequency=PAPER_GAITS["gp3"][1]))
    loop.set_command((0.2, 0.0))
    loop.reset()
    assert loop.gait.compiled
    twin = copy.deepcopy(loop.gait)
    twin.compiled = False
    update, swing_ticks = loop.gait.update, [0]

    def both(t, dyn, v, touching, command_vel, lean=None):
        stance, acc = update(t, dyn, v, touching, command_vel, lean)
        twin_stance, twin_acc = twin.update(t, dyn, v, touching, command_vel, lean)
        assert stance == twin_stance
        assert (acc is None) == (twin_acc is None)
        if acc is not None:
            np.testing.assert_allclose(acc, twin_acc, rtol=1e-12, atol=1e-9)
            swing_ticks[0] += 1
        return stance, acc

    loop.gait.update = both
    loop.run(1500, StepForce(magnitude=40.0, direction=(0.0, 1.0, 0.0), onset=0.2))
    assert not loop.events.fell
    assert swing_ticks[0] > 800  # both diagonal pairs swung, several times


def test_the_loop_runs_with_one_blas_thread_and_restores_the_count(robot, controller_params, nominal_impedance):
    """Inside reset, set_impedance and run (on_tick included) every BLAS library of the process has one thread;
    after them, the count it had before."""
    from threadpoolctl import threadpool_info, threadpool_limits

    def counts():
        return {lib["filepath"]: lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}

    seen = {}  # where -> the counts there

    def spy(where, inner):
        def call(*args):
            seen[where] = counts()
            return inner(*args)
        return call

    with threadpool_limits(2, user_api="blas"):  # as on a 2-core machine, whatever this one has
        before = counts()
        loop = ClosedLoop(robot, controller_params, nominal_impedance)
        loop.controller.reset = spy("reset", loop.controller.reset)
        loop.controller.set_impedance = spy("set_impedance", loop.controller.set_impedance)
        loop.reset()
        loop.set_impedance(nominal_impedance)
        loop.run(3, on_tick=spy("run", lambda k, record: None))
        assert counts() == before
    assert before and set(before.values()) == {2}
    assert set(seen) == {"reset", "set_impedance", "run"}
    for where, c in seen.items():
        assert c.keys() == before.keys() and set(c.values()) == {1}, where
