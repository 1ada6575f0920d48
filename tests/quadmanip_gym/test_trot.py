"""A short closed-loop trot in MuJoCo (CI-sized): no fall, a feasible QP every tick, the push rendered."""

import numpy as np
import pytest

from controllers.gait import GaitParams
from quadmanip_gym.sim.closed_loop import ClosedLoop
from quadmanip_gym.sim.pushes import StepForce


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
    assert nrmse < 0.01  # measured 0.41 % (session 14; deterministic); the paper's trot bound is 15 %


def test_walks_at_the_commanded_velocity(robot, controller_params, nominal_impedance):
    loop = ClosedLoop(robot, controller_params, nominal_impedance, gait=GaitParams(duty_factor=0.65, step_frequency=1.4))
    loop.set_command((0.3, 0.0))
    loop.reset()
    start = loop.sim.base_position()
    for _ in range(round(3.0 / controller_params.control_period)):
        rec = loop.tick(np.zeros(3))
    assert not loop.events.fell and loop.events.qp_failures == 0
    travelled = loop.sim.base_position()[0] - start[0]
    assert abs(travelled - 0.3 * loop.time) < 0.05  # keeps up with its moving template anchor
    assert np.linalg.norm(rec.base[:2]) < 0.05


def test_the_ee_spring_on_the_template_base_keeps_the_ee_from_swinging_sideways(robot, controller_params):
    """Issue 15: trotting, a push along x must not swing a light EE sideways or vertically. With the EE
    spring tied to the template's base (the default) the cross-axis EE error is a fraction of the one with
    the spring tied to the swaying actual base (the paper's)."""
    from controllers.params import ImpedanceParams

    impedance = ImpedanceParams(base_mass=92, base_stiffness=1000, base_damping=610,
                                ee_mass=0.4, ee_stiffness=500, ee_damping=29)  # fig6
    push = StepForce(magnitude=50.0, onset=0.3)
    peaks = {}
    for anchor in ("template", "base"):
        params = controller_params.model_copy(update={"ee_spring_anchor": anchor})
        loop = ClosedLoop(robot, params, impedance, gait=GaitParams(duty_factor=0.55, step_frequency=1.4),
                          warmup=1.0)
        loop.reset()
        cross = []
        for _ in range(round(2.0 / params.control_period)):
            rec = loop.tick(push.force(loop.time))
            cross.append(np.abs(rec.ee - rec.ee_ref)[1:])
        assert not loop.events.fell and loop.events.qp_failures == 0
        peaks[anchor] = np.max(cross, axis=0)  # [m] y and z
    assert np.all(peaks["template"] < 0.02)  # measured 12 and 13 mm (the base anchor: 34 and 15 mm)
    assert peaks["template"][0] < 0.6 * peaks["base"][0], peaks


def test_a_heavy_rendered_ee_keeps_its_cross_axes_when_pushed_while_trotting(robot, controller_params):
    """Issue 15, fig7's case (a 10 kg rendered EE, GP1, 50 N along x): the arm's weight follows the EE mass
    (QPWeights.arm_weight), so the QP keeps the arm on the EE task instead of lending it to the base under
    diagonal support. With the old constant weight (exponent 0) the cross-axis error is several times larger."""
    from controllers.params import ImpedanceParams

    impedance = ImpedanceParams(base_mass=92, base_stiffness=1000, base_damping=610,
                                ee_mass=10, ee_stiffness=500, ee_damping=142)  # fig7
    push = StepForce(magnitude=50.0, onset=0.3)
    peaks = {}
    for exponent in (controller_params.weights.arm_mass_exponent, 0.0):
        weights = controller_params.weights.model_copy(update={"arm_mass_exponent": exponent})
        params = controller_params.model_copy(update={"weights": weights})
        loop = ClosedLoop(robot, params, impedance, gait=GaitParams(duty_factor=0.55, step_frequency=1.4), warmup=1.0)
        loop.reset()
        cross = []
        loop.run(round(2.0 / params.control_period), push, lambda k, rec: cross.append(np.abs(rec.ee - rec.ee_ref)[1:]))
        assert not loop.events.fell and loop.events.qp_failures == 0
        peaks[exponent] = np.max(cross, axis=0)  # [m] y and z
    shipped, constant = peaks[controller_params.weights.arm_mass_exponent], peaks[0.0]
    assert np.all(shipped < 0.015), peaks  # issue 15's fig7 bound is 20 mm
    assert np.all(shipped < 0.5 * constant), peaks


def test_the_arm_weight_follows_the_rendered_ee_mass(make_controller, controller_params, stand_state):
    from controllers.params import ImpedanceParams

    w = controller_params.weights
    assert w.arm_weight(w.arm_reference_mass) == w.arm
    assert w.arm_weight(10.0) == pytest.approx(w.arm * (10.0 / w.arm_reference_mass) ** w.arm_mass_exponent)
    assert w.model_copy(update={"arm_mass_exponent": 0.0}).arm_weight(10.0) == w.arm
    ctrl = make_controller()
    heavy = ImpedanceParams.critically_damped(base_mass=92, base_stiffness=1000, ee_mass=10, ee_stiffness=500)
    ctrl.reset(*stand_state)
    ctrl.compute(*stand_state, np.zeros(3))  # a pattern's QP, made with the nominal (4 kg) weight
    ctrl.set_impedance(heavy)
    assert ctrl.arm_cost.weight == pytest.approx(w.arm_weight(10.0))
    ctrl.compute(*stand_state, np.zeros(3))
    pattern = ctrl.pattern_qp((True,) * 4)
    rows = pattern.block(ctrl.arm_cost).w
    np.testing.assert_allclose(rows, w.arm_weight(10.0))  # the QP's arm rows carry the new weight
    assert np.isin(2.0 * rows, pattern.cost_w2).all()


def test_swing_feet_retargeted_to_the_push_keep_the_base_from_swaying_sideways(robot, controller_params):
    """Issue 15, the base's own sway: a push changes the lean under which gravity balances it (gait.push_lean).
    Feet already swinging when it arrives land on the new lean when they are retargeted (the default);
    without, the support line stays where the old lean put it for a whole stance and the robot tips
    about it, sideways."""
    from controllers.params import ImpedanceParams

    impedance = ImpedanceParams(base_mass=92, base_stiffness=1000, base_damping=610,
                                ee_mass=0.4, ee_stiffness=500, ee_damping=29)  # fig6
    push = StepForce(magnitude=50.0, onset=0.3)
    peaks = {}
    for retarget in (True, False):
        placement = controller_params.foot_placement.model_copy(update={"retarget_swing": retarget})
        params = controller_params.model_copy(update={"foot_placement": placement})
        loop = ClosedLoop(robot, params, impedance, gait=GaitParams(duty_factor=0.55, step_frequency=1.4), warmup=1.0)
        loop.reset()
        cross = []
        loop.run(round(2.0 / params.control_period), push,
                 lambda k, rec: cross.append(np.abs(rec.base - rec.base_ref)[1:]))
        assert not loop.events.fell
        if retarget:  # without, this push costs QP failures too (11 measured, and 79 ticks of a lifted stance foot)
            assert loop.events.qp_failures == 0 and loop.events.stance_contact_lost == 0
        peaks[retarget] = np.max(cross, axis=0)  # [m] y and z
    assert controller_params.foot_placement.retarget_swing
    assert np.all(peaks[True] < 0.02), peaks  # measured 15 and 2 mm (without: 52 and 19 mm)
    assert peaks[True][0] < 0.5 * peaks[False][0], peaks
