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
1 kHz reference never drifts from the continuous solution. Its matrices are cached per gain
vector and period, so a template of gains already seen costs no second `expm`.

`TemplateBank` holds the templates a run is measured against and steps them together once a
tick: the commanded and the spec template, driven by the force that acted (the simulator's
truth), and the spec's driven by the force the controller used (the robot's own view). The
controller's template is not one of them: it is stepped by the sensed force before each solve,
which is all a robot can know, so it leads the record by the sensor's delay.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.linalg import expm

from controllers.kernels import template as template_kernels
from controllers.params import ImpedanceParams

GAINS = ("base_mass", "base_stiffness", "base_damping", "ee_mass", "ee_stiffness", "ee_damping")
DRIVES = ("truth", "sensed")  # a bank member's input: the force that acted, or the force the controller used


def template_state_matrices(params: ImpedanceParams) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time (A, B) per axis, shapes (3, 4, 4) and (3, 4, 1).

    State [x_b, x_e, v_b, v_e], input F_e (see the module docstring).
    """
    mb, kb, db, me, ke, de = (np.asarray(getattr(params, name)) for name in GAINS)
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
        compiled: `step` with one kernel (controllers.kernels.template.template_step) instead of NumPy's
            matrix products (the reference implementation); they are tested equal.
        state: the (3, 4) array to integrate, in place (a TemplateBank's row; None: its own, at rest).
    """

    def __init__(self, params: ImpedanceParams, dt: float, compiled: bool = False, state: np.ndarray | None = None):
        if not np.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt must be a finite period > 0 s, got {dt}")
        self.params, self.compiled = params, compiled
        self.dt = float(dt)
        gains = tuple(float(x) for name in GAINS for x in np.broadcast_to(getattr(params, name), 3))
        self._ad, self._bd = transition(gains, self.dt)  # shared between templates of these gains: never written
        self.state = np.zeros((3, 4)) if state is None else state  # per axis [x_b, x_e, v_b, v_e], stepped in place
        self.step = self._step_numba if compiled else self._step_numpy  # the path, chosen once
        if compiled:  # compile the kernel (or load it from numba's disk cache) now, not at the first step
            template_kernels.template_step(self._ad, self._bd, np.zeros((3, 4)), np.zeros(3))

    def reset(self, state: np.ndarray | None = None) -> None:
        """Set the state (3, 4) [x_b, x_e, v_b, v_e] per axis; None means at rest at the desired pose."""
        self.state[...] = 0.0 if state is None else np.asarray(state, dtype=float).reshape(3, 4)

    def _step_numpy(self, force_in_world: np.ndarray) -> None:
        """`step`: advance one period holding the EE force [N, world frame] constant (NumPy, the reference)."""
        self.state[...] = (self._ad.dot(self.state.reshape(12)) + self._bd.dot(force_in_world)).reshape(3, 4)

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


@lru_cache(maxsize=256)
def transition(gains: tuple[float, ...], dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact zero-order-hold discretisation, expm([[A, B], [0, 0]] dt), of the template with these 18 gains
    (`GAINS`, per axis): one block-diagonal (12 x 12) transition on the flattened state, a single matmul a step,
    and its (12 x 3) input matrix."""
    params = ImpedanceParams(**{name: gains[3 * i : 3 * i + 3] for i, name in enumerate(GAINS)})
    a, b = template_state_matrices(params)
    aug = np.zeros((3, 5, 5))
    aug[:, :4, :4] = a
    aug[:, :4, 4:] = b
    phi = np.stack([expm(aug[i] * dt) for i in range(3)])
    ad, bd = np.zeros((12, 12)), np.zeros((12, 3))
    for i in range(3):
        ad[4 * i : 4 * i + 4, 4 * i : 4 * i + 4] = phi[i, :4, :4]
        bd[4 * i : 4 * i + 4, i] = phi[i, :4, 4]
    return ad, bd


class TemplateBank:
    """The templates a run is measured against, by name, stepped together once a tick (`step`).

    Each member has its gains and its drive (`DRIVES`): "truth", the force that acted on the robot, or
    "sensed", the force the controller used. `states()` is their (n, 3, 4) state at the tick's start time,
    row `index(name)` per member.
    """

    def __init__(self, dt: float, compiled: bool = False):
        self.dt, self.compiled = float(dt), compiled
        self._members: dict[str, tuple[ImpedanceTemplate, bool]] = {}  # name: (template, driven by the truth)
        self._states = np.zeros((0, 3, 4))  # row i: member i's state, which its template steps in place

    def set(self, name: str, params: ImpedanceParams, drive: str = "truth") -> None:
        """Give member `name` these gains (a new member starts at rest; an existing one keeps its state)."""
        if drive not in DRIVES:
            raise ValueError(f"template drive {drive!r} is not one of {DRIVES}")
        if name in self._members:
            row = self.index(name)
        else:  # one more row; the members' templates step views of the new array
            row = len(self._members)
            self._states = np.concatenate((self._states, np.zeros((1, 3, 4))))
            for i, (template, _) in enumerate(self._members.values()):
                template.state = self._states[i]
        self._members[name] = (ImpedanceTemplate(params, self.dt, self.compiled, self._states[row]), drive == "truth")

    def __getitem__(self, name: str) -> ImpedanceTemplate:
        return self._members[name][0]

    def index(self, name: str) -> int:
        """The row of member `name` in `states()`."""
        return list(self._members).index(name)

    def reset(self) -> None:
        """Every member at rest at the desired pose."""
        self._states[...] = 0.0

    def states(self) -> np.ndarray:
        """(n, 3, 4) the members' states [x_b, x_e, v_b, v_e] per axis, in the order they were added (a copy)."""
        return self._states.copy()

    def step(self, truth: np.ndarray, sensed: np.ndarray) -> None:
        """Advance every member one period: by the force that acted, or by the force the controller used [N, world]."""
        for template, by_truth in self._members.values():
            template.step(truth if by_truth else sensed)
