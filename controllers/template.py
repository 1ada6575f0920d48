"""The impedance template: a linear double mass-spring-damper per Cartesian axis.

The base mass M_b is tied to the world by (K_b, D_b), the end-effector mass M_e
is tied to the base by (K_e, D_e), and the external force F_e acts on M_e
(the paper's eqs. 2-3). The state is expressed as
displacements from the desired positions, in the world frame:

    x_b = base position - desired base position          [m]
    x_e = EE position   - desired EE position            [m]
    x_be - x_be^d = x_e - x_b                            (EE relative to base)

so that, per axis,

    M_b a_b = -K_b x_b - D_b v_b + K_e (x_e - x_b) + D_e (v_e - v_b)
    M_e a_e = -K_e (x_e - x_b) - D_e (v_e - v_b) + F_e

The integrator is exact under a zero-order hold on F_e (matrix exponential), so a
1 kHz reference never drifts from the continuous solution.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from controllers.kernels import template as template_kernels
from controllers.params import ImpedanceParams


def template_state_matrices(params: ImpedanceParams) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time (A, B) per axis, shapes (3, 4, 4) and (3, 4, 1).

    State [x_b, x_e, v_b, v_e], input F_e (see the module docstring).
    """
    mb, kb, db = (np.asarray(v) for v in (params.base_mass, params.base_stiffness, params.base_damping))
    me, ke, de = (np.asarray(v) for v in (params.ee_mass, params.ee_stiffness, params.ee_damping))
    a = np.zeros((3, 4, 4))
    b = np.zeros((3, 4, 1))
    a[:, 0, 2] = 1.0
    a[:, 1, 3] = 1.0
    a[:, 2, 0] = -(kb + ke) / mb
    a[:, 2, 1] = ke / mb
    a[:, 2, 2] = -(db + de) / mb
    a[:, 2, 3] = de / mb
    a[:, 3, 0] = ke / me
    a[:, 3, 1] = -ke / me
    a[:, 3, 2] = de / me
    a[:, 3, 3] = -de / me
    b[:, 3, 0] = 1.0 / me
    return a, b


class ImpedanceTemplate:
    """The reference system: the template integrated exactly at a fixed period.

    Args:
        params: masses, stiffnesses and dampings of base and EE (diagonal, per axis).
        dt: integration period [s] (the control period).
        compiled: `step` with one kernel (controllers.kernels.template.template_step, in place) instead of
            NumPy's matrix products (the reference implementation); they are tested equal.
    """

    def __init__(self, params: ImpedanceParams, dt: float, compiled: bool = False):
        if not np.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt must be a finite period > 0 s, got {dt}")
        self.params, self.compiled = params, compiled
        self.dt = float(dt)
        a, b = template_state_matrices(params)
        # Exact zero-order-hold discretisation: expm([[A, B], [0, 0]] dt).
        aug = np.zeros((3, 5, 5))
        aug[:, :4, :4] = a
        aug[:, :4, 4:] = b
        phi = np.stack([expm(aug[i] * self.dt) for i in range(3)])
        # One block-diagonal (12 x 12) transition on the flattened state: a single matmul per step.
        self._ad = np.zeros((12, 12))
        for i in range(3):
            self._ad[4 * i : 4 * i + 4, 4 * i : 4 * i + 4] = phi[i, :4, :4]
        self._bd = np.zeros((12, 3))
        for i in range(3):
            self._bd[4 * i : 4 * i + 4, i] = phi[i, :4, 4]
        self.state = np.zeros((3, 4))  # per axis [x_b, x_e, v_b, v_e]
        self.step = self._step_numba if compiled else self._step_numpy  # the path, chosen once
        if compiled:  # compile the kernel (or load it from numba's disk cache) now, not at the first step
            template_kernels.template_step(self._ad, self._bd, np.zeros((3, 4)), np.zeros(3))

    def reset(self, state: np.ndarray | None = None) -> None:
        """Set the state (3, 4) [x_b, x_e, v_b, v_e] per axis; None means at rest at the desired pose."""
        self.state = np.zeros((3, 4)) if state is None else np.array(state, dtype=float).reshape(3, 4)

    def _step_numpy(self, force_in_world: np.ndarray) -> None:
        """`step`: advance one period holding the EE force [N, world frame] constant (NumPy, the reference)."""
        self.state = (self._ad.dot(self.state.reshape(12)) + self._bd.dot(force_in_world)).reshape(3, 4)

    def _step_numba(self, force_in_world: np.ndarray) -> None:
        """`step` in one kernel, in place (the twin of `_step_numpy`)."""
        template_kernels.template_step(self._ad, self._bd, self.state, force_in_world)

    @property
    def base_displacement(self) -> np.ndarray:
        """x_b - x_b^d [m], world frame."""
        return self.state[:, 0].copy()

    @property
    def ee_displacement(self) -> np.ndarray:
        """x_e - x_e^d [m], world frame."""
        return self.state[:, 1].copy()

    def energy(self) -> float:
        """Kinetic plus elastic energy [J] of the template."""
        xb, xe, vb, ve = self.state.T
        p = self.params
        return float(
            np.sum(
                0.5 * np.asarray(p.base_mass) * vb**2
                + 0.5 * np.asarray(p.ee_mass) * ve**2
                + 0.5 * np.asarray(p.base_stiffness) * xb**2
                + 0.5 * np.asarray(p.ee_stiffness) * (xe - xb) ** 2
            )
        )

    def steady_state(self, force_in_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Static (base, EE) displacements [m] under a constant force: F/K_b and F/K_b + F/K_e."""
        f = np.asarray(force_in_world, dtype=float)
        xb = f / np.asarray(self.params.base_stiffness)
        return xb, xb + f / np.asarray(self.params.ee_stiffness)
