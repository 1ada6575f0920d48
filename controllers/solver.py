"""QP solver adapters: one `solve(problem) -> SolveResult` interface over PIQP, DAQP and qpsolvers.

* "piqp": PIQP's dense interior-point solver, set up once and updated every tick.
* "daqp": DAQP's dual active-set solver called directly (two-sided rows, no stacking).
* any other name: the generic path through `qpsolvers.solve_problem` (e.g. "proxqp",
  "quadprog", "osqp" if installed); slower, it rebuilds the solver on each call.

A solver never raises on a bad QP: the result carries `ok`, a status and a reason.
"""

from __future__ import annotations

import math
import time
from enum import StrEnum
from typing import NamedTuple

import numpy as np

from controllers.qp import QPProblem


class Fallback(StrEnum):
    """Which try of `solve_with_fallbacks` gave the solution; NONE (the primary solve) is the one falsy kind."""

    NONE = ""  # the primary solver
    REGULARIZED = "regularized"  # the fallback solver, with a regularised Hessian
    POSITION_LIMITS_RELAXED = "position_limits_relaxed"  # the same with the joint speed bounds only
    JOINT_LIMITS_RELAXED = "joint_limits_relaxed"  # the same with no joint bounds
    HELD = "held"  # every try failed: the previous torques are reused


class SolveResult(NamedTuple):
    """The outcome of one solve; `x` is None unless `ok`."""

    x: np.ndarray | None
    ok: bool
    status: str
    solver: str
    iterations: int
    solve_time_us: float


class PiqpSolver:
    """PIQP dense, set up on the first call and updated afterwards (same sizes every tick)."""

    name = "piqp"

    def __init__(self, eps_abs: float = 1e-8, eps_rel: float = 1e-9, max_iter: int = 100):
        import piqp

        self._piqp = piqp
        self._solver = piqp.DenseSolver()
        self._solver.settings.eps_abs = eps_abs
        self._solver.settings.eps_rel = eps_rel
        self._solver.settings.max_iter = max_iter
        self._solver.settings.verbose = False
        self._is_setup = False

    def solve(self, p: QPProblem) -> SolveResult:
        start = time.perf_counter()
        args = dict(P=p.H, c=p.c, A=p.A, b=p.b, G=p.G, h_l=p.g_lo, h_u=p.g_hi, x_l=p.x_lo, x_u=p.x_hi)
        if self._is_setup:
            self._solver.update(**args)
        else:
            self._solver.setup(**args)  # keyword arguments: the 6th positional is h_l, a known trap
            self._is_setup = True
        status = self._solver.solve()
        elapsed = (time.perf_counter() - start) * 1e6
        ok = status == self._piqp.PIQP_SOLVED and np.all(np.isfinite(self._solver.result.x))
        x = self._solver.result.x.copy() if ok else None
        return SolveResult(x, bool(ok), status.name, self.name, int(self._solver.result.info.iter), elapsed)


class DaqpSolver:
    """DAQP on the problem's stacked form: simple bounds, inequality rows, equality rows (sense 5)."""

    name = "daqp"

    def __init__(self, primal_tol: float = 1e-9, iter_limit: int = 1000):
        import daqp

        self._daqp = daqp
        # eps_prox 0: no proximal term (H is positive definite), ~20 % faster than the default.
        self._settings = dict(primal_tol=primal_tol, iter_limit=iter_limit, eps_prox=0.0)
        self._sense: np.ndarray | None = None

    def solve(self, p: QPProblem) -> SolveResult:
        start = time.perf_counter()
        if self._sense is None or self._sense.size != p.upper.size:
            self._sense = np.zeros(p.upper.size, dtype=np.intc)
            self._sense[p.n + p.n_ineq :] = 5  # equality rows
        x, _, exitflag, info = self._daqp.solve(p.H, p.c, p.C, p.upper, p.lower, self._sense, **self._settings)
        elapsed = (time.perf_counter() - start) * 1e6
        ok = exitflag == 1 and math.isfinite(x.dot(x))  # a NaN or inf anywhere makes x.x non-finite
        status = _DAQP_STATUS.get(exitflag, f"EXIT_{exitflag}")
        return SolveResult(x if ok else None, ok, status, self.name, info["iterations"], elapsed)


_DAQP_STATUS = {1: "SOLVED", 2: "SOFT_OPTIMAL", -1: "INFEASIBLE", -2: "CYCLING", -3: "UNBOUNDED",
                -4: "ITERLIMIT", -5: "NONCONVEX", -6: "OVERDETERMINED_INITIAL"}


class QpsolversSolver:
    """Any solver qpsolvers knows, by name; two-sided rows are split into one-sided ones."""

    def __init__(self, name: str):
        import qpsolvers

        if name not in qpsolvers.available_solvers:
            raise ValueError(f"QP solver {name!r} is not installed; available: {sorted(qpsolvers.available_solvers)}")
        self._qpsolvers = qpsolvers
        self.name = name

    def solve(self, p: QPProblem) -> SolveResult:
        qps = self._qpsolvers
        start = time.perf_counter()
        upper, lower = np.isfinite(p.g_hi), np.isfinite(p.g_lo)
        G = np.vstack([p.G[upper], -p.G[lower]])
        h = np.r_[p.g_hi[upper], -p.g_lo[lower]]
        problem = qps.Problem(p.H, p.c, G, h, p.A, p.b, p.x_lo, p.x_hi)
        try:
            solution = qps.solve_problem(problem, solver=self.name)
            ok, status = bool(solution.found) and np.all(np.isfinite(solution.x)), "SOLVED"
            if not ok:
                status = "NOT_FOUND"
        except Exception as err:  # a solver's own failure is a reported event, not a crash
            solution, ok, status = None, False, f"{type(err).__name__}: {err}"
        elapsed = (time.perf_counter() - start) * 1e6
        return SolveResult(np.array(solution.x) if ok else None, ok, status, self.name, -1, elapsed)


def make_solver(name: str):
    """The adapter for a solver name ("piqp", "daqp" or a qpsolvers name)."""
    if name == "piqp":
        return PiqpSolver()
    if name == "daqp":
        return DaqpSolver()
    return QpsolversSolver(name)


def solve_with_fallbacks(problem: QPProblem, acc: slice, solver, fallback_solver, regularization: float,
                         joint_limits) -> tuple[SolveResult, Fallback]:
    """The primary solve; if it fails, the fallback solver with `regularization` added to H's diagonal; if
    that fails too, the same with only the joint speed bounds on the accelerations `acc` (eq. 21 stops a
    joint within one tick, which the torque limits may not allow once a joint runs fast at its position
    limit: measured in the Trot env with a soft EE pushed 60 N; MuJoCo's joint ranges still stop the
    joint), then with no joint bounds at all. Returns the result and which fallback gave it ("" for the
    primary, HELD when every one failed). `problem` is restored before returning."""
    result = solver.solve(problem)
    if result.ok:
        return result, Fallback.NONE
    diagonal = problem.H.reshape(-1)[:: problem.n + 1]  # a view of H's diagonal
    diagonal += regularization
    lo, hi = problem.x_lo[acc].copy(), problem.x_hi[acc].copy()
    try:
        retry = fallback_solver.solve(problem)
        if retry.ok:
            return retry, Fallback.REGULARIZED
        relaxations = []
        if joint_limits.position_active and joint_limits.qd_max is not None:
            relaxations.append((Fallback.POSITION_LIMITS_RELAXED, joint_limits.speed_bounds()))
        if joint_limits.active:
            relaxations.append((Fallback.JOINT_LIMITS_RELAXED, (-np.inf, np.inf)))
        for kind, (relaxed_lo, relaxed_hi) in relaxations:
            problem.x_lo[acc], problem.x_hi[acc] = relaxed_lo, relaxed_hi
            retry = fallback_solver.solve(problem)
            if retry.ok:
                return retry, kind
        return retry, Fallback.HELD
    finally:
        diagonal -= regularization
        problem.x_lo[acc], problem.x_hi[acc] = lo, hi
