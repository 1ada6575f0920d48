"""Pure control: the impedance template and the whole-body QP controller.

Depends on numpy, scipy, pinocchio and QP solvers only; never on mujoco or gymnasium.
"""
