"""QP ingredients: shapes, signs, friction, joint limits, and the assembled problem."""

import numpy as np
import pytest

from controllers.qp import VARS, ContactState, FrictionPyramids, JointLimits, LeastSquaresCost
from controllers.qp import Regularization, assemble, problem_for
from controllers.state import INDEX
from controllers.wbc import WholeBodyImpedanceController


@pytest.fixture
def controller(robot, controller_params, nominal_impedance, stand_state):
    ctrl = WholeBodyImpedanceController(
        robot.pin_model, robot.foot_radius, controller_params, nominal_impedance, robot.mj_model.actuator_ctrlrange[:, 1]
    )
    ctrl.reset(*stand_state)
    return ctrl


def test_assembled_problem_shapes_and_signs(controller, stand_state):
    q, v = stand_state
    out = controller.compute(q, v, np.zeros(3), stance=(True, False, False, True))
    p = controller.problem
    n = 25 + 12 + 3 * 2  # accelerations, four feet's forces, slacks of the two swing feet
    assert VARS.n_core == 37 and p.n == n
    assert p.H.shape == (n, n) and p.A.shape == (18, n) and p.G.shape == (16 + 19, n)
    np.testing.assert_allclose(p.H, p.H.T)
    assert np.linalg.eigvalsh(p.H).min() > 0  # strictly convex thanks to the regularisation
    # Base rows: M_b u_dot - J_st,b^T F = ...; a swing foot's force (lh = index 1) has no column.
    lh = slice(VARS.force.start + 3, VARS.force.start + 6)
    np.testing.assert_array_equal(p.A[:6, lh], 0.0)
    assert np.any(p.A[:6, VARS.force.start : VARS.force.start + 3] != 0)
    # Foot rows: each swing foot (lh, rf) has its own slack with -1; a stance foot's rows have none.
    np.testing.assert_array_equal(p.A[6 + 3 : 6 + 9, 37:], -np.eye(6))
    np.testing.assert_array_equal(p.A[6:9, 37:], 0.0)
    np.testing.assert_array_equal(p.A[:6, 37:], 0.0)
    assert p.H[40, 40] > 0 and np.all(np.isinf(p.x_lo[37:]))
    # Normal-force bounds on stance feet only.
    fz = VARS.force.start + 2 + 3 * np.arange(4)
    np.testing.assert_allclose(p.x_lo[fz], [5.0, -np.inf, -np.inf, 5.0])
    assert out.solve.ok
    np.testing.assert_allclose(out.ground_forces[[1, 2]], 0.0)


def test_friction_pyramid_rows_on_known_forces():
    pyramid = FrictionPyramids(mu=0.5, f_min=1.0, f_max=100.0)
    pyramid.update(ContactState.of((True, True, True, True)))
    xi = np.zeros(VARS.n_core)
    inside = [4.0, -4.0, 10.0]  # |f_t| <= 0.5 f_z on both axes
    outside = [6.0, 0.0, 10.0]  # f_x exceeds 0.5 f_z
    xi[VARS.force.start : VARS.force.start + 3] = inside
    xi[VARS.force.start + 3 : VARS.force.start + 6] = outside
    rows = pyramid.G @ xi
    np.testing.assert_allclose(rows[:4], [4 - 5, -4 - 5, -4 - 5, 4 - 5])
    assert np.all(rows[:4] <= pyramid.hi[:4])
    assert rows[4] > pyramid.hi[4]  # the +x face of the second foot is violated
    pyramid.update(ContactState.of((True, False, True, True)))
    assert np.isinf(pyramid.force_lo[5]) and pyramid.force_lo[2] == 1.0  # a swing foot has no f_min


def test_joint_limit_bounds_stop_the_joint_at_its_limit():
    dt = 1e-3
    q_max, q = np.full(19, 1.0), np.full(19, 0.5)
    limits = JointLimits(-q_max, q_max, None, dt, horizon=0.1)
    qd = np.full(19, 3.0)  # heading for the upper limit at 3 rad/s
    history = []
    for _ in range(2000):
        limits.update(q, qd)
        qdd = np.minimum(limits.hi[INDEX.joints_v], 1e3)  # push as hard as allowed
        qd = qd + qdd * dt  # semi-implicit Euler, as MuJoCo integrates
        q = q + qd * dt
        history.append(q[0])
    assert max(history) <= q_max[0] + 1e-9
    assert history[-1] > q_max[0] - 1e-3  # it gets there and stays


def test_speed_bounds_stop_a_joint_driven_towards_its_speed_limit():
    """A joint pushed as hard as the bounds allow, either way, never exceeds its speed limit (semi-implicit Euler)."""
    dt, qd_max = 1e-3, np.r_[np.full(12, 12.0), np.full(7, 1.2)]
    limits = JointLimits(np.full(19, -np.inf), np.full(19, np.inf), qd_max, dt, horizon=0.1)
    qd = np.zeros(19)
    peak = np.zeros(19)
    for k in range(400):
        limits.update(np.zeros(19), qd)
        push = 5e3 if k < 200 else -5e3  # [rad/s^2] far beyond what the limit allows in a tick
        qdd = np.clip(push, limits.lo[INDEX.joints_v], limits.hi[INDEX.joints_v])
        qd = qd + qdd * dt
        peak = np.maximum(peak, np.abs(qd))
    np.testing.assert_allclose(peak, qd_max)  # reached, never exceeded
    assert np.all(qd <= -qd_max + 1e-12)  # and held at the other limit after the reversal


def test_speed_limit_wins_over_a_position_bound_that_asks_for_more():
    """A joint far beyond its position limit returns at the speed the hardware allows, not faster."""
    dt = 1e-3
    limits = JointLimits(np.full(19, -1.0), np.full(19, 1.0), np.full(19, 1.0), dt, horizon=0.1)
    limits.update(np.full(19, 1.5), np.zeros(19))  # 0.5 rad past the upper limit, at rest
    hi = limits.hi[INDEX.joints_v]
    lo = limits.lo[INDEX.joints_v]
    assert np.all(lo <= hi)
    np.testing.assert_allclose(lo, -1.0 / dt)  # the fastest return: -qd_max in one tick
    assert np.all(hi >= lo)


def test_joint_limit_bounds_absent_far_from_limits():
    limits = JointLimits(np.full(19, -1.0), np.full(19, 1.0), None, 1e-3, horizon=0.1)
    limits.update(np.zeros(19), np.zeros(19))
    assert np.all(np.isinf(limits.lo)) and np.all(np.isinf(limits.hi)) and not limits.active


def test_assemble_makes_the_least_squares_hessian():
    cost = LeastSquaresCost(2, [1.0, 4.0])
    cost.A[0, 0], cost.A[1, 1], cost.b[:] = 1.0, 1.0, [3.0, -2.0]
    reg = Regularization(0.0, 0.0, 1.0)
    contact = ContactState.of((False, True, True, True))
    out = assemble([cost], reg, [], [], [], contact, problem_for(contact, reg, 0, 0))
    assert out.H[0, 0] == 2.0 and out.H[1, 1] == 8.0
    np.testing.assert_allclose(out.c[:2], [-6.0, 16.0])
    np.testing.assert_allclose(np.diag(out.H)[37:], 2.0)  # the one swing foot's three slacks


def test_joint_limit_bounds_refuse_a_one_sided_limit():
    with pytest.raises(ValueError, match="one finite position limit"):
        JointLimits(np.array([-1.0]), np.array([np.inf]), None, 1e-3, horizon=0.1)


def test_speed_bounds_alone_are_kept_for_the_fallback_when_a_position_bound_tightens_them():
    dt, qd_max = 1e-3, np.full(19, 1.0)
    limits = JointLimits(np.full(19, -1.0), np.full(19, 1.0), qd_max, dt, horizon=0.1)
    q, qd = np.full(19, 0.9995), np.full(19, 0.9)  # 0.5 mm from the upper limit at 0.9 rad/s: it must brake
    limits.update(q, qd)
    assert limits.position_active and np.all(limits.hi[INDEX.joints_v] < (qd_max - qd) / dt)
    lo, hi = limits.speed_bounds()
    np.testing.assert_allclose(lo[INDEX.joints_v], (-qd_max - qd) / dt)
    np.testing.assert_allclose(hi[INDEX.joints_v], (qd_max - qd) / dt)
    assert np.all(np.isinf(lo[INDEX.base_v])) and np.all(np.isinf(hi[INDEX.base_v]))
