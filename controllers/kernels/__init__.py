"""The compiled hot path: numba kernels for the controller's per-tick numeric glue, one module per NumPy twin.

- `qp_rows`: each QP ingredient's rows, the joint-limit bounds, the stacking, the solution's outputs
  (twins: controllers.ingredients, controllers.qp.PatternQP, controllers.wbc);
- `motion`: the template's references (with log3 and the damped pseudo-inverse) and the feet's and the EE's
  point kinematics (twins: controllers.references, controllers.dynamics);
- `gait`: the swing feet's PD and the trot's per-leg loop (twin: controllers.gait.TrotGait);
- `template`: one step of the double mass-spring-damper (twin: controllers.template.ImpedanceTemplate).

Each kernel fills preallocated arrays in place and is the compiled twin of a NumPy method that stays the
reference implementation (`hot_path: numpy` in configs/controller.yaml). Tests check the pairs equal:
tests/controllers/test_kernels.py (log3, stacking, dynamics), test_qp.py (every ingredient's rows against
their formula on both paths, joint limits) and tests/quadmanip_gym/test_hot_path.py (whole ticks on recorded
closed-loop states). Python calls a kernel once per ingredient, instead of ~130 small NumPy calls a tick.

Kernels are compiled on first use and cached on disk by numba (`cache=True`), so only the first run on a
machine pays the compile; `WholeBodyImpedanceController` warms them when it is built. No fastmath: results
equal NumPy's to rounding.
"""

import numba

jit = numba.njit(cache=True, nogil=True)  # every kernel's: cached on disk, no fastmath
