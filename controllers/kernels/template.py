"""The template's kernel: one step of the double mass-spring-damper (twin: controllers.template.ImpedanceTemplate.step)."""

from __future__ import annotations

from controllers.kernels import jit


@jit
def template_step(ad, bd, state, force):
    """controllers.template.ImpedanceTemplate.step in place: each axis's state [x_b, x_e, v_b, v_e] (a row of
    `state`, (3, 4)) <- its 4 x 4 block of the transition `ad` (12 x 12) times it, plus its column of `bd` times
    that axis's force."""
    for axis in range(3):
        r = 4 * axis
        s0, s1, s2, s3 = state[axis, 0], state[axis, 1], state[axis, 2], state[axis, 3]
        f = force[axis]
        for i in range(4):
            state[axis, i] = (ad[r + i, r] * s0 + ad[r + i, r + 1] * s1 + ad[r + i, r + 2] * s2
                              + ad[r + i, r + 3] * s3 + bd[r + i, axis] * f)
