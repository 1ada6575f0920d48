"""Solver adapters on a tiny QP with a known optimum, and failures reported, not raised."""

import numpy as np
import pytest

from controllers.qp import QPProblem
from controllers.solver import make_solver


def tiny_problem() -> QPProblem:
    """min (x0-1)^2 + (x1-2)^2 + x2^2  s.t.  x0 + x1 + x2 = 2,  x0 - x1 >= -0.5,  x2 <= 10."""
    p = QPProblem(3, 1, 1)
    p.H[:] = 2 * np.eye(3)
    p.c[:] = [-2.0, -4.0, 0.0]
    p.A[:] = [[1.0, 1.0, 1.0]]
    p.b[:] = [2.0]
    p.G[:] = [[1.0, -1.0, 0.0]]
    p.g_lo[:], p.g_hi[:] = [-0.5], [np.inf]
    p.x_lo[:], p.x_hi[:] = -np.inf, [np.inf, np.inf, 10.0]
    p.sync_equalities()
    return p


# By KKT: the equality alone gives x = (1, 2, 0) - (1/3)(1, 1, 1) = (2/3, 5/3, -1/3) with x0 - x1 = -1 < -0.5,
# so the inequality is active: 2 (x - a) = mu (1, 1, 1) + nu (1, -1, 0) with x0 - x1 = -0.5 gives nu = 0.5,
# mu = -2/3, x = (11/12, 17/12, -1/3).
OPTIMUM = np.array([11 / 12, 17 / 12, -1 / 3])


@pytest.mark.parametrize("name", ["daqp", "piqp", "quadprog_or_qpsolvers_piqp"])
def test_known_optimum(name):
    if name == "quadprog_or_qpsolvers_piqp":
        from controllers.solver import QpsolversSolver

        solver = QpsolversSolver("piqp")
    else:
        solver = make_solver(name)
    p = tiny_problem()
    for _ in range(2):  # the second call exercises PIQP's update path
        result = solver.solve(p)
        assert result.ok, result.status
        np.testing.assert_allclose(result.x, OPTIMUM, atol=1e-6)


@pytest.mark.parametrize("name", ["daqp", "piqp"])
def test_infeasible_is_a_reported_failure(name):
    p = tiny_problem()
    p.x_lo[:] = [5.0, 5.0, 0.0]  # x0 + x1 + x2 = 2 is impossible with x0, x1 >= 5 and x2 >= 0
    result = make_solver(name).solve(p)
    assert not result.ok and result.x is None and result.status


def test_unknown_solver_is_a_clear_error():
    with pytest.raises(ValueError, match="not installed"):
        make_solver("no_such_solver")
