"""The QP of eq. 4: a variable layout per contact pattern, one small class per ingredient, and the stacking.

Decision variables xi = [u_dot (nv); F (3 per stance foot, world frame); s (3 per swing foot)].
A swing foot has no force column (its force is zero) and a slack on its task rows instead;
so each contact pattern has its own layout, its own problem and, in the controller, its own
solver, set up once (at most the 16 patterns of four legs). `QPLayout(..., swing_forces=True)`
is the full form with every foot's force (a swing foot's then regularised to zero): the same
optimum, kept to test that dropping those columns changes nothing.

The foot rows are equalities J_i u_dot + Jdot_i u - s_i = a_i^des, with a slack s_i
on a swing foot (penalised in Q_r) and none on a stance foot (a_i^des = 0: the contact
point does not accelerate, eqs. 11-13). Minimising |s|^2 under J u_dot + Jdot u - a^des
= s has the optimum of the paper's -s <= r <= s with s penalised (eqs. 14-15, 27-28),
with half the rows.

An ingredient declares its rows for a layout (`rows`), fills what depends on the contact
pattern only once (`setup`) and the rest every tick (`update`, NumPy: the reference
implementation), into views of the pattern's problem (a `Block`). An optional
`update_compiled` with the same signature is its numba twin (controllers.kernels.qp_rows). A
`static` ingredient depends on the pattern only and is never updated. `PatternQP` builds
a pattern's problem from any list of ingredients and only multiplies and stacks, so a new
task is one class. The controller's ingredients are in controllers.ingredients.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from controllers.dynamics import RobotDynamics
from controllers.kernels import qp_rows

INF = np.inf


class QPLayout:
    """Columns of the decision vector for one contact pattern (legs lf, lh, rf, rh) of a model with nv DoF.

    Args:
        nv: velocity dimension of the model.
        stance: one bool per foot, True in stance.
        swing_forces: give swing feet force columns too (the full form; for tests).
    """

    def __init__(self, nv: int, stance, swing_forces: bool = False):
        self.nv = int(nv)
        self.stance = tuple(bool(s) for s in stance)
        self.n_feet = len(self.stance)
        self.stance_feet = tuple(i for i, s in enumerate(self.stance) if s)
        self.swing_feet = tuple(i for i, s in enumerate(self.stance) if not s)
        self.force_feet = tuple(range(self.n_feet)) if swing_forces else self.stance_feet  # feet with force columns
        self.acc = slice(0, self.nv)
        self.force = slice(self.nv, self.nv + 3 * len(self.force_feet))
        self.slack = slice(self.force.stop, self.force.stop + 3 * len(self.swing_feet))
        self.n = self.slack.stop
        # Stance feet: their foot rows (of the 3 n_feet task rows) and their force columns, in matching order.
        self.stance_rows = np.array([3 * f + k for f in self.stance_feet for k in range(3)], dtype=np.int64)
        self.stance_force_columns = np.array(
            [self.force.start + 3 * self.force_feet.index(f) + k for f in self.stance_feet for k in range(3)], dtype=np.int64
        )
        self.stance_row_mask = np.zeros(3 * self.n_feet, dtype=bool)
        self.stance_row_mask[self.stance_rows] = True
        self.normal_columns = self.stance_force_columns[2::3]  # f_z of stance feet

    def foot_forces(self, x: np.ndarray) -> np.ndarray:
        """(n_feet, 3) ground forces at a solution [N, world], zero on swing feet."""
        forces = np.zeros(3 * self.n_feet)
        forces[self.stance_rows] = x[self.stance_force_columns]
        return forces.reshape(self.n_feet, 3)


class Rows(NamedTuple):
    """How many rows of each kind an ingredient has in a layout."""

    cost: int = 0
    equality: int = 0
    inequality: int = 0
    bounds: bool = False  # it sets bounds on some columns of the decision vector


class Block:
    """An ingredient's views into a pattern's problem, by kind (empty where it has no rows of that kind; the
    bounds None unless it sets bounds).

    cost: || A xi - b ||^2 with row weights w; equality: A xi = b; inequality: lo <= G xi <= hi;
    bounds: lo <= xi <= hi over the whole vector (the ingredient sets its own columns).
    """

    __slots__ = ("A", "b", "w", "eq_A", "eq_b", "G", "g_lo", "g_hi", "lo", "hi")

    def __init__(self):
        for name in self.__slots__:
            setattr(self, name, None)


class Tick(NamedTuple):
    """What the ingredients read each tick: the dynamics, the state, the measured EE force and the references."""

    dyn: RobotDynamics
    q: np.ndarray
    v: np.ndarray
    ee_force: np.ndarray  # [N, world] all that acts on the EE (the push and a static load)
    swing_acc_des: np.ndarray  # (3 n_feet,) desired contact-point accelerations, read on swing feet [m/s^2]
    force_des: np.ndarray  # F_b^d of eq. 5 [N, world]
    torque_des: np.ndarray  # T_b^d of eq. 6 [N m, world]
    ee_acc_des: np.ndarray  # the EE's desired acceleration [m/s^2, world]
    coriolis: np.ndarray  # w x v_lin of the base (body frame)
    pinv: np.ndarray  # (7, 3) damped pseudo-inverse of the arm's EE Jacobian
    null_posture_acc: np.ndarray  # N qdd_a^p of eq. 8 [rad/s^2]


class Ingredient(ABC):
    """The protocol every QP ingredient follows (see the module docstring)."""

    static = False

    @abstractmethod
    def rows(self, layout: QPLayout) -> Rows:
        """Its rows of each kind in this layout."""

    def setup(self, layout: QPLayout, block: Block) -> None:
        """Fill what depends on the contact pattern only (called once per pattern)."""

    def update(self, tick: Tick, layout: QPLayout, block: Block) -> None:
        """Fill the rest from this tick's state and references (NumPy, the reference implementation)."""

    update_compiled = None  # its numba twin, a method with `update`'s signature, where it has one


class QPProblem:
    """min 1/2 x'Hx + c'x  s.t.  A x = b,  g_lo <= G x <= g_hi,  x_lo <= x <= x_hi (dense, preallocated).

    Stored stacked, as DAQP takes it: `lower <= [x; C x] <= upper` with C = [G; A] and
    the equality rows last (lower = upper = b there). A, b, G, g_lo, g_hi, x_lo, x_hi
    are views into the stacked arrays, so filling them fills both forms without copies.
    """

    def __init__(self, n: int, n_eq: int, n_ineq: int):
        self.n, self.n_eq, self.n_ineq = n, n_eq, n_ineq
        self.H = np.zeros((n, n))
        self.c = np.zeros(n)
        self.C = np.zeros((n_ineq + n_eq, n))
        self.lower = np.zeros(n + n_ineq + n_eq)
        self.upper = np.zeros(n + n_ineq + n_eq)
        self.G, self.A = self.C[:n_ineq], self.C[n_ineq:]
        self.x_lo, self.x_hi = self.lower[:n], self.upper[:n]
        self.g_lo, self.g_hi = self.lower[n : n + n_ineq], self.upper[n : n + n_ineq]
        self.b = self.upper[n + n_ineq :]
        self._b_lower = self.lower[n + n_ineq :]

    def sync_equalities(self) -> None:
        """Copy b into the lower bounds of the equality rows (call after filling b)."""
        self._b_lower[:] = self.b

    def copy(self) -> "QPProblem":
        out = QPProblem(self.n, self.n_eq, self.n_ineq)
        for name in ("H", "c", "C", "lower", "upper"):
            getattr(out, name)[:] = getattr(self, name)
        return out


def gram(H0, c0, A, w2, b, H, c) -> None:
    """H = H0 + A' diag(w2) A and c = c0 - A' diag(w2) b (NumPy; qp_rows.gram is its twin)."""
    weighted = A.T * w2
    np.add(H0, weighted @ A, out=H)
    np.subtract(c0, weighted @ b, out=c)


class PatternQP:
    """The problem of one contact pattern, with every ingredient's block in it, set up once.

    Costs become H = sum 2 A'WA and c = -sum 2 A'Wb (the 1/2 x'Hx form): a static cost's part
    is summed here once, the others' every tick in `fill`.

    Args:
        layout: the pattern's variable layout.
        ingredients: costs and constraints, in the order of their rows.
        compiled: use each ingredient's `update_compiled` where it has one, and the compiled stacking.
    """

    def __init__(self, layout: QPLayout, ingredients: list[Ingredient], compiled: bool = False):
        self.layout, n = layout, layout.n
        shapes = [ingredient.rows(layout) for ingredient in ingredients]
        dynamic_costs = sum(s.cost for s, i in zip(shapes, ingredients) if not i.static)
        self.problem = p = QPProblem(n, sum(s.equality for s in shapes), sum(s.inequality for s in shapes))
        p.x_lo[:], p.x_hi[:] = -INF, INF  # a column no ingredient bounds is free
        self.cost_A, self.cost_b, cost_w = np.zeros((dynamic_costs, n)), np.zeros(dynamic_costs), np.zeros(dynamic_costs)
        self.H0, self.c0 = np.zeros((n, n)), np.zeros(n)
        self.blocks: dict[int, Block] = {}
        self._cost_rows: dict[int, slice] = {}  # each per-tick cost's rows in cost_A, cost_b and the weights
        self._updates = []
        cost_row = eq_row = ineq_row = 0
        for ingredient, shape in zip(ingredients, shapes):
            block = Block()  # views of every kind, empty where the ingredient has no rows of it
            if ingredient.static:
                block.A, block.b, block.w = np.zeros((shape.cost, n)), np.zeros(shape.cost), np.zeros(shape.cost)
            else:
                rows = self._cost_rows[id(ingredient)] = slice(cost_row, cost_row + shape.cost)
                block.A, block.b, block.w = self.cost_A[rows], self.cost_b[rows], cost_w[rows]
                cost_row += shape.cost
            rows = slice(eq_row, eq_row + shape.equality)
            block.eq_A, block.eq_b = p.A[rows], p.b[rows]
            eq_row += shape.equality
            rows = slice(ineq_row, ineq_row + shape.inequality)
            block.G, block.g_lo, block.g_hi = p.G[rows], p.g_lo[rows], p.g_hi[rows]
            ineq_row += shape.inequality
            if shape.bounds:
                block.lo, block.hi = p.x_lo, p.x_hi
            ingredient.setup(layout, block)
            if ingredient.static:
                gram(self.H0, self.c0, block.A, 2.0 * block.w, block.b, self.H0, self.c0)
            elif not ingredient.static:
                update = ingredient.update_compiled if compiled else None
                self._updates.append((update or ingredient.update, block))
            self.blocks[id(ingredient)] = block
        self.cost_w2 = 2.0 * cost_w  # the weights as they enter the 1/2 x'Hx form
        self._gram = qp_rows.gram if compiled else gram

    def set_weight(self, ingredient: Ingredient, weight: float) -> None:
        """A new weight for a (per-tick) cost ingredient's rows, in both forms (e.g. when the template changes)."""
        block = self.blocks[id(ingredient)]
        block.w[:] = weight
        self.cost_w2[self._cost_rows[id(ingredient)]] = 2.0 * block.w

    def block(self, ingredient: Ingredient) -> Block:
        """An ingredient's views into this problem."""
        return self.blocks[id(ingredient)]

    def fill(self, tick: Tick) -> QPProblem:
        """Update every ingredient from this tick and stack the costs (in place; the problem is returned)."""
        layout = self.layout
        for update, block in self._updates:
            update(tick, layout, block)
        self._gram(self.H0, self.c0, self.cost_A, self.cost_w2, self.cost_b, self.problem.H, self.problem.c)
        self.problem.sync_equalities()
        return self.problem
