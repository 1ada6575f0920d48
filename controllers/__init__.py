"""Pure control: the impedance template and the whole-body QP controller.

Depends on numpy, scipy, pinocchio and QP solvers only; never on mujoco or gymnasium.

"Eq. N" in this package's docstrings is equation N of the paper it implements: Risiglione,
Barasuol, Caldwell, Semini, "A whole-body controller based on a simplified template for rendering
impedances in quadruped manipulators", IROS 2022 (HyQ + Kinova Gen3).
Eq. 1 is the floating-base dynamics, eqs. 2-3 the template, eq. 4 the QP's cost, eqs. 5-9 the
references, eqs. 10-22 the constraints, eq. 26 the torques.
"""
